"""Base and contact-point velocities against a synthetic log whose answer is known (kin_gait.py)."""

from __future__ import annotations

import numpy as np
from kin_gait import Slide, kin_log

from vsfs_cli.core.frames import world_acceleration
from vsfs_cli.core.motion import MotionParams, estimate_motion, relative_velocity

T = 1e-3


def _motion(log, params=None, noise=0.0, seed=0):  # type: ignore[no-untyped-def]
    a, _ = world_acceleration(log.acc, log.quat)
    u = np.stack([relative_velocity(log.quat, log.gyro, log.feet_imu[:, j], None, T, 5) for j in range(2)], 1)
    if noise:
        u = u + np.random.default_rng(seed).normal(0.0, noise, u.shape)
    return estimate_motion(a, u, log.contact, T, params)


def _inside(log, slide: Slide, margin: float = 0.03):  # type: ignore[no-untyped-def]
    return (log.t >= slide.start_s + margin) & (log.t < slide.end_s - margin)


def test_relative_velocity_is_the_rate_of_the_world_vector() -> None:
    log = kin_log()
    u = relative_velocity(log.quat, log.gyro, log.feet_imu[:, 0], None, T, 5)
    # R(ω × r + ṙ) = d(R r)/dt: the foot's world position relative to the IMU, differentiated
    c, s = log.quat[:, 0], log.quat[:, 3]
    yaw = 2 * np.arctan2(s, c)
    r = log.feet_imu[:, 0]
    world = np.column_stack(
        [np.cos(yaw) * r[:, 0] - np.sin(yaw) * r[:, 1], np.sin(yaw) * r[:, 0] + np.cos(yaw) * r[:, 1]]
    )
    want = np.gradient(world, T, axis=0)
    assert np.abs(u[10:-10, :2] - want[10:-10]).max() < 2e-4


def test_clean_walk_base_velocity_and_still_feet() -> None:
    log = kin_log()
    m = _motion(log)
    assert np.abs(m.base_vel - log.base_vel).max() < 2e-3
    for j in range(2):
        assert np.abs(m.contact_vel[log.contact[:, j], j, :2]).max() < 3e-3
    assert m.used[log.contact].mean() > 0.95


def test_a_sliding_foot_is_gated_out_and_its_speed_measured() -> None:
    slide = Slide(0, 3.0, 3.3, (0.2, 0.05))
    log = kin_log(slides=(slide,))
    m = _motion(log)
    inside = _inside(log, slide)
    np.testing.assert_allclose(
        m.contact_vel[inside, 0, :2], np.broadcast_to([0.2, 0.05], (inside.sum(), 2)), atol=3e-3
    )
    assert (
        np.abs(m.contact_vel[inside, 1, :2]).max() < 3e-3
    )  # the other foot: still, and not on the left's account
    assert not m.used[inside, 0].any()
    assert m.used[inside, 1].all()
    assert np.abs(m.base_vel - log.base_vel).max() < 3e-3


def test_both_feet_sliding_the_imu_carries_the_base() -> None:
    slides = (Slide(0, 3.0, 3.4, (0.2, 0.0)), Slide(1, 3.0, 3.4, (0.2, 0.0)))
    log = kin_log(slides=slides)
    m = _motion(log)
    inside = _inside(log, slides[0])
    assert not m.used[inside].any()
    assert np.abs(m.base_vel[inside] - log.base_vel[inside]).max() < 5e-3
    for j in range(2):
        np.testing.assert_allclose(m.contact_vel[inside, j, 0], 0.2, atol=5e-3)


def test_feet_sliding_from_the_first_knot_do_not_lock_the_estimate() -> None:
    """Both feet slide together at 0.3 m/s from the log's first row for 0.2 s, then hold. The forward
    gate this replaced believed the first feet, followed them, then rejected the holding feet (an
    estimate 0.13 m/s off half a second later); the robust smoother weighs the whole log. It keeps
    the holding feet again from 0.47 s (the drop rounds leave both out to there, the IMU carrying
    v_b: `used` is what the smoother kept), and they agree with its estimate from the slide's end."""
    slides = (Slide(0, 0.0, 0.2, (0.3, 0.0)), Slide(1, 0.0, 0.2, (0.3, 0.0)))
    log = kin_log(slides=slides)
    m = _motion(log)
    inside, after = _inside(log, slides[0]), log.t > 0.3
    assert np.abs(m.base_vel[:, :2] - log.base_vel[:, :2]).max() < 5e-3
    assert not m.used[inside].any()
    for j in range(2):
        assert np.abs(m.contact_vel[after & log.contact[:, j], j, :2]).max() < 5e-3
    assert m.used[(log.t > 0.5)[:, None] & log.contact].mean() > 0.99
    for j in range(2):
        np.testing.assert_allclose(m.contact_vel[inside, j, 0], 0.3, atol=5e-3)


def test_leg_odometry_noise_is_measured() -> None:
    log = kin_log()
    # white noise on u, averaged over a knot's 11 rows: sigma / sqrt(11) per knot
    m = _motion(log, MotionParams(min_odometry_noise=1e-4), noise=0.03)
    assert 0.7 * 0.03 / np.sqrt(11) < m.odometry_noise < 1.3 * 0.03 / np.sqrt(11)
    assert _motion(log).odometry_noise == MotionParams().min_odometry_noise  # no noise: the floor


def test_short_segment_falls_back_to_the_imu_integral() -> None:
    log = kin_log(duration=0.015)
    m = _motion(log)
    assert m.base_vel.shape == (15, 3)
    assert not m.used.any()
