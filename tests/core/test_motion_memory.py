"""The smoother's inputs without whole-segment temporaries (branch hourmem: the hour's peak memory):
the same bits as the whole-array code they replace."""

from __future__ import annotations

import numpy as np
import pytest
from kin_gait import Slide, kin_log
from motion_reference import relative_velocities_rows

from vsfs_cli.core import motion
from vsfs_cli.core.frames import world_acceleration

CASES = [(1000, 12, 7, 65536), (1000, 12, 7, 64), (1000, 12, 1, 13), (45, 20, 3, 4), (41, 20, 1, 4),
         (5, 1, 1, 1), (2000, 50, 333, 100)]  # fmt: skip


@pytest.mark.parametrize(("n", "h", "stride", "block"), CASES)
def test_the_moving_mean_at_some_rows_is_the_whole_mean_s_bits(
    monkeypatch: pytest.MonkeyPatch, n: int, h: int, stride: int, block: int
) -> None:
    """Running sums in blocks, carried on, kept only at the rows' window ends: the bits of
    `_moving_mean` on every row asked for, inside and at both ends, in blocks of any size (one row,
    fewer rows than a window, more)."""
    monkeypatch.setattr(motion, "_ROWS_BLOCK", block)
    u = np.random.default_rng(n + h).normal(0, 0.1, (n, 2, 3))
    x = u[:, 1, :2]  # a strided view, as row_noise passes it
    rows = np.arange(0, n, stride)
    got = motion._moving_mean_at(x, h, rows)
    want = motion._moving_mean(x, h)[rows]
    assert got.shape == want.shape
    assert np.array_equal(got.view(np.int64), want.view(np.int64))


def test_the_integral_made_in_the_accelerations_place_gives_the_same_bits() -> None:
    """estimate_motion(overwrite=True) integrates in the caller's array (fuse hands it over): the same
    base velocity, uncertainty and feet used as with an integral of its own."""
    log = kin_log(slides=(Slide(0, 3.0, 3.3, (0.2, 0.05)),))
    a, _ = world_acceleration(log.acc, log.quat)
    u = np.stack(
        [motion.relative_velocity(log.quat, log.gyro, log.feet_imu[:, j], None, 1e-3, 5) for j in (0, 1)], 1
    )
    want = motion.estimate_motion(a, u, log.contact, 1e-3)
    mine = a.copy()
    got = motion.estimate_motion(mine, u, log.contact, 1e-3, overwrite=True)
    assert not np.array_equal(mine, a)  # it was used as the integral's room
    for name in ("base_vel", "used", "vel_sd"):
        g, w = getattr(got, name), getattr(want, name)
        assert np.array_equal(g.view(np.uint8), w.view(np.uint8)), name
    assert (got.odometry_noise, got.accel_noise) == (want.odometry_noise, want.accel_noise)


def _same_bits(got: np.ndarray, want: np.ndarray) -> None:
    assert got.shape == want.shape
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


@pytest.mark.parametrize(("n", "block", "turn_block"), [(1, 65536, 8192), (7, 65536, 8192), (3000, 64, 100),
                                                        (3000, 1000, 7), (900, 11, 8192)])  # fmt: skip
@pytest.mark.parametrize("shifted", [False, True])
def test_relative_velocities_by_columns_are_the_rows_bits(
    monkeypatch: pytest.MonkeyPatch, n: int, block: int, turn_block: int, shifted: bool
) -> None:
    """The contact points' relative velocities column by column (`_relative_block`): the bits of the
    (N, 3) rows' form, in blocks of any size (fewer rows than a window; R(q)'s blocks apart)."""
    monkeypatch.setattr(motion, "_ROWS_BLOCK", block)
    monkeypatch.setattr(motion, "BLOCK", turn_block)
    rng = np.random.default_rng(n + block)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    gyro = rng.normal(0, 1.0, (n, 3))
    feet = [(rng.normal(0, 0.5, (n, 3)), rng.normal(0, 0.3, (n, 3))) for _ in range(2)]
    shift = np.array([0.02, -0.01, 0.17]) if shifted else None
    _same_bits(
        motion.relative_velocities(q, gyro, list(feet), 1e-3, 5, shift),
        relative_velocities_rows(q, gyro, feet, 1e-3, 5, shift),
    )


@pytest.mark.parametrize(("n", "h"), [(1, 5), (4, 5), (10, 5), (11, 5), (500, 5), (37, 20)])
def test_a_column_s_moving_mean_is_the_rows_bits(n: int, h: int) -> None:
    x = np.random.default_rng(n).normal(size=(n, 3))
    whole = motion._moving_mean(x, h)
    for k in range(3):
        _same_bits(motion._moving_mean_column(np.ascontiguousarray(x[:, k]), h), whole[:, k])


def test_the_knots_window_sums_are_numpy_s_sum_over_the_window() -> None:
    u = np.random.default_rng(3).normal(size=(4000 * 10, 2, 3))
    windows = u.reshape(4000, 10, 2, 3)
    _same_bits(motion._window_sums(windows), windows.sum(axis=1))
