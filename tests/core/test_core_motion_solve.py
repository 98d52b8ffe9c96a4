"""The smoother's one-solve form (core/motion.py `_pass`) against its oracle, the Kalman filter + RTS
smoother as plain loops (motion_reference.py), and the block-tridiagonal solve (core/blocktri.py) against
a dense one and against its former stacked-blocks form; the per-row velocity and the relative
velocities of both feet against their per-row and per-foot forms, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from kin_gait import Slide, kin_log
from motion_reference import pass_reference, robust_smooth_reference, solve_block_tridiagonal_stacked

from vsfs_cli.core import motion
from vsfs_cli.core.blocktri import solve_block_tridiagonal
from vsfs_cli.core.frames import world_acceleration
from vsfs_cli.core.motion import (
    MotionParams,
    estimate_motion,
    relative_velocities,
    relative_velocity,
)

T = 1e-3
TOL = 1e-7  # m/s; the issue asks for 1e-6: ~1e-14 with feet, ~3e-9 with the IMU alone (only the prior pins v)


def _inputs(log, noise: float = 0.0):  # type: ignore[no-untyped-def]
    a, _ = world_acceleration(log.acc, log.quat)
    u = np.stack([relative_velocity(log.quat, log.gyro, log.feet_imu[:, j], None, T, 5) for j in range(2)], 1)
    if noise:
        u = u + np.random.default_rng(1).normal(0.0, noise, u.shape)
    return a, u, log.contact


def _both(monkeypatch: pytest.MonkeyPatch, acc, u, contact, params=None):  # type: ignore[no-untyped-def]
    """estimate_motion with today's smoother and with the oracle in its place; and the oracle's calls."""
    calls: list[tuple[object, ...]] = []

    def oracle(*args):  # type: ignore[no-untyped-def]
        calls.append(args)
        return robust_smooth_reference(*args)

    new = estimate_motion(acc, u, contact, T, params)
    monkeypatch.setattr(motion, "_robust_smooth", oracle)
    old = estimate_motion(acc, u, contact, T, params)
    monkeypatch.undo()
    return new, old, calls


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 8, 33, 64, 257])
def test_block_tridiagonal_solve_matches_a_dense_solve(n: int) -> None:
    rng = np.random.default_rng(n)
    upper = rng.normal(size=(n - 1, 2, 2))
    H = np.zeros((2 * n, 2 * n))
    for k in range(n - 1):
        H[2 * k : 2 * k + 2, 2 * k + 2 : 2 * k + 4] = upper[k]
        H[2 * k + 2 : 2 * k + 4, 2 * k : 2 * k + 2] = upper[k].T
    # diagonally dominant blocks: H is symmetric positive definite
    diag = np.zeros((n, 2, 2))
    for k in range(n):
        m = rng.normal(size=(2, 2))
        diag[k] = m @ m.T + 5.0 * np.eye(2)
        H[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = diag[k]
    g = rng.normal(size=(n, 2, 3))
    want = np.linalg.solve(H, g.reshape(2 * n, 3)).reshape(n, 2, 3)
    np.testing.assert_allclose(solve_block_tridiagonal(diag, upper, g), want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(solve_block_tridiagonal_stacked(diag, upper, g), want, rtol=0, atol=1e-12)


def test_the_smoothers_system_solves_as_with_stacked_blocks() -> None:
    """30 k knots of the smoother's own H (the size of a 5-minute log, ill-conditioned as it is: the
    bias is barely observed) with Huber-like weights: the entry-by-entry solve gives the stacked
    form's estimates to 1e-9 of their size."""
    rng = np.random.default_rng(7)
    K, dt = 30_000, 0.01
    weight = rng.uniform(0.0, 1.0, (K, 2)) * (rng.uniform(size=(K, 2)) > 0.2)
    diag, upper = motion._normal_matrix(weight, dt, 0.004, MotionParams(accel_noise=0.02))
    g = rng.normal(size=(K, 2, 3))
    want = solve_block_tridiagonal_stacked(diag, upper, g)
    got = solve_block_tridiagonal(diag, upper, g)
    assert np.abs(got - want).max() <= 1e-9 * np.abs(want).max()


@pytest.mark.parametrize(("n", "W"), [(21, 10), (25, 10), (1000, 10), (70_001, 10), (999, 4)])
def test_rows_between_knots_are_the_per_row_form_bit_for_bit(n: int, W: int) -> None:
    """`_rows` by windows of knots (in blocks of them) against `_rows_of` on every row at once."""
    rng = np.random.default_rng(n)
    K = (n - 1) // W
    centre = np.arange(K) * W + W // 2
    x, integ = rng.normal(size=(K, 6)), np.cumsum(rng.normal(size=(n, 3)), axis=0)
    want = motion._rows_of(x, integ, centre, W, T, np.arange(n))
    got = motion._rows(x, integ, centre, W, T, n)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))  # bit for bit, zeros' signs too


@pytest.mark.parametrize("gyro", [True, False])
def test_relative_velocities_of_both_feet_are_each_foots(monkeypatch: pytest.MonkeyPatch, gyro: bool) -> None:
    """Both feet in one pass (R(q) made once a row), moved to a point of the IMU's body: the bits of
    `relative_velocity` foot by foot on r − shift, in the same blocks of rows (97)."""
    log = kin_log(duration=1.0)
    rng = np.random.default_rng(6)
    feet = [(log.feet_imu[:, j], rng.normal(0.0, 0.05, (len(log.t), 3))) for j in range(2)]
    shift = np.array([0.01, -0.02, 0.03])
    g = log.gyro if gyro else None
    monkeypatch.setattr(motion, "_ROWS_BLOCK", 97)
    want = np.stack([relative_velocity(log.quat, g, r - shift, rr, T, 5) for r, rr in feet], axis=1)
    np.testing.assert_array_equal(relative_velocities(log.quat, g, feet, T, 5, shift), want)


