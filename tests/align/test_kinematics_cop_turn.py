"""A contact point that moves on the sole within the velocity's window (kinematics._cop_turn): the rate
is the mean of the window's one-row steps of the foot's material point, each at that step's own contact
point, as a 10 ms measurement of a contact point sees it (the bench's truth: the material point at the
contact point of each 1 ms sample, averaged over 10 ms), not one row's point carried over rows whose
contact was elsewhere. A foot pitching at 3 rad/s moves its heel 0.3 m/s faster than its sole's centre,
so where the point changes (a short contact between flights, the CoP hold's edge) one point is 0.1-0.3
m/s off. Synthetic: the landing of tests/align/test_kinematics_cop_hold.py."""

from __future__ import annotations

import numpy as np
import pytest
from test_kinematics_cop_hold import HEEL, PITCH_RATE, SLIDE, STAMPS, D, N, T, _landing, _level

from vsfs_cli.align import kinematics
from vsfs_cli.align.kinematics import Wrench, _contact_offset, _material_point
from vsfs_cli.model.rotation import rotate

H = 5  # the rate's half-window, rows


def _quat(t: np.ndarray) -> np.ndarray:
    theta = 0.3 + PITCH_RATE * t
    return np.column_stack([np.cos(theta / 2), np.zeros(len(t)), np.sin(theta / 2), np.zeros(len(t))])


def _pose() -> tuple[np.ndarray, np.ndarray]:
    """The foot frame (N, 3), (N, 4) turning about its heel at PITCH_RATE while the heel slides at SLIDE."""
    t = np.arange(N) * T
    q = _quat(t)
    heel_world = np.column_stack([SLIDE * t, np.zeros(N), np.zeros(N)])
    return heel_world - rotate(q, np.tile(HEEL, (N, 1))), q


def _velocity(t: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The foot's material-point velocity at c (foot frame) at times t, exactly: the heel's slide plus
    ω × (the point's offset from the heel)."""
    omega = np.tile([0.0, PITCH_RATE, 0.0], (len(t), 1))
    return np.array([SLIDE, 0.0, 0.0]) + np.cross(omega, rotate(_quat(t), c - HEEL))


def _steps_mean(c: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Per row k the mean over the window's steps i in [k − H, k + H) of the velocity at step i's own
    point c_i, at the step's middle."""
    out = np.empty((len(k), 3))
    for j, row in enumerate(k):
        i = np.arange(row - H, row + H)
        out[j] = _velocity((i + 0.5) * T, c[i]).mean(axis=0)
    return out


def _held() -> np.ndarray:
    force, torque = _landing()
    unused = lambda: np.zeros((N, 4))  # noqa: E731  (the wrench is in the foot frame: no turn asked)
    return _contact_offset(None, "base_link", "l_sole", Wrench(force, torque, "l_sole"), unused,  # type: ignore[arg-type]
                           None, D, STAMPS, trusted_n=_level(force))  # fmt: skip


def test_the_rate_is_the_mean_of_each_steps_own_contact_point() -> None:
    """The contact offsets of a landing (the point below the frame in the swing, the heel held from
    20 ms before the first well-loaded row, then the CoP rolling): every row's rate is its steps'
    own-point mean within 5 mm/s, where one row's point carried over the window is up to 0.27 m/s off
    (as main made it: `_cop_turn` left out)."""
    held = _held()
    p, q = _pose()
    _, rate = _material_point(p, q, held, H, T)
    k = np.arange(H, N - H)
    mean = _steps_mean(held, k)
    assert np.linalg.norm(rate[k] - mean, axis=1).max() < 0.005
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(kinematics, "_cop_turn", lambda *_: None)
        _, one_point = _material_point(p, q, held, H, T)
    moved = np.array([len({tuple(r) for r in held[i - H : i + H]}) > 1 for i in k])
    assert moved.sum() > 20  # the hold's edge and the rolling CoP
    assert np.linalg.norm(one_point[k] - mean, axis=1)[moved].max() > 0.1
    assert np.array_equal(one_point[k][~moved], rate[k][~moved])  # one point in the window: main's bits


def test_a_contact_between_two_flights_is_the_mean_of_its_points() -> None:
    """A 5 ms contact on the heel between two flights (the point below the frame): a row's window holds
    both, and its rate is their steps' mean, not the heel's velocity over the flights' rows too."""
    c = np.tile([0.0, 0.0, -D], (N, 1))
    c[100:105] = HEEL
    p, q = _pose()
    _, rate = _material_point(p, q, c, H, T)
    k = np.arange(95, 110)
    assert np.linalg.norm(rate[k] - _steps_mean(c, k), axis=1).max() < 0.005
    heel = _velocity(np.array([102 * T]), HEEL[None, :])[0]
    assert np.linalg.norm(rate[102] - heel) > 0.1  # the heel's own velocity: half the steps in the air


@pytest.mark.parametrize("block", [7, 256, 32768])
def test_blocks_give_the_one_pass_bits(monkeypatch: pytest.MonkeyPatch, block: int) -> None:
    """A foot turning at random with a CoP that rolls in stance and sits below the frame in the swings:
    the rates made in blocks of rows are the one pass's bits."""
    n, h = 3000, 5
    rng = np.random.default_rng(3)
    theta = np.cumsum(rng.normal(0, 3e-3, (n, 3)), axis=0)
    angle = np.linalg.norm(theta, axis=1)
    axis = theta / np.maximum(angle, 1e-12)[:, None]
    q = np.column_stack([np.cos(angle / 2), axis * np.sin(angle / 2)[:, None]])
    p = np.cumsum(rng.normal(0, 1e-3, (n, 3)), axis=0)
    c = np.tile([0.0, 0.0, -D], (n, 1))
    stance = (np.arange(n) // 300) % 2 == 0
    c[stance, 0] = np.cumsum(rng.normal(0, 1e-3, n))[stance]
    _, once = _material_point(p, q, c, h, 1e-3)
    monkeypatch.setattr(kinematics, "_RATE_BLOCK", block)
    _, blocks = _material_point(p, q, c, h, 1e-3)
    assert np.array_equal(once, blocks)
