"""Shortcuts of the fused stage that must give the bits of the forms they replace: model/finite.py
`all_finite`, core/fused.py `_nansum_rows`, core/noise.py `force_floor` (its differences only of the
rows kept)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vsfs_cli.core import fused
from vsfs_cli.core.noise import force_floor, median_in_place
from vsfs_cli.model.finite import all_finite


@pytest.mark.parametrize(
    ("bad", "want"), [(None, True), (math.nan, False), (math.inf, False), (-math.inf, False), (1e308, True)]
)
def test_all_finite_is_the_entrywise_test(bad: float | None, want: bool) -> None:
    a = np.random.default_rng(0).normal(size=(1000, 3))
    if bad is not None:
        a[17, 1] = bad
        a[400, 2] = bad  # two 1e308: their sum overflows, every entry still finite
    assert all_finite(a) is want
    assert want == bool(np.isfinite(a).all())


def test_nansum_rows_has_nansums_bits() -> None:
    rng = np.random.default_rng(1)
    vel = rng.normal(size=(5000, 2, 2)) * np.exp(3 * rng.normal(size=(5000, 2, 2)))
    vel[rng.random((5000, 2, 2)) < 0.01] = np.nan
    for a, length in [(0, 1), (3, 7), (100, 300), (0, 5000), (1200, 2000)]:
        v = vel[a : a + length, 1]
        assert fused._nansum_rows(v).tobytes() == np.nansum(v, axis=0).tobytes()


def _force_floor_by_diff(forces: tuple[np.ndarray, np.ndarray], contact: np.ndarray) -> float:
    """force_floor as written with np.diff of every row, masked, and the feet concatenated (the oracle)."""
    diffs = []
    for j, f in enumerate(forces):
        both = contact[1:, j] & contact[:-1, j]
        diffs.append(np.diff(f[:, :2], axis=0)[both].ravel())
    d = np.concatenate(diffs)
    d = d[np.isfinite(d)]
    centre = median_in_place(d)
    np.subtract(d, centre, out=d)
    return 1.4826 * median_in_place(np.abs(d, out=d)) / math.sqrt(2)


@pytest.mark.parametrize("holes", [False, True])
def test_force_floor_is_the_masked_diff(holes: bool) -> None:
    rng = np.random.default_rng(2)
    n = 20_000
    forces = (rng.normal(size=(n, 3)) * 0.5, rng.normal(size=(n, 3)) * 0.7)
    contact = np.repeat(rng.random((n // 50, 2)) < 0.6, 50, axis=0)
    if holes:
        forces[0][rng.random(n) < 0.01, 0] = np.nan
    assert force_floor(forces, contact) == _force_floor_by_diff(forces, contact)
