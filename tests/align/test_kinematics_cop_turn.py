"""A contact point that moves on the sole within the velocity's window (kinematics._add_cop_turn): the
rate is the window's mean of each row's own material-point velocity, as a 10 ms measurement of a
contact point sees it (the bench's truth: the material point at the contact point of each 1 ms sample,
averaged over 10 ms), not one row's point carried over rows whose contact was elsewhere. A foot pitching
at 3 rad/s moves its heel 0.3 m/s faster than its sole's centre, so where the point changes (a short
contact between flights, the CoP hold's edge, a CoP rolling along the sole) one point is 0.1-0.3 m/s
off. Synthetic: the landing of tests/align/test_kinematics_cop_hold.py."""

from __future__ import annotations

import numpy as np
from test_kinematics_cop_hold import HEEL, PITCH_RATE, SLIDE, STAMPS, D, N, T, _landing, _level

from vsfs_cli.align.kinematics import Wrench, _add_cop_turn, _contact_offset, _material_point
from vsfs_cli.model.rotation import rotate

H = 5  # the rate's half-window, rows


def _pose() -> tuple[np.ndarray, np.ndarray]:
    """The foot frame (N, 3), (N, 4) turning about its heel at PITCH_RATE while the heel slides at SLIDE."""
    t = np.arange(N) * T
    theta = 0.3 + PITCH_RATE * t
    q = np.column_stack([np.cos(theta / 2), np.zeros(N), np.sin(theta / 2), np.zeros(N)])
    heel_world = np.column_stack([SLIDE * t, np.zeros(N), np.zeros(N)])
    return heel_world - rotate(q, np.tile(HEEL, (N, 1))), q


def _own_velocity(q: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Each row's material-point velocity at its own contact point c (N, 3, foot frame), exactly: the
    heel's slide plus ω × (the point's offset from the heel)."""
    omega = np.tile([0.0, PITCH_RATE, 0.0], (N, 1))
    return np.array([SLIDE, 0.0, 0.0]) + np.cross(omega, rotate(q, c - HEEL))


def _window_mean(v: np.ndarray, k: np.ndarray) -> np.ndarray:
    c = np.concatenate([np.zeros((1, 3)), np.cumsum(v, axis=0)])
    out: np.ndarray = (c[k + H + 1] - c[k - H]) / (2 * H + 1)
    return out


def _held() -> np.ndarray:
    force, torque = _landing()
    unused = lambda: np.zeros((N, 4))  # noqa: E731  (the wrench is in the foot frame: no turn asked)
    return _contact_offset(None, "base_link", "l_sole", Wrench(force, torque, "l_sole"), unused,  # type: ignore[arg-type]
                           None, D, STAMPS, trusted_n=_level(force))  # fmt: skip


def test_the_rate_is_the_window_mean_of_each_rows_own_contact_point() -> None:
    """The contact offsets of a landing (the point below the frame in the swing, the heel held from
    20 ms before the first well-loaded row, then the CoP rolling): every row's rate is the mean of
    its window's own-point velocities within 5 mm/s, where one point is up to 0.27 m/s off."""
    held = _held()
    p, q = _pose()
    _, rate = _material_point(p, q, held, H, T)
    k = np.arange(H + 1, N - H - 1)
    mean = _window_mean(_own_velocity(q, held), k)
    assert np.linalg.norm(rate[k] - mean, axis=1).max() < 0.005
    one_point = _own_velocity(q, held)[k]  # a row's own point over its whole window (exact)
    moved = np.array([len({tuple(r) for r in held[i - H : i + H + 1]}) > 1 for i in k])
    assert moved.sum() > 20  # the hold's edge and the rolling CoP
    assert np.linalg.norm(one_point - mean, axis=1)[moved].max() > 0.1


def test_a_contact_between_two_flights_is_the_mean_of_its_points() -> None:
    """A 5 ms contact on the heel between two flights (the point below the frame): a row's window holds
    both, and its rate is their rows' mean, not the heel's velocity over the flights' rows too."""
    c = np.tile([0.0, 0.0, -D], (N, 1))
    c[100:105] = HEEL
    p, q = _pose()
    _, rate = _material_point(p, q, c, H, T)
    k = np.arange(95, 110)
    mean = _window_mean(_own_velocity(q, c), k)
    assert np.linalg.norm(rate[k] - mean, axis=1).max() < 0.005
    heel = _own_velocity(q, c)[102]
    assert np.linalg.norm(rate[102] - heel) > 0.1  # the heel's own velocity: 6 of 11 rows in the air


def _turn_by_definition(q: np.ndarray, c: np.ndarray, h: int, T: float) -> np.ndarray:
    """The mean over i in [k − h, k + h] of (R_{i+1} − R_{i−1}) (c_i − c_k) / 2T, row by row, for the rows
    whose window and its ±1 neighbours lie in the grid (the rest: 0)."""
    n = len(q)
    out = np.zeros((n, 3))
    for k in range(h + 1, n - h - 1):
        i = np.arange(k - h, k + h + 1)
        d = c[i] - c[k]
        out[k] = ((rotate(q[i + 1], d) - rotate(q[i - 1], d)) / (2 * T)).mean(axis=0)
    return out


def test_the_turn_is_its_definition_and_blocks_give_its_bits() -> None:
    """`_add_cop_turn` (the window's sum of Ṙ_i telescoped) against its definition row by row, on a
    foot turning at random with a CoP that rolls in stance and sits below the frame in the swings; and
    two blocks of rows, each given its h + 1 rows beyond, give the one pass's bits."""
    n, h, T = 3000, 5, 1e-3
    rng = np.random.default_rng(3)
    theta = np.cumsum(rng.normal(0, 3e-3, (n, 3)), axis=0)
    angle = np.linalg.norm(theta, axis=1)
    axis = theta / np.maximum(angle, 1e-12)[:, None]
    q = np.column_stack([np.cos(angle / 2), axis * np.sin(angle / 2)[:, None]])
    c = np.tile([0.0, 0.0, -D], (n, 1))
    stance = (np.arange(n) // 300) % 2 == 0
    c[stance, 0] = np.cumsum(rng.normal(0, 1e-3, n))[stance]
    want = _turn_by_definition(q, c, h, T)
    once = np.zeros((n, 3))
    _add_cop_turn(once, q, c, slice(0, n), h, T)
    np.testing.assert_allclose(once, want, rtol=0, atol=1e-9)
    assert np.abs(want).max() > 0.05  # m/s: the swing-stance edges
    one_point = np.array([len({tuple(r) for r in c[max(k - h, 0) : k + h + 1]}) == 1 for k in range(n)])
    assert one_point.sum() > 1000
    assert (once[one_point] == 0).all()  # left as they were: not even rounding
    split = np.zeros((n, 3))
    half = 1234
    _add_cop_turn(split[:half], q[: half + h + 1], c[: half + h + 1], slice(0, half), h, T)
    _add_cop_turn(split[half:], q[half - h - 1 :], c[half - h - 1 :], slice(h + 1, h + 1 + n - half), h, T)
    assert np.array_equal(once, split)
