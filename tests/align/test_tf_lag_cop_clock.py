"""The TF's lag taken out of the TF alone (grid._without_tf_lag's second pass). A contact point is the
foot's pose from TF (the TF's clock) with the centre of pressure from the wrench (the F/T sensor's, the
IMU's clock) on it: shifting the made points by the lag moves the CoP by the lag too. Synthetic: a base
swaying over a left foot that rocks heel to toe about the point it stands on (that point still), its CoP
stepping from heel to toe and back where the foot is flat, the TF stamped 8 ms before the instant it
holds."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.align.feet import Foot
from vsfs_cli.align.grid import _kinematics_on, _without_tf_lag
from vsfs_cli.align.kinematics import Kinematics, Wrench, foot_kinematics
from vsfs_cli.align.tftree import TfTree
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import Transforms

T, N, LAG_NS = 0.001, 12_000, 8_000_000
STAMPS = 10**18 + np.arange(N, dtype=np.int64) * 1_000_000
D = 0.05  # the sole below the foot frame
HEEL, TOE = np.array([-0.1, 0.0, -D]), np.array([0.1, 0.0, -D])
ROCK = 0.1  # rad: the foot's pitch amplitude; flat (and its CoP stepping) at every whole second
G = np.array([0.0, 0.0, 9.81])
SWAY = [(0.04, 0.55), (0.01, 1.7), (0.002, 4.5), (0.0008, 9.0)]  # (m, Hz), as test_tf_lag's walk


def _base(t: np.ndarray, order: int) -> np.ndarray:
    """The base's (the IMU's) world position's `order`-th derivative (N, 3)."""
    out = np.zeros((len(t), 3))
    for k, (amp, hz) in enumerate(SWAY):
        w = 2 * np.pi * hz
        for axis in (0, 1):
            out[:, axis] += amp * w**order * np.sin(w * t + 0.7 * k + 1.3 * axis + order * np.pi / 2)
    return out


