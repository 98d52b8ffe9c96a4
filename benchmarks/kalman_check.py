"""Estimator core: throughput of `filter_fast` and its agreement with a time-varying Kalman filter.

Agreement is measured against two per-sample filters on the first `n_ref` samples: the tests' oracle
(`filter_reference`, tests/core/kalman_reference.py) and filterpy's KalmanFilter (independent code, the
peer's tool). Deviation per state is max|fast − ref| / max|ref| (relative to the state's range:
element-wise ratios are meaningless at zero crossings); the figure reported is the largest over the
four states.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from types import ModuleType

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core"))
import kalman_reference

T, Z_C, Q, R = 1e-3, 0.8, 1e-10, 1e-4


def signals(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A gait-like ZMP (smoothed alternating steps, ±9 cm, 1.5 s) and a noisy CoM acceleration."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * T
    pf = 0.09 * np.tanh(8 * np.sin(2 * np.pi * t / 3.0)) + 0.001 * rng.normal(size=n)
    acc = -0.4 * np.sin(2 * np.pi * t / 3.0) + 0.02 * rng.normal(size=n)
    return pf, acc


def filterpy_states(pf: np.ndarray, acc: np.ndarray, kalman: ModuleType) -> np.ndarray:
    from filterpy.kalman import KalmanFilter

    m = kalman.lipm_model(T, Z_C)
    kf = KalmanFilter(dim_x=4, dim_z=1, dim_u=1)
    kf.F, kf.B, kf.H = m.A, m.B.reshape(4, 1), m.C.reshape(1, 4)
    kf.Q, kf.R = Q * np.eye(4), np.array([[R]])
    kf.P = kalman.default_P0(R).copy()
    kf.x = kalman.initial_state(pf[0], acc[0]).reshape(4, 1)
    out = np.empty((len(pf), 4))
    out[0] = kf.x[:, 0]
    for k in range(1, len(pf)):
        kf.predict(u=np.array([[(pf[k] - pf[k - 1]) / T]]))
        kf.update(acc[k])
        out[k] = kf.x[:, 0]
    return out


def deviation(fast: np.ndarray, ref: np.ndarray) -> float:
    scale = np.max(np.abs(ref), axis=0)
    return float(np.max(np.max(np.abs(fast - ref), axis=0) / np.where(scale > 0, scale, 1.0)))


def compare(kalman: ModuleType, n: int = 2_000_000, n_ref: int = 20_000) -> dict[str, float]:
    pf, acc = signals(n)
    t = time.perf_counter()
    kalman.filter_fast(pf, acc, T, Z_C, Q, R)  # first call: computes and caches the gain schedule
    first = time.perf_counter() - t
    times = []
    for _ in range(3):
        t = time.perf_counter()
        kalman.filter_fast(pf, acc, T, Z_C, Q, R)
        times.append(time.perf_counter() - t)
    fast = np.column_stack(kalman.filter_fast(pf[:n_ref], acc[:n_ref], T, Z_C, Q, R))
    ref = np.column_stack(kalman_reference.filter_reference(pf[:n_ref], acc[:n_ref], T, Z_C, Q, R))
    fpy = filterpy_states(pf[:n_ref], acc[:n_ref], kalman)
    return {
        "samples": n,
        "samples_per_s_per_axis": n / min(times),
        "first_call_s": first,
        "max_rel_dev_vs_filter_reference": deviation(fast, ref),
        "max_rel_dev_vs_filterpy": deviation(fast, fpy),
        "ref_samples": n_ref,
    }
