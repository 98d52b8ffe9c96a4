"""The IMU's acceleration moved to the base (core/lever.py): in blocks of rows (issue 20: an hour's
segment needs no full-length temporaries) the same bits as one pass over the segment; the paper's
filter then gets the base's acceleration from an IMU off the base; without a gyro or a lever nothing
moves."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from core_gait import MASS, ZC, Gait, gait, quat_zyx, rot_zyx, second_difference

from vsfs_cli.core.frames import unit_quaternions
from vsfs_cli.core.lever import _BLOCK, _at_base, _lever_acceleration, to_base
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams
from vsfs_cli.model.rotation import rotate
from vsfs_cli.model.signals import GRAVITY, Signals

ROBOT = RobotParams(MASS, ZC)


@pytest.mark.parametrize("n", [2, 3, _BLOCK - 1, _BLOCK, _BLOCK + 1, 2 * _BLOCK + 2])
def test_blocks_give_the_one_pass_bits(n: int) -> None:
    rng = np.random.default_rng(n)
    acc, gyro = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    lever = np.array([0.1, -0.05, 0.17])
    one_pass = acc + rotate(unit_quaternions(quat), _lever_acceleration(gyro, lever, 0.001))
    np.testing.assert_array_equal(_at_base(acc, quat, gyro, lever, 0.001), one_pass)


def test_in_place_gives_the_same_bits() -> None:
    rng = np.random.default_rng(7)
    n = _BLOCK + 5
    acc, gyro = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    lever = np.array([0.0, 0.02, 0.3])
    expected = _at_base(acc, quat, gyro, lever, 0.002)
    moved = _at_base(acc, quat, gyro, lever, 0.002, out=acc)
    assert moved is acc
    np.testing.assert_array_equal(acc, expected)


def _offset_imu(
    g: Gait,
    lever: np.ndarray,
    sway: float = 1.0,
    gyro_noise: float = 0.0,
    bias: tuple[float, float] = (0.0, 0.0),
) -> Signals:
    """g's walk read by an IMU fixed to a trunk that sways in yaw and pitch, `lever` (IMU frame) away
    from the base's origin (g's CoM, whose acceleration the paper's filter wants): the IMU's point
    x_b − R r, its acceleration by second differences (not the lever formula under test), its specific
    force Rᵀ(a + bias + g e_z) (bias: world x, y), its gyro Rᵀ ω from the Euler rates (plus white
    noise of `gyro_noise` rad/s); `sway` scales the trunk's swaying."""
    t = g.t
    w = 2 * np.pi
    yaw, yaw_rate = 0.08 * sway * np.sin(w * t), 0.08 * sway * w * np.cos(w * t)
    pitch = 0.05 * sway * np.sin(2 * w * t + 0.5)
    pitch_rate = 0.05 * sway * 2 * w * np.cos(2 * w * t + 0.5)
    R = np.stack([rot_zyx(a, b) for a, b in zip(yaw, pitch, strict=True)])
    a_imu = np.column_stack([g.com_acc, 0 * t]) - second_difference(R @ lever)
    a_imu[:, 2] += GRAVITY
    a_imu[:, :2] += bias
    f = np.einsum("nji,nj->ni", R, a_imu)  # the specific force
    f += np.random.default_rng(1).normal(0.0, 0.01, f.shape)
    omega = np.column_stack([-pitch_rate * np.sin(yaw), pitch_rate * np.cos(yaw), yaw_rate])  # world
    gyro = np.einsum("nji,nj->ni", R, omega) + np.random.default_rng(2).normal(0.0, gyro_noise, omega.shape)
    return replace(g.sig, imu_acc=f, imu_quat=quat_zyx(yaw, pitch), imu_gyro=gyro, imu_lever=lever)


@pytest.fixture(scope="module")
def walk() -> Gait:
    return gait(duration=8.0, stand=1.0, acc_noise=0.01)