def _foot(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(the left foot frame's position and orientation in the base frame, its CoP in the foot frame) at
    true times t: pitching about its toe while the pitch is positive, about its heel while negative, so
    that the CoP (the pivot) is a still world point; at a whole second the foot is flat and both are."""
    pitch = ROCK * np.sin(np.pi * t)
    c = np.where((pitch >= 0)[:, None], TOE, HEEL)
    cos, sin = np.cos(pitch), np.sin(pitch)
    turned = np.column_stack([c[:, 0] * cos + c[:, 2] * sin, c[:, 1], -c[:, 0] * sin + c[:, 2] * cos])
    pivot_world = np.array([0.0, 0.1, -0.8]) + c  # where the flat foot's sole point stands
    p = pivot_world - turned - _base(t, 0)
    q = np.column_stack([np.cos(pitch / 2), 0 * pitch, np.sin(pitch / 2), 0 * pitch])
    return p, q, c


def _tree(lag_ns: int) -> TfTree:
    """base_link -> l_foot, r_foot sampled at every grid instant, stamped lag_ns before it."""
    t = (STAMPS - STAMPS[0]) / 1e9
    p, q, _ = _foot(t)
    right = np.array([0.0, -0.1, -0.8]) - _base(t, 0)
    still = np.tile([1.0, 0.0, 0.0, 0.0], (N, 1))
    stamp = np.concatenate([STAMPS, STAMPS]) - lag_ns
    tf = Transforms.from_names(["base_link"] * 2 * N, ["l_foot"] * N + ["r_foot"] * N, stamp, stamp,
                               np.concatenate([p, right]), np.concatenate([q, still]),
                               np.zeros(2 * N, dtype=bool))  # fmt: skip
    return TfTree(tf)


def _feet() -> dict[str, Foot]:
    """The wrenches on the grid, in the foot frames: 600 N on the left at its CoP, the right unloaded."""
    _, _, c = _foot((STAMPS - STAMPS[0]) / 1e9)
    f = np.tile([0.0, 0.0, 600.0], (N, 1))
    return {"left": Foot(f, np.cross(c, f), "l_foot"), "right": Foot(0 * f, 0 * f, "r_foot")}


def _kin(tree: TfTree, feet: dict[str, Foot]) -> Kinematics:
    wrenches = {leg: Wrench(f.force, f.torque, f.frame_id) for leg, f in feet.items()}
    kin, _ = foot_kinematics(tree, STAMPS, ChannelParams(), "base_link", wrenches, QUAT, D)
    assert kin is not None
    return kin


QUAT = np.tile([1.0, 0.0, 0.0, 0.0], (N, 1))  # the IMU level, at the base's origin


def _undone(second_pass: bool) -> tuple[dict[str, object], Kinematics]:
    """(_without_tf_lag's output on the lagging TF, the kinematics of the TF on the IMU's clock)."""
    feet, tree = _feet(), _tree(LAG_NS)
    acc = _base((STAMPS - STAMPS[0]) / 1e9, 2) + G  # the IMU's specific force, its axes the world's
    kin = _kin(tree, feet)
    extra: dict[str, object] = {"left_in_imu": kin.left, "right_in_imu": kin.right, "kin": kin,
                                "left_rate_in_imu": kin.left_rate,
                                "right_rate_in_imu": kin.right_rate}  # fmt: skip
    redo = _kinematics_on(tree, ChannelParams(), "base_link", STAMPS, D, feet, QUAT) if second_pass else None
    out, _ = _without_tf_lag(extra, STAMPS, (), acc, QUAT, feet, redo)
    return out, _kin(_tree(0), feet)


def _near_steps() -> np.ndarray:
    """The rows within 20 ms of a CoP step (a whole second), away from the log's ends."""
    t = (STAMPS - STAMPS[0]) / 1e9
    near = np.abs(t - np.round(t)) < 0.02
    near[:1500], near[-1500:] = False, False
    return near


@pytest.fixture(scope="module")
def shifted_points() -> tuple[dict[str, object], Kinematics]:
    return _undone(second_pass=False)


@pytest.fixture(scope="module")
def made_again() -> tuple[dict[str, object], Kinematics]:
    return _undone(second_pass=True)


def test_shifting_the_made_points_moves_the_cop_off_its_clock(
    shifted_points: tuple[dict[str, object], Kinematics],
) -> None:
    """What main did (the points shifted whole): the lag is found, but for 8 rows after each step the
    point is on the sole's other end, and its velocity that end's."""
    out, truth = shifted_points
    lag = out["tf_lag"]
    assert isinstance(lag, dict)
    assert lag["applied"]
    assert lag["estimate_ms"] == pytest.approx(8.0, abs=0.5)
    near = _near_steps()
    left, rate = np.asarray(out["left_in_imu"]), np.asarray(out["left_rate_in_imu"])
    assert np.abs(left - truth.left)[near].max() > 0.15
    assert np.abs(rate - truth.left_rate)[near].max() > 0.04


def test_the_tf_alone_put_on_the_imus_clock_keeps_the_cop_on_its_own(
    made_again: tuple[dict[str, object], Kinematics],
) -> None:
    out, truth = made_again
    lag = out["tf_lag"]
    assert isinstance(lag, dict)
    assert lag["applied"]
    assert lag["estimate_ms"] == pytest.approx(8.0, abs=0.3)
    inner = slice(1500, -1500)
    left, rate = np.asarray(out["left_in_imu"]), np.asarray(out["left_rate_in_imu"])
    assert np.abs(left - truth.left)[inner].max() < 0.001
    assert np.abs(rate - truth.left_rate)[inner].max() < 0.005
    # the contact point is the still pivot: its velocity is the base's alone (leg odometry's premise),
    # but where the ±5 rows of its difference reach across a step (the foot turning about the other end)
    t = (STAMPS - STAMPS[0]) / 1e9
    pivot = np.abs(t - np.round(t)) > 0.006
    pivot[:1500], pivot[-1500:] = False, False
    v = rate + _base(t, 1)
    assert np.abs(v[pivot]).max() < 0.005
