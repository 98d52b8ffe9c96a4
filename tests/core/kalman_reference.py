"""The test oracle of core/kalman.py, kept apart from the production code: the time-varying filter as a
plain loop over the core's `predict` / `update`, and the full 4 × 4 Riccati recursion with the same stop
as `gain_schedule`. Used by tests/core/test_core_kalman.py and benchmarks/kalman_check.py."""

from __future__ import annotations

import numpy as np

from vsfs_cli.core.kalman import (
    _MAX_TRANSIENT,
    GainSchedule,
    States,
    _converged,
    _key,
    default_P0,
    initial_state,
    lipm_model,
    predict,
    update,
)
from vsfs_cli.model.signals import F64


def filter_reference(
    pf: F64,
    acc: F64,
    T: float,
    com_height: float,
    q: float,
    r: float,
    P0: F64 | None = None,
    x0: F64 | None = None,
) -> States:
    """The time-varying filter as a plain loop. pf, acc: (N,) -> States of (N,). Slow: the oracle the
    fast path is tested against."""
    pf = np.asarray(pf, dtype=float)
    acc = np.asarray(acc, dtype=float)
    m = lipm_model(T, com_height)
    Q = q * np.eye(4)
    P = default_P0(r) if P0 is None else np.asarray(P0, dtype=float)
    x = initial_state(pf[0], acc[0]) if x0 is None else np.asarray(x0, dtype=float)
    out = np.empty((len(pf), 4))
    out[0] = x
    for k in range(1, len(pf)):
        u = (pf[k] - pf[k - 1]) / T  # eq. (4)
        x, P = predict(x, P, m.A, m.B, u, Q)
        x, P, _ = update(x, P, acc[k], m.C, r)
        out[k] = x
    return States(out[:, 0], out[:, 1], out[:, 2], out[:, 3])


def riccati_reference(
    T: float, com_height: float, q: float, r: float, P0: F64 | None = None
) -> tuple[GainSchedule, F64]:
    """The full 4 × 4 recursion of `predict`/`update` with the same stop as `gain_schedule`: the
    schedule and the posterior covariance P⁺ of the step that showed convergence (4, 4).
    The oracle of `gain_schedule`."""
    h, w = 0.5 * T * T, lipm_model(T, com_height).omega2 * T
    flat = _key(P0, r)
    P = [list(flat[4 * i : 4 * i + 4]) for i in range(4)]
    gains: list[list[float]] = []
    K_prev: list[float] | None = None
    while True:
        p0, p1, p2, p3 = P
        M = [
            [a + T * b + h * c for a, b, c in zip(p0, p1, p2, strict=True)],
            [b + T * c for b, c in zip(p1, p2, strict=True)],
            [w * b + c for b, c in zip(p1, p2, strict=True)],
            p3,
        ]
        Pm = [[m0 + T * m1 + h * m2, m1 + T * m2, w * m1 + m2, m3] for m0, m1, m2, m3 in M]
        for i in range(4):
            Pm[i][i] += q
        S = Pm[2][2] + r  # C = [0, 0, 1, 0]
        K = [Pm[i][2] / S for i in range(4)]
        P = [[Pm[i][j] - K[i] * Pm[2][j] for j in range(4)] for i in range(4)]
        if K_prev is not None and _converged(tuple(K), tuple(K_prev), len(gains)):
            break
        gains.append(K)
        K_prev = K
        if len(gains) > _MAX_TRANSIENT:
            raise ArithmeticError(f"Kalman gain did not converge for q={q}, r={r}, T={T}")
    Ks = np.array(gains)
    return GainSchedule(K=Ks, K_ss=Ks[-1].copy()), np.array(P)
