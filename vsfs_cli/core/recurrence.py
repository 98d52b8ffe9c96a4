"""Constant-coefficient linear recurrences y_k = F y_{k−1} + v_k, solved mode by mode.

This replaces `scipy.signal.lfilter` in the core: importing scipy.signal costs ~0.9 s of CPU at
start-up, more than the whole filter. F (m × m, stable: spectral radius < 1, as every filter here is)
is eigen-decomposed once, F = V Λ V⁻¹; each mode η = (V⁻¹ y)_i is then a first-order recurrence
η_k = λ η_{k−1} + w_k, and within a block of L steps η_{s+i} = λ^i (λ η_{s−1} + Σ_{j≤i} λ^{−j} w_{s+j}):
one cumsum and two multiplies per sample, all numpy. L is chosen per λ so that |λ|^{−L} ≤ 1e3, which
keeps the scaled terms far from overflow and the powers (exp(j log λ)) exact to a few ulps; the states
carried from block to block obey η_end = λ^L η_end' + local end, a short scalar loop (N / L steps).
A real F's complex modes come in conjugate pairs: only one of each pair is run, y = Σ 2 Re(V_i η_i).
The result equals the step-by-step loop to rounding (≈ cond(V)·1e-16 relative). When V is ill
conditioned (nearly repeated eigenvalues) the blocked matrix products below are used instead.
"""

from __future__ import annotations

import numpy as np

from vsfs_cli.model.signals import F64

_BLOCK = 64  # blocked products: steps per block (2·L·m² flops per sample; 64 was fastest measured)
_GROWTH = 1e3  # largest |λ|^{−j} inside a block
_CHUNK = 1 << 14  # samples per pass of the modal solver (complex: 256 kB, stays in L2)
_MAX_COND = 1e4  # cond(V) above which the blocked products are used (error ≈ cond · 1e-16)


def _powers(F: F64, n: int) -> F64:
    """F^0 .. F^n, shape (n + 1, m, m)."""
    out = np.empty((n + 1, *F.shape))
    out[0] = np.eye(len(F))
    for i in range(n):
        out[i + 1] = F @ out[i]
    return out


def blocked_recurrence(F: F64, v: F64, y0: F64, block: int = _BLOCK) -> F64:
    """y_k = F y_{k−1} + v_k (k = 0..N−1, y_{−1} = y0) by blocked matrix products; for any stable F.
    F: (m, m), v: (N, m), y0: (m,) -> (N, m)."""
    F = np.asarray(F, dtype=float)
    v = np.asarray(v, dtype=float)
    y0 = np.asarray(y0, dtype=float)
    N, m = v.shape
    if block >= N:  # short: the plain loop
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
    ends = blocked_recurrence(P[L], loc3[:, -1], y0, block)
    start = np.concatenate([y0[None, :], ends[:-1]])  # the state entering each block
    # add the free response F^{i+1} · start to each block: (nb, m) @ (m, L·m)
    Q = P[1:].transpose(2, 0, 1).reshape(m, L * m)  # Q[a, i·m + c] = (F^{i+1})[c, a]
    loc += start @ Q
    if nb * L < N:
        y[nb * L :] = blocked_recurrence(F, v[nb * L :], ends[-1], block)
    return y


def _block_len(lam: complex) -> int:
    r = abs(lam)
    return 1 if r == 0 else int(max(1, min(_CHUNK, np.log(_GROWTH) / -np.log(r))))


