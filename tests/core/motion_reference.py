"""The test oracle of core/motion.py's smoother, kept apart from the production code: the base-velocity
Kalman filter and RTS smoother as plain loops over the knots (the implementation the one-solve form
replaced), with the same Huber reweighting, chi-square drop rounds and leave-one-foot-out test. Used by
tests/core/test_core_motion_solve.py and benchmarks/bench_smoother.py. Also the row-wise form of the
contact points' relative velocities (`relative_velocities_rows`), test_motion_memory.py's oracle."""

from __future__ import annotations

import numpy as np

from vsfs_cli.core import motion
from vsfs_cli.core.blocktri import _inverse, _matmul, _transpose
from vsfs_cli.core.motion import MotionParams, _residual
from vsfs_cli.model.rotation import cross, rotate_in_place
from vsfs_cli.model.signals import F64, Bool


def robust_smooth_reference(
    steps: F64, meas: F64, has: Bool, dt: float, sigma: float, p: MotionParams
) -> tuple[F64, F64]:
    """The smoothed knots (K, 6) with the slipping feet left out: Huber reweighting until the weights
    settle, then drop rounds of the feet failing the gate (one knot either side too); and the feet's
    weights (K, 2) in the pass that made them."""
    w = has.astype(np.float64)
    x = pass_reference(steps, meas, w, dt, sigma, p)
    for _ in range(p.iterations):
        e = _residual(meas, x, sigma)
        new = np.where(has, np.minimum(1.0, p.huber / np.maximum(e, 1e-12)), 0.0)
        settled = float(np.abs(new - w).max()) < 0.01
        w = new
        x = pass_reference(steps, meas, w, dt, sigma, p)
        if settled:
            break
    bad = np.zeros_like(has)
    for _ in range(p.drop_rounds):
        fails = has & (_residual(meas, x, sigma) ** 2 > p.gate)
        fails[1:] |= fails[:-1].copy()
        fails[:-1] |= fails[1:].copy()
        if not (fails & ~bad).any():
            break
        bad |= fails
        w = (has & ~bad).astype(np.float64)
        x = pass_reference(steps, meas, w, dt, sigma, p)
    if p.leave_out:  # each foot kept alone against the estimate without it, with that estimate's variance
        kept = has & ~bad
        alone = kept.sum(axis=1) == 1
        fails = np.zeros_like(has)
        for j in range(has.shape[1]):
            if not (kept[:, j] & alone).any():
                continue
            wj = kept.astype(np.float64)
            wj[:, j] = 0.0
            xj = pass_reference(steps, meas, wj, dt, sigma, p)
            var = variance_reference(wj, dt, sigma, p)
            chi = np.sum((meas[:, j] - xj[:, :3]) ** 2, axis=1) / (sigma**2 + var)
            fails[:, j] = kept[:, j] & alone & (chi > p.leave_out_gate)
        fails[1:] |= fails[:-1].copy()
        fails[:-1] |= fails[1:].copy()
        fails &= kept
        if fails.any():
            w = (kept & ~fails).astype(np.float64)
            x = pass_reference(steps, meas, w, dt, sigma, p)
    return x, w


def variance_reference(weight: F64, dt: float, sigma: float, p: MotionParams) -> F64:
    """(K,) the smoothed variance of v per axis: the filter's covariance recursion as in
    pass_reference, then the RTS one, P_s,k = P_f,k + C_k (P_s,k+1 − P_p,k+1) C_kᵀ."""
    K = len(weight)
    qv, qb = p.accel_noise**2 * dt, p.bias_walk**2 * dt
    F = np.array([[1.0, -dt], [0.0, 1.0]])
    Q = np.diag([qv, qb])
    P = np.diag([1.0, 0.04])
    Pf, Pp = np.zeros((K, 2, 2)), np.zeros((K, 2, 2))
    for k in range(K):
        if k:
            P = F @ P @ F.T + Q
        Pp[k] = P
        for wj in weight[k]:
            if wj > 0.0:
                gain = P[:, 0] / (P[0, 0] + sigma**2 / wj)
                P = P - np.outer(gain, P[0])
        Pf[k] = P
    Ps = Pf.copy()
    for k in range(K - 2, -1, -1):
        C = Pf[k] @ F.T @ np.linalg.inv(Pp[k + 1])
        Ps[k] = Pf[k] + C @ (Ps[k + 1] - Pp[k + 1]) @ C.T
    return Ps[:, 0, 0].copy()


