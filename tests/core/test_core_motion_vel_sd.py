# ruff: noqa: RUF002  (the maths is written as maths: sigma, minus)
"""The smoother's uncertainty (core/motion.py `Motion.vel_sd`) is that of its final estimate: the
posterior sd of the solve with exactly the feet the smoother kept, with the weights it gave them
(issue 23). Checked against the dense normal matrix's inverse, made here from the model (prior, the
IMU's process noise, each kept foot's odometry with variance σ² / weight), on walks of 200 knots.

Which solve made the estimate is read off the estimate itself: the base velocity at a knot's centre
row is that knot's smoothed v, so the final pass is the recorded `_pass` whose v are those."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from kin_gait import Slide, kin_log

from vsfs_cli.core import motion
from vsfs_cli.core.frames import world_acceleration
from vsfs_cli.core.motion import MotionParams, estimate_motion, relative_velocity

T = 1e-3
SLIDE = Slide(0, 1.1, 1.4, (0.2, 0.05))  # the left foot, while the right one swings (1.0-1.6 s)


def _dense_sd(weight: np.ndarray, dt: float, sigma: float, accel_noise: float, bias: float) -> np.ndarray:
    """(K,) sd of v per axis: the [v, v] entries of the inverse of the dense normal matrix, states
    [v_0, b_0, v_1, b_1, ...]: the prior on the first knot (v to 1 m/s, b to 0.2 m/s²), each step's
    residual x_k − F x_{k−1} with covariance diag(σ_a² dt, σ_b² dt), each foot's odometry of v_k."""
    K = len(weight)
    H = np.zeros((2 * K, 2 * K))
    H[0, 0], H[1, 1] = 1.0, 1.0 / 0.2**2
    F = np.array([[1.0, -dt], [0.0, 1.0]])
    Qi = np.diag([1.0 / (accel_noise**2 * dt), 1.0 / (bias**2 * dt)])
    for k in range(1, K):
        J = np.zeros((2, 2 * K))
        J[:, 2 * k : 2 * k + 2] = np.eye(2)
        J[:, 2 * k - 2 : 2 * k] = -F
        H += J.T @ Qi @ J
    for k in range(K):
        H[2 * k, 2 * k] += weight[k].sum() / sigma**2
    sd: np.ndarray = np.sqrt(np.diag(np.linalg.inv(H))[0::2])
    return sd


def _motion_and_final_weights(
    monkeypatch: pytest.MonkeyPatch, slides: tuple[Slide, ...], params: MotionParams | None
) -> tuple[Any, np.ndarray, np.ndarray, tuple[Any, ...]]:
    """The motion of a 2 s walk with 1 cm/s odometry noise, the knots' contact (K, 2), the weights of
    the pass that made its estimate (K, 2) and that pass's arguments."""
    log = kin_log(duration=2.0, slides=slides)
    a, _ = world_acceleration(log.acc, log.quat)
    u = np.stack([relative_velocity(log.quat, log.gyro, log.feet_imu[:, j], None, T, 5) for j in range(2)], 1)
    u += np.random.default_rng(1).normal(0.0, 0.01, u.shape)
    calls: list[tuple[tuple[Any, ...], np.ndarray]] = []
    production = motion._pass

    def record(*args: Any) -> np.ndarray:
        x = production(*args)
        calls.append((args, x))
        return x

    monkeypatch.setattr(motion, "_pass", record)
    m = estimate_motion(a, u, log.contact, T, params)
    monkeypatch.undo()
    W = MotionParams().knot_rows
    K = (len(log.t) - 1) // W
    centre = np.arange(K) * W + W // 2
    final = [args for args, x in calls if np.array_equal(x[:, :3], m.base_vel[centre])]
    assert final, "no pass made the estimate"
    args = final[-1]
    has = log.contact[: K * W].reshape(K, W, 2).all(axis=1)
    return m, has, args[2], args


@pytest.mark.parametrize(
    ("params", "weighted"),
    [
        (None, False),  # the drop rounds and the leave-out test drop the sliding foot's knots
        (MotionParams(gate=1e9, leave_out=False), True),  # nothing dropped: Huber's weights are final
    ],
)
def test_vel_sd_is_the_posterior_of_the_final_solve(
    monkeypatch: pytest.MonkeyPatch, params: MotionParams | None, weighted: bool
) -> None:
    m, has, weight, args = _motion_and_final_weights(monkeypatch, (SLIDE,), params)
    steps, _, _, dt, sigma, p = args
    K, W = len(steps), MotionParams().knot_rows
    centre = np.arange(K) * W + W // 2
    assert sigma == m.odometry_noise
    assert p.accel_noise == m.accel_noise
    if weighted:
        assert ((weight > 0) & (weight < 1)).any()  # the final solve is Huber-weighted
    else:
        dropped = has & (weight == 0)
        assert dropped.sum() >= 20  # the slide's knots (and a few by chance) are left out
        assert set(np.unique(weight)) <= {0.0, 1.0}
    want = _dense_sd(weight, dt, sigma, p.accel_noise, p.bias_walk)
    np.testing.assert_allclose(m.vel_sd[centre], want, rtol=1e-6)
    # the slide's knots, the IMU alone bridging them, are the least certain of the stance
    slide_knots = (centre >= 1100) & (centre < 1400)
    assert m.vel_sd[centre][slide_knots].max() > 2 * np.median(m.vel_sd[centre])
    # what the smoother kept is what `used` says, knot by knot
    np.testing.assert_array_equal(m.used[: K * W : W], weight > 0)
