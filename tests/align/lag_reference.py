"""align/lag.py's `cross_lag` as it was before its sums became correlations (a Python loop over the
shifts): the oracle of tests/align/test_lag_correlate.py; and its `velocities` with the feet's weights
broadcast over the (N, 2) rows, as before they went axis by axis (tests/align/test_lag_box.py)."""

from __future__ import annotations

import numpy as np

from vsfs_cli.align import lag
from vsfs_cli.align.kinematics import Kinematics
from vsfs_cli.model.rotation import cross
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


def velocities(
    acc: F64, quat: F64, gyro: F64 | None, kin: Kinematics, load: tuple[F64, F64], T: float
) -> tuple[F64, F64, F64]:
    """lag.velocities with wi[:, None] times the (N, 2) rates and spins."""
    spins = [] if gyro is None else [cross(gyro, r) for r in (kin.left, kin.right)]
    a_w, *turned = lag._horizontal(quat, acc, kin.left_rate, kin.right_rate, *spins)
    rates, spins = turned[:2], turned[2:]
    v_imu = np.cumsum(a_w, axis=0) * T - 0.5 * T * a_w
    total = load[0] + load[1]
    w = [np.divide(f, total, out=np.zeros_like(f), where=total > 0) for f in load]
    odo = np.zeros((len(acc), 2))
    for i, wi in enumerate(w):
        odo -= wi[:, None] * rates[i]
        if spins:
            v_imu += wi[:, None] * spins[i]
    loaded = total > 0.5 * np.median(total[total > 0]) if np.any(total > 0) else np.zeros(len(acc), bool)
    single = (loaded & (np.maximum(w[0], w[1]) > lag.SINGLE_SHARE)).astype(float)
    margin = round(lag.SUPPORT_MARGIN_S / T)
    kept = lag._box(single[:, None], 2 * margin + 1)[:, 0] > 1 - 1e-9
    return lag._band(v_imu, T), lag._band(odo, T), kept.astype(float)