def test_the_paper_filter_gets_the_base_acceleration_from_an_offset_rotating_imu(walk: Gait) -> None:
    """17 cm below and off the base, on a trunk swaying in yaw and pitch, the IMU's point accelerates
    ~1 m/s² RMS apart from the base's: moved to the base, the filter's CoM acceleration is the base's to
    the noise's few mm/s², and the paper sees no slip on the clean walk; read as the base's, it is off by
    half a m/s² and the paper finds slips that are not there."""
    sig = _offset_imu(walk, np.array([-0.05, 0.03, -0.17]))
    settled = walk.t > 2.0
    for moved in (True, False):
        an = analyze_signals(
            sig if moved else replace(sig, imu_lever=None), ROBOT, FilterParams(), DetectParams()
        )
        e = an.estimate
        rms = np.sqrt(np.mean((e.com_acc - walk.com_acc)[settled] ** 2))
        slip = max(np.abs(e.slip_left).max(), np.abs(e.slip_right).max())
        if moved:
            assert rms < 0.01
            assert slip < 15
            assert an.events == ()
        else:  # the test's own check: without the move it fails
            assert rms > 0.2
            assert slip > 30
            assert len(an.events) > 5


def test_the_bias_lock_reads_a_still_offset_imu_through_its_noisy_gyro() -> None:
    """Standing still, the lever's acceleration is nought, but the gyro's central differences bring its
    noise over 1/T (0.002 rad/s, 17 cm: ~0.2 m/s², past the lock's stillness test): the lock reads the
    IMU's own point, as without a lever, and finds the accelerometer's bias."""
    g = gait(duration=4.0, stand=1.5, acc_noise=0.01)
    sig = _offset_imu(g, np.array([-0.05, 0.03, -0.17]), sway=0.0, gyro_noise=0.002, bias=(0.04, -0.03))
    moved = analyze_signals(sig, ROBOT, FilterParams(), DetectParams())
    plain = analyze_signals(replace(sig, imu_lever=None), ROBOT, FilterParams(), DetectParams())
    assert not [w for w in moved.warnings if "bias lock" in w]
    np.testing.assert_allclose(moved.bias, [0.04, -0.03], atol=0.003)
    np.testing.assert_array_equal(moved.bias, plain.bias)


@pytest.mark.parametrize("given", ["gyro", "lever"])
def test_without_gyro_or_lever_nothing_moves(walk: Gait, given: str) -> None:
    """The bench layout (the IMU at the base's origin: no lever) or a log without a gyro: the same bits
    as the analysis without either."""
    n = len(walk.sig)
    extra = (
        {"imu_gyro": np.full((n, 3), 0.3)} if given == "gyro" else {"imu_lever": np.array([0.0, 0.1, 0.2])}
    )
    plain = analyze_signals(walk.sig, ROBOT, FilterParams(), DetectParams()).estimate
    other = analyze_signals(replace(walk.sig, **extra), ROBOT, FilterParams(), DetectParams()).estimate
    for name in ("com", "com_vel", "com_acc", "ext_force", "slip_left", "slip_right"):
        np.testing.assert_array_equal(getattr(other, name), getattr(plain, name))


def test_a_single_row_segment_is_not_moved() -> None:
    n = 6
    rng = np.random.default_rng(3)
    sig = Signals(
        stamp_ns=np.arange(n, dtype=np.int64) * 1_000_000, imu_acc=rng.normal(size=(n, 3)),
        imu_quat=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), left_force=np.zeros((n, 3)),
        right_force=np.zeros((n, 3)), zmp=np.zeros((n, 2)), segments=((0, 1), (2, 6)),
        imu_gyro=rng.normal(size=(n, 3)), imu_lever=np.array([0.0, 0.0, 0.2]),
    )  # fmt: skip
    acc = rng.normal(size=(n, 3))
    moved = acc.copy()
    to_base(moved, sig)
    np.testing.assert_array_equal(moved[:2], acc[:2])  # the single row and the gap row
    np.testing.assert_array_equal(
        moved[2:], _at_base(acc[2:], sig.imu_quat[2:], sig.imu_gyro[2:], sig.imu_lever, 1e-3)
    )
