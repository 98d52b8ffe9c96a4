"""core/motion's ±h windows on fewer rows than a window: every segment length the aligner lets through
(align.grid.MIN_ROWS and up), and a last block of rows shorter than a window (a segment of
_ROWS_BLOCK + 1..h - 1 rows, 65.5 s at 1 ms, crashed `vsfs analyze --detector fused`)."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.core import motion


def _mean_by_rows(x: np.ndarray, h: int) -> np.ndarray:
    """The centred mean over ±h rows, fewer at the ends, one row at a time."""
    return np.array([x[max(0, k - h) : k + h + 1].mean(axis=0) for k in range(len(x))]).reshape(x.shape)


def _rate_by_rows(x: np.ndarray, T: float, h: int) -> np.ndarray:
    n = len(x)
    out = [
        (x[min(k + h, n - 1)] - x[max(k - h, 0)]) / ((min(k + h, n - 1) - max(k - h, 0)) * T)
        for k in range(n)
    ]
    return np.array(out).reshape(x.shape)


@pytest.mark.parametrize("n", range(2, 14))
def test_windows_wider_than_the_rows_give_the_row_by_row_values(n: int) -> None:
    h = 5
    x = np.random.default_rng(n).normal(size=(n, 3))
    np.testing.assert_allclose(motion._moving_mean(x, h), _mean_by_rows(x, h), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(motion._central_rate(x, 1e-3, h), _rate_by_rows(x, 1e-3, h), rtol=1e-12)


@pytest.mark.parametrize("extra", [1, 3, 4, 6])
def test_a_last_block_shorter_than_a_window_gives_the_one_block_values(
    monkeypatch: pytest.MonkeyPatch, extra: int
) -> None:
    """Blocks of 16 rows (as an hour's 65536) and a segment one to a few rows past a block: the velocities
    of one block over the whole segment (to rounding: a block's running sums start at its own first row)."""
    n, h = 16 + extra, 5
    rng = np.random.default_rng(extra)
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    gyro = rng.normal(size=(n, 3))
    feet_rate = [(rng.normal(size=(n, 3)), rng.normal(size=(n, 3))) for _ in range(2)]
    feet_diff = [(r, None) for r, _ in feet_rate]
    whole = [motion.relative_velocities(quat, gyro, feet, 1e-3, h) for feet in (feet_rate, feet_diff)]
    monkeypatch.setattr(motion, "_ROWS_BLOCK", 16)
    for feet, want in zip((feet_rate, feet_diff), whole, strict=True):
        np.testing.assert_allclose(
            motion.relative_velocities(quat, gyro, feet, 1e-3, h), want, rtol=0, atol=1e-12
        )
