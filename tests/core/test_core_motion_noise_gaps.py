"""The base-velocity smoother's noise levels (core/motion.py `_noise_levels`): leg-odometry errors that
are correlated from one knot to the next (the gyro's and the TF's ±rate_rows means reach into the
neighbouring knot) are not IMU noise; IMU noise is still measured where there is some."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.core.motion import MotionParams, _noise_levels

K, DT = 4000, 0.01


def _knots(odometry: np.ndarray, imu_density: float, seed: int = 1) -> tuple[np.ndarray, ...]:
    """(meas (K, 2, 3), has (K, 2), steps (K, 3)): a base whose velocity wanders, both feet down, each
    foot's odometry the true velocity plus `odometry` errors, the IMU's steps with white noise."""
    rng = np.random.default_rng(seed)
    true_steps = rng.normal(0.0, 0.02, (K, 3))
    v = np.cumsum(true_steps, axis=0)
    steps = true_steps + rng.normal(0.0, imu_density * np.sqrt(DT), (K, 3))
    meas = v[:, None, :] + odometry
    return meas, np.ones((K, 2), dtype=bool), steps


def test_odometry_errors_shared_by_neighbouring_knots_are_not_taken_for_imu_noise() -> None:
    rng = np.random.default_rng(0)
    white = rng.normal(0.0, 0.006, (K + 1, 2, 3))
    correlated = (white[1:] + white[:-1]) / np.sqrt(2)  # ρ = 0.5 between neighbouring knots
    p = MotionParams()
    sigma, density = _noise_levels(*_knots(correlated, 0.0), DT, p)
    # the IMU here is perfect: the floor, or the estimate's own scatter just above it (from neighbouring
    # knots it read sqrt(2 σ² ρ / dt) = 0.06 m/s^1.5, twelve times the floor)
    assert density < 2 * p.accel_noise
    assert sigma == pytest.approx(0.006, rel=0.1)


def test_imu_noise_is_measured() -> None:
    rng = np.random.default_rng(3)
    odometry = rng.normal(0.0, 0.004, (K, 2, 3))
    sigma, density = _noise_levels(*_knots(odometry, 0.03), DT, MotionParams())
    assert density == pytest.approx(0.03, rel=0.25)
    assert sigma == pytest.approx(0.004, rel=0.15)
