"""Constant-coefficient linear recurrences y_k = F y_{k−1} + v_k, run as blocked matrix products.

This replaces `scipy.signal.lfilter` in the core: importing scipy.signal costs ~0.9 s of CPU at
start-up, more than the whole filter. Within a block of L steps the recurrence is a fixed linear map
(a block lower-triangular Toeplitz matrix of powers of F), so every block is solved at once by one
matrix product; the states carried from block to block obey the same recurrence with F^L, solved the
same way, recursively. F must be stable (spectral radius < 1, as every filter here is): the powers up
to F^L then stay bounded, and the result equals the step-by-step loop to rounding (~1e-15 relative).
"""
# ruff: noqa: RUF002, RUF003  (the maths is written as maths: −, ·)

from __future__ import annotations

import numpy as np

from vsfs_cli.signals import F64

_BLOCK = 64  # steps per block: 2·L·m² flops per sample; 64 was fastest measured (32 and 128 ~20 % slower)


def _powers(F: F64, n: int) -> F64:
    """F^0 .. F^n, shape (n + 1, m, m)."""
    out = np.empty((n + 1, *F.shape))
    out[0] = np.eye(len(F))
    for i in range(n):
        out[i + 1] = F @ out[i]
    return out


def linear_recurrence(F: F64, v: F64, y0: F64, block: int = _BLOCK) -> F64:
    """y_k = F y_{k−1} + v_k for k = 0..N−1, with y_{−1} = y0. F: (m, m), v: (N, m), y0: (m,) -> (N, m)."""
    F = np.asarray(F, dtype=float)
    v = np.asarray(v, dtype=float)
    y0 = np.asarray(y0, dtype=float)
    N, m = v.shape
    if N <= block:  # short: the plain loop
        y = np.empty((N, m))
        prev = y0
        for k in range(N):
            prev = F @ prev + v[k]
            y[k] = prev
        return y
    L = block
    nb = N // L  # whole blocks; the < L rows after them by the loop, from the last block's end
    P = _powers(F, L)  # P[i] = F^i
    # local solution of each block from a zero start: loc[b, i] = Σ_{j≤i} F^{i−j} v[b, j]
    # as one product (nb, L·m) @ W with W[j·m + a, i·m + c] = (F^{i−j})[c, a] for j ≤ i
    lag = np.arange(L)[None, :] - np.arange(L)[:, None]  # i − j
    W = np.where((lag >= 0)[:, :, None, None], P[np.clip(lag, 0, L)].transpose(0, 1, 3, 2), 0.0)
    W = W.transpose(0, 2, 1, 3).reshape(L * m, L * m)
    y = np.empty((N, m))
    loc = y[: nb * L].reshape(nb, L * m)
    np.matmul(np.ascontiguousarray(v[: nb * L]).reshape(nb, L * m), W, out=loc)
    loc3 = loc.reshape(nb, L, m)
    # the state at each block's end obeys the recurrence with F^L, driven by the local ends
    ends = linear_recurrence(P[L], loc3[:, -1], y0, block)
    start = np.concatenate([y0[None, :], ends[:-1]])  # the state entering each block
    # add the free response F^{i+1} · start to each block: (nb, m) @ (m, L·m)
    Q = P[1:].transpose(2, 0, 1).reshape(m, L * m)  # Q[a, i·m + c] = (F^{i+1})[c, a]
    loc += start @ Q
    if nb * L < N:
        y[nb * L :] = linear_recurrence(F, v[nb * L :], ends[-1], block)
    return y


def first_order(x: F64, a: float, b: float, y0: F64) -> F64:
    """y_k = a y_{k−1} + b x_k along axis 0, y_{−1} = y0. x: (N,) or (N, m) -> same shape."""
    x = np.asarray(x, dtype=float)
    cols = x.reshape(len(x), -1)
    y0 = np.broadcast_to(np.asarray(y0, dtype=float), cols.shape[1:])
    out = np.empty_like(cols)
    F = np.array([[a]])
    for j in range(cols.shape[1]):
        out[:, j] = linear_recurrence(F, b * cols[:, j : j + 1], y0[j : j + 1])[:, 0]
    return out.reshape(x.shape)