def mode(
    lam: complex,
    terms: list[tuple[complex, F64]],
    eta0: complex,
    outputs: list[tuple[complex, F64]],
    add: bool,
) -> None:
    """Run η_k = λ η_{k−1} + Σ_t g_t x_t,k for k = 0..n−1 from η_{−1} = eta0 (terms: (g_t, x_t (n,)))
    and write out = Re(c η) for each (c, out (n,)) of outputs (out += … if add).

    η itself is never stored whole: each cache-sized chunk is turned into the outputs at once."""
    n = len(terms[0][1])
    L = _block_len(lam)
    real = all(np.isrealobj(v) for v in (lam, eta0, *(g for g, _ in terms)))
    up = np.exp(np.arange(L) * np.log(complex(lam))) if lam != 0 else np.ones(1)  # λ^j, to a few ulps
    down = 1 / up  # λ^{−j}, ≤ 1e3 in magnitude
    if real:
        up, down = up.real.copy(), down.real.copy()
    lam_L = (up[-1] * lam).item()  # λ^L
    g_down = [g * down for g, _ in terms]  # the input gains folded into λ^{−j}
    whole = n - n % L
    step = max(1, _CHUNK // L) * L
    buf, tmp = np.empty(min(step, n), float if real else complex), np.empty(min(step, n))
    prev, a = eta0, 0
    while a < n:  # chunk by chunk (cache-sized), each as nb blocks of L, then the < L rows left
        b = min(a + step, whole) if a < whole else n
        nb, w = ((b - a) // L, L) if a < whole else (1, b - a)
        S = buf[: b - a].reshape(nb, w)
        for t, ((_, x), gd) in enumerate(zip(terms, g_down, strict=True)):
            xs = x[a:b].reshape(nb, w)
            if t == 0:
                np.multiply(xs, gd[:w], out=S)
            else:
                S += xs * gd[:w]
        np.cumsum(S, axis=1, out=S)  # Σ_{j≤i} λ^{−j} w_{s+j}
        ends = (S[:, -1] * up[w - 1]).tolist()  # each block's end from a zero start
        starts = np.empty(nb, S.dtype)
        for i, e in enumerate(ends):  # carry the block-end states: η_end = λ^L η_end' + local end
            starts[i] = lam * prev
            prev = lam_L * prev + e
        S += starts[:, None]
        S *= up[:w]  # η of the chunk
        eta, scratch = S.reshape(-1), tmp[: b - a]
        for c, out in outputs:  # Re(c η) = Re c · Re η − Im c · Im η
            o, re = out[a:b], eta if real else eta.real
            if add:
                o += np.multiply(re, np.real(c), out=scratch)
            else:
                np.multiply(re, np.real(c), out=o)
            if not real:
                o -= np.multiply(eta.imag, c.imag, out=scratch)
        a = b


def solve(F: F64, inputs: list[tuple[F64, F64]], y0: F64, out: list[F64]) -> None:
    """y_k = F y_{k−1} + Σ_t g_t x_t,k, y_{−1} = y0, written into out (m arrays (n,));
    inputs: (g_t (m,), x_t (n,))."""
    F = np.atleast_2d(np.asarray(F, dtype=float))
    y0 = np.asarray(y0, dtype=float).reshape(len(F))
    n = len(out[0])
    if n == 0:
        return
    lam, V = np.linalg.eig(F)
    if np.max(np.abs(lam), initial=0) >= 1 or np.linalg.cond(V) > _MAX_COND:
        v = np.stack([sum(g[i] * x for g, x in inputs) + np.zeros(n) for i in range(len(F))], axis=1)
        y = blocked_recurrence(F, v, y0)
        for c, o in enumerate(out):
            o[:] = y[:, c]
        return
    Vi = np.linalg.inv(V)
    first = True
    for i, li in enumerate(lam):
        if li.imag < 0:
            continue  # the conjugate of a mode already run
        pair = li.imag > 0  # y gets 2 Re(V_i η_i) from a pair, V_i η_i from a real mode
        cast = complex if pair else lambda z: float(np.real(z))
        terms = [(cast(Vi[i] @ g), x) for g, x in inputs]
        outs = [(cast((2 if pair else 1) * V[c, i]), o) for c, o in enumerate(out)]
        mode(cast(li), terms, cast(Vi[i] @ y0), outs, add=not first)
        first = False


def linear_recurrence(F: F64, v: F64, y0: F64) -> F64:
    """y_k = F y_{k−1} + v_k for k = 0..N−1, with y_{−1} = y0. F: (m, m), v: (N, m), y0: (m,) -> (N, m)."""
    v = np.asarray(v, dtype=float)
    N, m = v.shape
    y = np.empty((m, N))
    solve(F, [(np.eye(m)[a], np.ascontiguousarray(v[:, a])) for a in range(m)], y0, list(y))
    return y.T


def first_order(x: F64, a: float, b: float, y0: F64) -> F64:
    """y_k = a y_{k−1} + b x_k along axis 0, y_{−1} = y0. x: (N,) or (N, m) -> same shape."""
    x = np.asarray(x, dtype=float)
    cols = x.reshape(len(x), -1)
    y0 = np.broadcast_to(np.asarray(y0, dtype=float), cols.shape[1:])
    out = np.empty_like(cols)
    for j in range(cols.shape[1]):
        xj = np.ascontiguousarray(cols[:, j])
        yj = np.empty(len(xj))
        if len(xj):
            mode(float(a), [(float(b), xj)], float(y0[j]), [(1.0, yj)], add=False)
        out[:, j] = yj
    return out.reshape(x.shape)
