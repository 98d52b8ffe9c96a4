"""`all_finite`: the usual log's test that an array holds no NaN or infinity, shared by align and core."""

from __future__ import annotations

import numpy as np


def all_finite(a: np.ndarray) -> bool:
    """Whether every entry of `a` is finite, by one reduction: a NaN or an infinity makes the sum NaN
    or infinite (a sum that overflows, every entry finite, falls back to the entry-wise test). The
    entry-wise mask of an (N, 3) array and its reduction along the 3-long rows (numpy's slow case)
    take about five passes for the one the usual log needs."""
    with np.errstate(over="ignore", invalid="ignore"):
        total = a.sum()
    return bool(np.isfinite(total)) or bool(np.isfinite(a).all())
