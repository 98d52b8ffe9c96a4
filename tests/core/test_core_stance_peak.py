"""core/score.py `stance_peak` by one reduceat against the loop over the stances it replaced: the
same values (a maximum rounds nothing), NaN where a stance has no finite traction, at the log's ends."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.core.runs import runs
from vsfs_cli.core.score import stance_peak, stance_traction


def _stance_peak_loop(traction: np.ndarray, loaded: np.ndarray, contact: np.ndarray) -> np.ndarray:
    mean = stance_traction(traction, loaded)
    out = np.full(len(mean), np.nan)
    starts, stops = runs(contact)
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        if np.isfinite(mean[a:b]).any():
            out[a:b] = np.nanmax(mean[a:b])
    return out


@pytest.mark.parametrize("n", [1, 7, 5000])
@pytest.mark.parametrize("layout", ["stances", "all", "none", "at_both_ends"])
def test_stance_peak_is_the_loops(n: int, layout: str) -> None:
    rng = np.random.default_rng(n)
    traction = rng.uniform(0.0, 1.0, n)
    traction[rng.uniform(size=n) < 0.1] = np.nan
    loaded = rng.uniform(size=n) < 0.9
    contact = np.repeat(rng.uniform(size=n // 50 + 1) < 0.6, 50)[:n]
    if layout == "all":
        contact[:] = True
    elif layout == "none":
        contact[:] = False
    elif layout == "at_both_ends":
        contact[0] = contact[-1] = True
    want = _stance_peak_loop(traction, loaded, contact)
    np.testing.assert_array_equal(stance_peak(traction, loaded, contact), want)
    given = stance_traction(traction, loaded)
    np.testing.assert_array_equal(stance_peak(traction, loaded, contact, mean=given), want)


def _stance_traction_indexed(traction: np.ndarray, loaded: np.ndarray, rows: int) -> np.ndarray:
    """stance_traction as it was written with an index array per window end (the oracle)."""
    u = np.where(loaded & np.isfinite(traction), traction, np.nan)
    ok = np.isfinite(u)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, u, 0.0))])
    k = np.concatenate([[0], np.cumsum(ok)])
    h, n = rows // 2, len(u)
    lo, hi = np.maximum(np.arange(n) - h, 0), np.minimum(np.arange(n) + rows - h, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(k[hi] - k[lo] == rows, (c[hi] - c[lo]) / rows, np.nan)


@pytest.mark.parametrize("n", [0, 1, 19, 20, 21, 5000])
@pytest.mark.parametrize("rows", [1, 2, 20, 21])
def test_stance_traction_by_slices_is_the_indexed_form(n: int, rows: int) -> None:
    rng = np.random.default_rng(n + rows)
    traction = rng.uniform(0.0, 1.0, n)
    traction[rng.uniform(size=n) < 0.05] = np.nan
    loaded = rng.uniform(size=n) < 0.9
    got = stance_traction(traction, loaded, rows)
    assert got.tobytes() == _stance_traction_indexed(traction, loaded, rows).tobytes()
