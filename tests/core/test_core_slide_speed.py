"""Slip speed during a slide of known speed profile: the estimate follows it (core/motion.py), and the
bench compares peaks at the estimate's own 10 ms bandwidth (sim/physics/score.py band_speed)."""

from __future__ import annotations

import numpy as np
import pytest
from kin_gait import KinLog, Slide, kin_log

from vsfs_cli.core.frames import world_acceleration
from vsfs_cli.core.motion import Motion, MotionParams, estimate_motion, relative_velocity
from vsfs_cli.sim.physics.score import band_peak, band_speed

T = 1e-3
SLIDE = (3.0, 3.3)  # s: the left foot's slide
SWING = (2.9, 3.45)  # s: the right foot swings meanwhile, the left foot is alone on the ground


def _profile(speeds: np.ndarray, start: float = SLIDE[0]) -> tuple[Slide, ...]:
    """The left foot sliding along x (and a third of it along y) at speeds[k] during row k."""
    return tuple(
        Slide(0, start + k * T, start + (k + 1) * T, (float(v), float(v) / 3)) for k, v in enumerate(speeds)
    )


def _ramp(rise_s: float, hold_s: float, peak: float) -> np.ndarray:
    n = round(rise_s / T)
    return np.concatenate([np.arange(1, n + 1) / n * peak, np.full(round(hold_s / T), peak)])


def _estimate(log: KinLog, params: MotionParams, noise: float = 0.002) -> Motion:
    a, _ = world_acceleration(log.acc, log.quat)
    u = np.stack([relative_velocity(log.quat, log.gyro, log.feet_imu[:, j], None, T, 5) for j in range(2)], 1)
    u = u + np.random.default_rng(1).normal(0.0, noise, u.shape)
    return estimate_motion(a, u, log.contact, T, params)


def _speeds(log: KinLog, m: Motion) -> tuple[np.ndarray, np.ndarray]:
    est = np.hypot(m.contact_vel[:, 0, 0], m.contact_vel[:, 0, 1])
    true = np.hypot(log.foot_vel[:, 0, 0], log.foot_vel[:, 0, 1])
    return est, true


@pytest.mark.parametrize("accel_noise", [0.005, 0.02, 0.03])
def test_a_slide_that_speeds_up_gently_alone_on_the_ground_is_measured(accel_noise: float) -> None:
    """The left foot, alone on the ground, slides up to 0.126 m/s over 150 ms (0.8 m/s²) and holds that
    speed 150 ms. With an IMU as noisy as the bench's imperfect-sensor logs measure (0.02-0.03
    m/s^1.5) the smoother followed the foot instead (its odometry the only one, and each knot's change
    within the IMU's process noise): main read a peak near 0.06 m/s and about 4 of 28 mm. Tested against
    the estimate without that foot, its slide is left out and the IMU carries the base."""
    log = kin_log(slides=_profile(_ramp(0.15, 0.15, 0.12)), swing=SWING)
    est, true = _speeds(log, _estimate(log, MotionParams(accel_noise=accel_noise)))
    inside = (log.t >= SLIDE[0]) & (log.t < SLIDE[1])
    assert abs(est[inside].max() - true[inside].max()) < 0.01
    assert abs(est[inside].mean() - true[inside].mean()) < 0.02
    assert abs(est[inside].sum() - true[inside].sum()) * T < 0.25 * true[inside].sum() * T


@pytest.mark.parametrize("accel_noise", [0.005, 0.03])
def test_holding_feet_stay_still_and_used_with_a_noisy_imu(accel_noise: float) -> None:
    """The test without the foot must not throw out holding feet: over a walk with a long single
    support and leg-odometry noise, the feet in contact read < 1 cm/s and nearly all are used."""
    log = kin_log(swing=SWING)
    m = _estimate(log, MotionParams(accel_noise=accel_noise), noise=0.005)
    assert np.abs(m.base_vel - log.base_vel).max() < 0.01
    assert m.used[log.contact].mean() > 0.95
    for j in range(2):
        speed = np.hypot(m.contact_vel[log.contact[:, j], j, 0], m.contact_vel[log.contact[:, j], j, 1])
        assert np.sqrt(np.mean(speed**2)) < 0.01


def test_the_estimate_is_the_truth_at_10_ms() -> None:
    """A landing skid: 0.3 m/s decaying to nothing in 40 ms. Its 1 ms peak is no speed the estimate (a
    central difference over ±5 rows) can reach; the same profile averaged over 10 ms (band_speed) is:
    the bench's peak-speed definition measures the estimator, not the truth's sampling."""
    speeds = 0.3 * np.exp(-3 * (np.arange(40) + 0.5) / 40)
    log = kin_log(slides=_profile(speeds), swing=(1.0, 1.6))
    est, true = _speeds(log, _estimate(log, MotionParams(), noise=0.0))
    rows = np.flatnonzero((log.t >= 2.95) & (log.t < 3.1))
    sliding = true > 0.02
    band = band_speed(log.foot_vel[:, 0], T)
    at_10ms = band_peak(band, sliding, int(rows[0]), int(rows[-1]) + 1)
    raw = true[rows].max()
    assert raw - at_10ms > 0.05  # the 1 ms peak: far above any 10 ms view of the same slide
    assert abs(est[rows].max() - at_10ms) < 0.01
