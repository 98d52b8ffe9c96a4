"""The lag estimate's moving mean (align/lag.py `_box`) by shifted slices against its per-row gathers:
the same bits, at the ends too, for windows longer than the rows."""

from __future__ import annotations

import lag_reference
import numpy as np
import pytest

from vsfs_cli.align.kinematics import Kinematics
from vsfs_cli.align.lag import _box, _horizontal, velocities
from vsfs_cli.model.rotation import rotate


def _box_gathers(x: np.ndarray, rows: int) -> np.ndarray:
    """`_box` as it was: every row's window ends gathered from the cumulative sum."""
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    idx = np.arange(len(x))
    hi, lo = np.minimum(idx + rows // 2 + 1, len(x)), np.maximum(idx - rows // 2, 0)
    out: np.ndarray = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return out


@pytest.mark.parametrize("n", [1, 2, 20, 21, 22, 5000])
@pytest.mark.parametrize("rows", [3, 21, 1001])
def test_box_is_the_gathered_mean_bit_for_bit(n: int, rows: int) -> None:
    x = np.random.default_rng(n + rows).normal(size=(n, 2))
    np.testing.assert_array_equal(_box(x, rows), _box_gathers(x, rows))


@pytest.mark.parametrize("n", [0, 1, 7, 20_000])
def test_the_lags_loads_are_numpys_norms_bit_for_bit(n: int) -> None:
    """align/grid.py `_magnitudes` (the lag estimate's |F| per foot) against np.linalg.norm(axis=1),
    which it replaces: the same bits, over forces of every scale and sign, zeros among them."""
    from vsfs_cli.align.grid import _magnitudes

    rng = np.random.default_rng(n)
    f = rng.normal(size=(n, 3)) * 10.0 ** rng.integers(-3, 4, size=(n, 3))
    f[: n // 5] = 0.0
    np.testing.assert_array_equal(_magnitudes(f), np.linalg.norm(f, axis=1))


@pytest.mark.parametrize("n", [1, 8192, 20000])
def test_horizontal_turn_is_rotate_s_x_and_y_bit_for_bit(n: int) -> None:
    """The lag's world x, y of several vectors (`_horizontal`, one R(q) a row, no z): rotate's bits."""
    rng = np.random.default_rng(n)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    vectors = [rng.normal(0, 3, (n, 3)) for _ in range(3)]
    vectors[1] = vectors[1][:, ::-1]  # a strided view, as the kinematics' columns can be
    for got, v in zip(_horizontal(q, *vectors), vectors, strict=True):
        np.testing.assert_array_equal(
            got.view(np.int64), rotate(q, np.ascontiguousarray(v))[:, :2].view(np.int64)
        )


@pytest.mark.parametrize("gyro", [True, False])
def test_the_lag_s_velocities_axis_by_axis_are_the_broadcast_s_bits(gyro: bool) -> None:
    """lag.velocities adds the feet's weighted rates and spins axis by axis: the bits of wi[:, None]
    times the (N, 2) rows (lag_reference.velocities)."""
    rng = np.random.default_rng(4)
    n = 5000
    points = (rng.normal(0.0, 0.3, (n, 3)) for _ in range(4))
    kin = Kinematics(*points, frames="base: imu, l, r", tf_period_ns=0)
    acc, q = rng.normal(size=(n, 3)), rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    g = rng.normal(size=(n, 3)) if gyro else None
    load = (np.abs(rng.normal(500.0, 400.0, n)), np.abs(rng.normal(500.0, 400.0, n)))
    want = lag_reference.velocities(acc, q, g, kin, load, 1e-3)
    for got, old in zip(velocities(acc, q, g, kin, load, 1e-3), want, strict=True):
        assert np.array_equal(got.view(np.uint64), old.view(np.uint64))
