"""align/lag.py's `cross_lag` as it was before its sums became correlations (a Python loop over the
shifts): the oracle of tests/align/test_lag_correlate.py."""

from __future__ import annotations

import numpy as np

from vsfs_cli.model.signals import F64


def cross_lag(a: F64, b: F64, weight: F64, max_rows: int) -> tuple[float, float]:
    """(rows, peak correlation): the shift k at which a(t + k) best matches b(t), weighted rows, with
    a parabola through the peak and its neighbours. a, b (N, d); weight (N,)."""
    n = len(a)
    best = np.full(2 * max_rows + 1, np.nan)
    for i, k in enumerate(range(-max_rows, max_rows + 1)):
        lo, hi = max(0, -k), min(n, n - k)
        if hi - lo < 2:
            continue
        x, y, w = a[lo + k : hi + k], b[lo:hi], weight[lo:hi, None]
        den = np.sqrt(np.sum(w * x * x) * np.sum(w * y * y))
        best[i] = np.sum(w * x * y) / den if den > 0 else np.nan
    if not np.isfinite(best).any():
        return float("nan"), float("nan")
    i = int(np.nanargmax(best))
    peak = float(best[i])
    shift = float(i - max_rows)
    if 0 < i < len(best) - 1 and np.isfinite(best[i - 1]) and np.isfinite(best[i + 1]):
        c0, c1, c2 = best[i - 1], best[i], best[i + 1]
        curve = c0 - 2 * c1 + c2
        if curve < 0:
            shift += 0.5 * (c0 - c2) / curve
    elif i in (0, len(best) - 1):
        return float("nan"), peak  # at the edge of the search: no peak inside it
    return shift, peak