def test_one_pass_with_any_weights_matches_the_filter_and_smoother() -> None:
    """Fractional (Huber) weights, left-out feet and the first knot's prior from the kept feet only."""
    rng = np.random.default_rng(3)
    K, dt = 150, 0.01
    steps = rng.normal(0.0, 1e-3, (K, 3))
    meas = rng.normal(0.3, 0.02, (K, 2, 3))
    weight = rng.uniform(0.0, 1.0, (K, 2)) * (rng.uniform(size=(K, 2)) > 0.3)
    weight[0] = [0.0, 0.7]
    p = MotionParams(accel_noise=0.02)
    new = motion._pass(steps, meas, weight, dt, 0.004, p)
    old = pass_reference(steps, meas, weight, dt, 0.004, p)
    assert np.abs(new - old).max() < TOL
    assert np.abs(new[:, :3] - 0.3).max() < 0.1  # a real estimate, not zeros on both sides


def test_clean_walk_agrees_with_the_oracle(monkeypatch: pytest.MonkeyPatch) -> None:
    new, old, calls = _both(monkeypatch, *_inputs(kin_log(), noise=0.01))
    assert len(calls) == 1
    assert np.abs(new.base_vel - old.base_vel).max() < TOL
    np.testing.assert_array_equal(new.used, old.used)


@pytest.mark.parametrize(
    "slides",
    [
        (Slide(0, 3.0, 3.3, (0.2, 0.05)),),
        (Slide(0, 3.0, 3.4, (0.2, 0.0)), Slide(1, 3.0, 3.4, (0.2, 0.0))),
        (Slide(0, 0.0, 0.2, (0.3, 0.0)), Slide(1, 0.0, 0.2, (0.3, 0.0))),  # from the first knot
    ],
)
def test_huber_weights_and_dropped_feet_agree_with_the_oracle(
    monkeypatch: pytest.MonkeyPatch, slides: tuple[Slide, ...]
) -> None:
    new, old, _ = _both(monkeypatch, *_inputs(kin_log(slides=slides), noise=0.005))
    assert np.abs(new.base_vel - old.base_vel).max() < TOL
    np.testing.assert_array_equal(new.used, old.used)
    contact = kin_log(slides=slides).contact
    assert (contact & ~new.used).any()  # feet were dropped: the drop rounds ran


def test_no_foot_the_imu_alone_agrees_with_the_oracle(monkeypatch: pytest.MonkeyPatch) -> None:
    a, u, contact = _inputs(kin_log(duration=3.0))
    new, old, _ = _both(monkeypatch, a, u, np.zeros_like(contact))
    assert np.abs(new.base_vel - old.base_vel).max() < TOL
    assert not new.used.any()


@pytest.mark.parametrize("rows", [21, 22, 31, 32, 45, 64])
def test_short_segments_agree_with_the_oracle(monkeypatch: pytest.MonkeyPatch, rows: int) -> None:
    """2 to 6 knots: the smallest systems the filter runs on (fewer: the IMU's integral)."""
    a, u, contact = _inputs(kin_log(duration=0.2))
    new, old, calls = _both(monkeypatch, a[:rows], u[:rows], contact[:rows])
    assert len(calls) == 1
    assert np.abs(new.base_vel - old.base_vel).max() < TOL
    np.testing.assert_array_equal(new.used, old.used)


@pytest.mark.parametrize("gyro", [True, False])
def test_relative_velocity_in_blocks_is_one_pass(monkeypatch: pytest.MonkeyPatch, gyro: bool) -> None:
    """Blocks of 97 rows (with their overlap) give the rows of one pass over the log, to rounding."""
    log = kin_log(duration=1.0)
    rng = np.random.default_rng(5)
    r = log.feet_imu[:, 0] + rng.normal(0.0, 1e-3, (len(log.t), 3))
    args = (log.quat, log.gyro if gyro else None, r, None, T, 5)
    monkeypatch.setattr(motion, "_ROWS_BLOCK", len(r))
    whole = relative_velocity(*args)
    monkeypatch.setattr(motion, "_ROWS_BLOCK", 97)
    np.testing.assert_allclose(relative_velocity(*args), whole, rtol=0, atol=1e-12)
    assert np.abs(whole).max() > 0.1


@pytest.mark.parametrize("W", [1, 2, 10])
def test_knots_in_contact_are_the_windows_all(W: int) -> None:
    """`_all_rows` (a knot's window in contact on every row) is numpy's .all(axis=1)."""
    rng = np.random.default_rng(W)
    windows = rng.random((500, W, 2)) < 0.9
    np.testing.assert_array_equal(motion._all_rows(windows), windows.all(axis=1))


def test_the_feet_s_residuals_column_by_column_are_the_broadcast_s_bits() -> None:
    rng = np.random.default_rng(11)
    meas, x = rng.normal(size=(5000, 2, 3)), rng.normal(size=(5000, 6))
    want = np.sqrt(motion._squares(meas - x[:, None, :3])) / 0.004
    got = motion._residual(meas, x, 0.004)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_a_foot_s_squares_by_columns_are_the_rows_bits() -> None:
    rng = np.random.default_rng(12)
    meas, x = rng.normal(size=(3000, 2, 3)), rng.normal(size=(3000, 6))
    for j in (0, 1):
        got, want = motion._foot_squares(meas, x, j), motion._squares(meas[:, j] - x[:, :3])
        assert np.array_equal(got.view(np.uint64), want.view(np.uint64))