def pass_reference(steps: F64, meas: F64, weight: F64, dt: float, sigma: float, p: MotionParams) -> F64:
    """Kalman filter over the knots, each foot's odometry with variance σ² / weight (weight 0: left
    out), then the RTS smoother. Returns the smoothed states (K, 6) [v_xyz, b_xyz]."""
    K = len(steps)
    qv, qb = p.accel_noise**2 * dt, p.bias_walk**2 * dt
    r = sigma**2
    st, ms, wt = steps.tolist(), meas.tolist(), weight.tolist()
    xf = [[0.0] * 6 for _ in range(K)]
    xp = [[0.0] * 6 for _ in range(K)]
    Pf = [(0.0, 0.0, 0.0)] * K
    Pp = [(0.0, 0.0, 0.0)] * K
    # start: v from the first knot's feet (or rest), unknown to 1 m/s; bias unknown to 0.2 m/s²
    first = [m for m, a in zip(ms[0], wt[0], strict=True) if a > 0]
    v = [sum(c) / len(first) for c in zip(*first, strict=True)] if first else [0.0, 0.0, 0.0]
    x = [*v, 0.0, 0.0, 0.0]
    a, b, c = 1.0, 0.0, 0.04  # P_vv, P_vb, P_bb
    for k in range(K):
        if k:
            s = st[k]
            x = [x[0] + s[0] - dt * x[3], x[1] + s[1] - dt * x[4], x[2] + s[2] - dt * x[5], x[3], x[4], x[5]]
            a, b = a - 2 * dt * b + dt * dt * c + qv, b - dt * c
            c = c + qb
        xp[k] = x
        Pp[k] = (a, b, c)
        for j in (0, 1):
            wj = wt[k][j]
            if wj <= 0.0:
                continue
            m = ms[k][j]
            y0, y1, y2 = m[0] - x[0], m[1] - x[1], m[2] - x[2]
            S = a + r / wj
            kv, kb = a / S, b / S
            x = [
                x[0] + kv * y0,
                x[1] + kv * y1,
                x[2] + kv * y2,
                x[3] + kb * y0,
                x[4] + kb * y1,
                x[5] + kb * y2,
            ]
            a, b, c = a - kv * a, b - kv * b, c - kb * b
        xf[k] = x
        Pf[k] = (a, b, c)
    # RTS: C_k = P_f,k Fᵀ P_p,k+1⁻¹ (2 × 2, batched), then x_s,k = x_f,k + C_k (x_s,k+1 − x_p,k+1)
    pf, pp = np.array(Pf), np.array(Pp)
    Pfm = np.stack([pf[:, 0], pf[:, 1], pf[:, 1], pf[:, 2]], axis=1).reshape(K, 2, 2)
    Ppm = np.stack([pp[:, 0], pp[:, 1], pp[:, 1], pp[:, 2]], axis=1).reshape(K, 2, 2)
    Ft = np.array([[1.0, 0.0], [-dt, 1.0]])
    C = (Pfm[:-1] @ Ft @ np.linalg.inv(Ppm[1:])).tolist()
    xs = [row[:] for row in xf]
    for k in range(K - 2, -1, -1):
        (c00, c01), (c10, c11) = C[k]
        nxt, pred, cur = xs[k + 1], xp[k + 1], xs[k]
        for ax in range(3):
            dv, db = nxt[ax] - pred[ax], nxt[ax + 3] - pred[ax + 3]
            cur[ax] += c00 * dv + c01 * db
            cur[ax + 3] += c10 * dv + c11 * db
    return np.array(xs)


def solve_block_tridiagonal_stacked(diag: F64, upper: F64, g: F64) -> F64:
    """core/blocktri.py's `solve_block_tridiagonal` as it was before its blocks went entry by entry
    (`reduce_symmetric`): the same cyclic reduction on (2, 2, n) stacks of blocks. diag (n, 2, 2),
    upper (n − 1, 2, 2), g (n, 2, m) -> x (n, 2, m)."""
    x = _reduce_stacked(np.moveaxis(diag, 0, -1), np.moveaxis(upper, 0, -1), np.moveaxis(g, 0, -1))
    return np.ascontiguousarray(np.moveaxis(x, -1, 0))


def _reduce_stacked(diag: F64, upper: F64, g: F64) -> F64:
    n = diag.shape[-1]
    if n == 1:
        return _matmul(_inverse(diag), g)
    ne, no = (n + 1) // 2, n // 2
    d_odd = _inverse(diag[..., 1::2])
    left = upper[..., 0::2][..., :no]  # (o − 1, o) for the odd blocks o = 1, 3, ...
    right = np.zeros((2, 2, no))  # (o, o + 1); zero for o = n − 1
    right[..., : (n - 1) // 2] = upper[..., 1::2]
    pl = _matmul(left, d_odd)
    pr = _matmul(_transpose(right), d_odd)[..., : ne - 1]
    d2, g2, g_odd = diag[..., 0::2].copy(), g[..., 0::2].copy(), g[..., 1::2]
    d2[..., :no] -= _matmul(pl, _transpose(left))
    d2[..., 1:] -= _matmul(pr, right[..., : ne - 1])
    g2[..., :no] -= _matmul(pl, g_odd)
    g2[..., 1:] -= _matmul(pr, g_odd[..., : ne - 1])
    x_even = _reduce_stacked(d2, -_matmul(pl, right)[..., : ne - 1], g2)
    after = np.zeros(g_odd.shape)
    after[..., : ne - 1] = x_even[..., 1:]
    x: F64 = np.empty(g.shape)
    x[..., 0::2] = x_even
    x[..., 1::2] = _matmul(d_odd, g_odd - _matmul(_transpose(left), x_even[..., :no]) - _matmul(right, after))
    return x


def relative_velocities_rows(
    quat: F64, gyro: F64, feet: list[tuple[F64, F64]], T: float, rate_rows: int, shift: F64 | None = None
) -> F64:
    """core/motion.py's `relative_velocities` with the gyro and every ṙ given, as it was before its blocks
    went column by column (`_relative_block`): (N, 3) rows, ω × (r − shift) by `cross`, turned in place
    with the copies of ṙ (`rotate_in_place`), the moving mean of each whole block."""
    n = len(quat)
    out: F64 = np.empty((n, len(feet), 3))
    h = rate_rows
    for start in range(0, n, motion._ROWS_BLOCK):
        stop = min(n, start + motion._ROWS_BLOCK)
        lo, hi = max(0, start - h), min(n, stop + h)
        turns = [cross(gyro[lo:hi], r[lo:hi] if shift is None else r[lo:hi] - shift) for r, _ in feet]
        rates = [np.array(rate[lo:hi]) for _, rate in feet]
        rotate_in_place(quat[lo:hi], *turns, *rates)
        for j, (turn, rate) in enumerate(zip(turns, rates, strict=True)):
            mean = motion._moving_mean(turn, h)
            mean += rate
            out[start:stop, j] = mean[start - lo : stop - lo]
    return out
