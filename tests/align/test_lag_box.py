"""The lag estimate's moving mean (align/lag.py `_box`) by shifted slices against its per-row gathers:
the same bits, at the ends too, for windows longer than the rows."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.align.lag import _box, _horizontal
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
