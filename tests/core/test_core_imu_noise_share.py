"""The smoother's IMU noise (core/motion.py `_noise_levels`) on a log with a noisy gyro: the leg
odometry then scatters widely (a 200 Hz gyro with 5x noise: ~4 mm/s a knot), and the odometry-minus-IMU
differences' trim, set by that scatter, lets in the small slips and touch-down bursts whose size grows
with the knots between, which used to read the accelerometer 3x noisier than it is (the smoother then
followed a sliding foot in single support). The IMU's own steps bound its noise."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.core.motion import MotionParams, _noise_levels

K, DT = 4000, 0.01


def _walk(odometry_sd: float, imu_density: float, seed: int = 2) -> tuple[np.ndarray, ...]:
    """(meas (K, 2, 3), has (K, 2), steps (K, 3)): a base swaying at 1.7 Hz (smooth: a body's
    acceleration), both feet down, each foot's odometry with white errors common to both feet (the
    gyro's ω × r) and, every ~0.4 s, a creep of a few knots (2 cm/s, one foot), the IMU's steps with
    white noise of `imu_density` (m/s^1.5)."""
    rng = np.random.default_rng(seed)
    t = np.arange(K) * DT
    v = np.column_stack([0.1 * np.sin(2 * np.pi * 1.7 * t), 0.05 * np.cos(2 * np.pi * 0.85 * t), 0 * t])
    steps = np.diff(v, axis=0, prepend=v[:1]) + rng.normal(0.0, imu_density * np.sqrt(DT), (K, 3))
    steps[0] = 0.0
    gyro = rng.normal(0.0, odometry_sd, (K, 1, 3))
    meas = v[:, None, :] + gyro + rng.normal(0.0, 0.001, (K, 2, 3))
    for start in rng.choice(K - 10, K // 40, replace=False):
        foot, n = rng.integers(2), rng.integers(2, 8)
        meas[start : start + n, foot, 0] -= 0.02 * np.linspace(0.3, 1.0, n)  # the foot creeps: odometry off
    return meas, np.ones((K, 2), dtype=bool), steps


@pytest.mark.parametrize("odometry_sd", [0.001, 0.004])
def test_a_noisy_gyro_is_not_read_as_imu_noise(odometry_sd: float) -> None:
    p = MotionParams()
    _, density = _noise_levels(*_walk(odometry_sd, 0.008), DT, p)
    assert density == pytest.approx(0.008, rel=0.25)


def test_the_imu_floor_holds_for_a_quiet_imu() -> None:
    p = MotionParams()
    _, density = _noise_levels(*_walk(0.004, 0.001), DT, p)
    assert density == p.accel_noise
