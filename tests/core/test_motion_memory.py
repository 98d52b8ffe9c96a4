"""The smoother's inputs without whole-segment temporaries (branch hourmem: the hour's peak memory):
the same bits as the whole-array code they replace."""

from __future__ import annotations

import numpy as np
import pytest
from kin_gait import Slide, kin_log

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
