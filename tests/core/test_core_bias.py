"""IMU bias lock at a standing start."""

from __future__ import annotations

import numpy as np
from core_gait import MASS, ZC, gait

from vsfs_cli.core.bias import standing_bias
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams


def test_bias_lock_removes_a_known_world_bias() -> None:
    bias = (0.08, -0.05)  # m/s², world x, y; the IMU is yawed 40° and tilted, so it is not IMU-axis aligned
    g = gait(duration=5.0, stand=1.5, acc_bias=bias, acc_noise=0.01, yaw=np.radians(40), roll=0.03)
    an = analyze_signals(g.sig, RobotParams(MASS, ZC), FilterParams(), DetectParams())
    np.testing.assert_allclose(an.bias, bias, atol=0.003)
    assert not any("bias" in w for w in an.warnings)
    off = analyze_signals(g.sig, RobotParams(MASS, ZC), FilterParams(bias_lock=False), DetectParams())
    np.testing.assert_array_equal(off.bias, 0.0)
    # with the bias removed the filter's c̈ follows the truth; without, it is off by about the bias
    walking = g.t > 2.5
    err_on = np.abs(an.estimate.com_acc - g.com_acc)[walking].mean(axis=0)
    err_off = np.abs(off.estimate.com_acc - g.com_acc)[walking].mean(axis=0)
    assert np.all(err_on < 0.01)
    assert np.all(err_off > 0.03)


def test_bias_lock_skipped_when_the_log_does_not_start_standing() -> None:
    g = gait(duration=3.0, stand=0.0, ramp=0.2)
    an = analyze_signals(g.sig, RobotParams(MASS, ZC), FilterParams(), DetectParams())
    np.testing.assert_array_equal(an.bias, 0.0)
    assert any("no standing period at the start" in w and "bias lock skipped" in w for w in an.warnings)


def test_standing_still_needs_low_variance_not_only_contact() -> None:
    rng = np.random.default_rng(0)
    n = 2000
    contact = np.ones((n, 2), dtype=bool)
    still = np.column_stack([0.1 + rng.normal(0, 0.01, n), rng.normal(0, 0.01, n)])
    lock = standing_bias(still, contact, 1e-3)
    assert lock.locked
    assert lock.rows == n
    np.testing.assert_allclose(lock.bias, [0.1, 0.0], atol=0.002)
    swaying = still + np.column_stack([np.zeros(n), 0.5 * np.sin(np.arange(n) * 1e-3 * 2 * np.pi)])
    lock = standing_bias(swaying, contact, 1e-3)
    assert not lock.locked
    assert "moving" in lock.reason
    contact[300:, 1] = False
    assert not standing_bias(still, contact, 1e-3).locked


def test_bias_lock_ignores_the_lipm_preview_before_the_first_step() -> None:
    """Before the first step the CoM starts moving towards the stance foot with both feet loaded: the
    lateral acceleration grows like e^{ω(t − t1)}, far below the noise at first. It must not leak in."""
    rng = np.random.default_rng(1)
    T, n, t1, w = 1e-3, 2000, 2.0, 3.5
    t = np.arange(n) * T
    acc = np.column_stack([0.08 + rng.normal(0, 0.015, n), -0.06 - 0.3 * np.exp(w * (t - t1))])
    acc[:, 1] += rng.normal(0, 0.015, n)
    lock = standing_bias(acc, np.ones((n, 2), dtype=bool), T)
    assert lock.locked
    np.testing.assert_allclose(lock.bias, [0.08, -0.06], atol=0.004)
    assert lock.rows < 1500  # it stopped before the sway got large


def test_a_skipped_lock_says_what_the_user_can_do() -> None:
    """Issue 14, item 7: the message names the remedy, not only the fact."""
    n = 2000
    acc = np.zeros((n, 2))
    acc[:, 0] = np.linspace(0.0, 1.0, n)  # moving from the start
    lock = standing_bias(acc, np.ones((n, 2), dtype=bool), 1e-3)
    assert not lock.locked
    assert "standing still" in lock.reason
    assert "bias_lock = false" in lock.reason


def test_a_slow_sensor_interpolated_onto_the_grid_still_locks() -> None:
    """Standing still, IMU at 200 Hz linearly interpolated to 1 kHz: correlated rows are not motion."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 2.0, 1e-3)
    raw_t = np.arange(0, 2.0 + 5e-3, 5e-3)
    locks = []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        raw = 0.02 * rng.standard_normal((len(raw_t), 2)) + [0.03, -0.02]
        acc = np.column_stack([np.interp(t, raw_t, raw[:, i]) for i in range(2)])
        locks.append(standing_bias(acc, np.ones((len(t), 2), dtype=bool), 1e-3))
    assert all(lock.locked for lock in locks), [lock.reason for lock in locks if not lock.locked]
    for lock in locks:
        np.testing.assert_allclose(lock.bias, [0.03, -0.02], atol=0.01)
