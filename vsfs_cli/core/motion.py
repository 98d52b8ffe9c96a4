"""Base velocity in the world, offline, from the IMU and the leg odometry of the feet in contact; and
the world velocity of each foot's contact point.

A foot's contact point moves, relative to the IMU, at u_i = R(ω × r_i + ṙ_i) (r_i: the point in the IMU
frame from the encoders' TF, R: IMU to world, ω: the gyro). Its world velocity is v_i = v_b + u_i, v_b the
velocity of the IMU. A foot that holds still measures v_b = −u_i: leg odometry.

v_b comes from a linear Kalman filter and an RTS smoother, given R, on knots every `knot_rows` rows
(10 ms): state per world axis [v, b] (b: the world-frame acceleration bias, which also takes up slow
orientation error), v_k = v_{k−1} + ∫(a − b) dt between the knots, with the IMU's world acceleration a.
Each foot in contact over a knot's window measures the window mean of −u_i. A slipping foot's odometry
is an outlier: the smoother is reweighted with Huber's loss, which is convex, so no early mistake locks
good feet out, and then every foot whose residual fails a chi-square test (3 dof) is left out for a last
pass (`_robust_smooth`); last, each foot is tested against the estimate made without it (a foot alone on
the ground that slides gently is otherwise followed: `_left_out_fails`). With no foot accepted the IMU
alone carries v_b. Between the knots the 1 kHz velocity
follows the IMU's integral from the neighbouring knots, blended linearly.

The smoother's estimate is a linear least-squares solution; its normal matrix is block tridiagonal, and
the axes share it (same noise on each), so each pass is one block-tridiagonal solve with the three axes
as right-hand sides (`_pass`; the filter and smoother as loops are the tests' oracle).
"""
# ruff: noqa: RUF002  (the maths is written as maths: −, ·, ω, ×)

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vsfs_cli.core.blocktri import Block, Sym, block_tridiagonal_inverse, reduce_symmetric
from vsfs_cli.core.noise import median_in_place
from vsfs_cli.model.finite import all_finite
from vsfs_cli.model.rotation import BLOCK, matrices, rotate
from vsfs_cli.model.signals import F64, Bool

_ROWS_BLOCK = 65536  # rows per block of the per-row interpolation (`_rows`)
ROW_NOISE_SAMPLES = 50_000  # rows per foot `row_noise` looks at, at most
TRIM = 6.0  # robust sigmas: a knot's odometry change beyond it is a slip, not noise
NOISE_GAPS = (3, 4)  # knots apart whose odometry errors are independent (the ±rate_rows means: ±1 knot)


@dataclass(frozen=True)
class MotionParams:
    knot_rows: int = 10  # rows per filter step (10 ms on the 1 ms grid); even
    accel_noise: float = 0.005  # m/s^1.5, floor of the IMU's measured acceleration noise density
    bias_walk: float = 0.01  # m/s^2.5: random walk of the world-frame acceleration bias
    gate: float = 11.34  # chi-square (3 dof, 99 %) a foot's residual must stay below to be kept
    huber: float = 1.0  # residual (in odometry sigmas) beyond which a foot's weight falls as 1 / residual
    iterations: int = 6  # reweighting passes at most (they stop once the weights settle)
    drop_rounds: int = 4  # passes at most that drop the feet failing the gate (until none is new)
    min_odometry_noise: float = 0.003  # m/s, floor of the measured leg-odometry noise per knot
    default_odometry_noise: float = 0.02  # m/s, when the log has no double support to measure it
    rate_rows: int = 5  # ṙ and ω × r averaged over ±rate_rows rows (10 ms): encoder and gyro noise
    leave_out: bool = True  # test each foot against the estimate made without it (`_left_out_fails`)
    # chi-square (3 dof, 99.9 %) of that test: it runs on every knot a foot is alone on the ground, and a
    # holding foot dropped by chance costs the stance its anchor (at 99 %, one knot of the light walk's
    # final hop failed at 12 and made a false event)
    leave_out_gate: float = 16.27


@dataclass(frozen=True)
class Motion:
    """base_vel (N, 3) world velocity of the IMU, m/s; relative (N, 2, 3) each contact point's velocity
    relative to the IMU (the `u` given); used (N, 2) bool: the foot's odometry of its knot in the
    smoother's final solve (weight > 0: in contact, and neither dropped by the drop rounds nor by the
    leave-out test); only tests read it; odometry_noise: the measured leg-odometry noise per axis (m/s)
    of one knot; accel_noise: the IMU's measured acceleration noise density (m/s^1.5) the filter used;
    vel_sd (N,) the smoother's posterior standard deviation of base_vel per axis (m/s;
    `velocity_variance` of the final solve's weights, Huber's included; between knots linear in the
    variance; None: not computed)."""

    base_vel: F64
    relative: F64
    used: Bool
    odometry_noise: float
    accel_noise: float = 0.0
    vel_sd: F64 | None = None

    @property
    def contact_vel(self) -> F64:
        """(N, 2, 3) world velocity of each contact point [left, right], v_b + u: made on request (on
        an hour's grid it is 170 MB; the fused detector adds only the horizontal part in place)."""
        out: F64 = self.base_vel[:, None, :] + self.relative
        return out


def relative_velocity(
    quat: F64, gyro: F64 | None, r: F64, r_rate: F64 | None, T: float, rate_rows: int
) -> F64:
    """u = R(ω × r + ṙ), (N, 3) world frame, from the IMU orientation (N, 4), gyro (N, 3) or None, the
    contact point r (N, 3) in the IMU frame and its material velocity ṙ (N, 3) there (None: central
    differences of r over ±rate_rows rows). ω × r is averaged over ±rate_rows rows (gyro noise).
    Without a gyro, d(R r)/dt by central differences (orientation noise then enters directly).

    In blocks of rows, each with rate_rows rows more either side (as far as the differences and means
    reach): the rows of one pass over the whole segment, without a dozen (N, 3) temporaries."""
    n = len(r)
    out: F64 = np.empty((n, 3))
    h = rate_rows
    for start in range(0, n, _ROWS_BLOCK):
        stop = min(n, start + _ROWS_BLOCK)
        lo, hi = max(0, start - h), min(n, stop + h)
        part = _relative_rows(
            quat[lo:hi],
            None if gyro is None else gyro[lo:hi],
            r[lo:hi],
            None if r_rate is None else r_rate[lo:hi],
            T,
            h,
        )
        out[start:stop] = part[start - lo : stop - lo]
    return out


def relative_velocities(
    quat: F64, gyro: F64 | None, feet: list[tuple[F64, F64 | None]], T: float, rate_rows: int,
    shift: F64 | None = None,
) -> F64:  # fmt: skip
    """(N, len(feet), 3): `relative_velocity` of each foot's (r − shift, ṙ), the same values (shift (3,):
    a point of the IMU's body the r are taken from; None: its origin). With the gyro and every ṙ given
    (the encoders' TF), in one pass of blocks, column by column (`_relative_block`); else foot by foot."""
    n = len(quat)
    out: F64 = np.empty((n, len(feet), 3))
    if gyro is None or any(rate is None for _, rate in feet):
        for j, (r, rate) in enumerate(feet):
            out[:, j] = relative_velocity(quat, gyro, r if shift is None else r - shift, rate, T, rate_rows)
        return out
    h = rate_rows
    for start in range(0, n, _ROWS_BLOCK):
        stop = min(n, start + _ROWS_BLOCK)
        lo, hi = max(0, start - h), min(n, stop + h)
        blocks = [(r[lo:hi], rate[lo:hi]) for r, rate in feet if rate is not None]
        _relative_block(quat[lo:hi], gyro[lo:hi], blocks, shift, h, out[start:stop], start - lo)
    return out


def _relative_block(
    quat: F64, gyro: F64, feet: list[tuple[F64, F64]], shift: F64 | None, h: int, out: F64, first: int
) -> None:
    """out[:, j] <- rows first.. of the moving mean over ±h rows of R(ω × (r − shift)) plus R ṙ, each
    foot j of `feet` (r, ṙ) over the block's rows: `rotate`'s, `cross`'s and `_moving_mean`'s operations
    in their order (the same bits), on contiguous columns rather than (N, 3) rows: no copies of ṙ to
    rotate in place, no interleaved (N, 3) temporaries, each row's R(q) made once for every foot (the
    rows of a 3-long axis cost numpy a pass per column anyway)."""
    n = len(quat)
    g0, g1, g2 = (np.ascontiguousarray(gyro[:, k]) for k in range(3))
    turns, rates = [], []
    for r, _ in feet:
        b0, b1, b2 = (r[:, k] if shift is None else r[:, k] - shift[k] for k in range(3))
        c0 = g1 * b2
        c0 -= g2 * b1
        c1 = g2 * b0
        c1 -= g0 * b2
        c2 = g0 * b1
        c2 -= g1 * b0
        turns.append((c0, c1, c2))
        rates.append(tuple(np.empty(n) for _ in range(3)))
    spun = [tuple(np.empty(n) for _ in range(3)) for _ in feet]
    for s in range(0, n, BLOCK):  # R(q) in rotate's blocks (its nine entries stay in cache)
        rows = slice(s, s + BLOCK)
        m = matrices(quat[rows])
        for (_, rate), turn, turned, rated in zip(feet, turns, spun, rates, strict=True):
            _apply_columns(m, [c[rows] for c in turn], [c[rows] for c in turned])
            _apply_columns(m, [rate[rows, k] for k in range(3)], [c[rows] for c in rated])
    rows_out = slice(first, first + len(out))
    for j, (turned, rated) in enumerate(zip(spun, rates, strict=True)):
        for k in range(3):
            np.add(_moving_mean_column(turned[k], h)[rows_out], rated[k][rows_out], out=out[:, j, k])


def _apply_columns(m: F64, v: list[F64], into: list[F64]) -> None:
    """into[k] <- row k of R v for `matrices` m (9, N), v and into as three columns (N,): apply_matrices'
    terms summed left to right (its bits)."""
    for k in range(3):
        np.multiply(m[3 * k], v[0], out=into[k])
        into[k] += m[3 * k + 1] * v[1]
        into[k] += m[3 * k + 2] * v[2]


def _moving_mean_column(x: F64, h: int) -> F64:
    """`_moving_mean` of one column (N,) (N >= 1), its operations on a 1-D array: the running sums after
    a leading zero, the inner rows' shifted slices, the ends' shorter windows (the same bits)."""
    n = len(x)
    c = np.empty(n + 1)
    c[0] = 0.0
    np.cumsum(x, out=c[1:])
    out: F64 = np.empty(n)
    inner = max(n - 2 * h, 0)
    np.subtract(c[2 * h + 1 :], c[:inner], out=out[h : h + inner])
    out[h : h + inner] /= 2 * h + 1
    head, tail = np.arange(min(h, n)), np.arange(max(h + inner, min(h, n)), n)
    for ends in (head, tail):
        hi, lo = np.minimum(ends + h + 1, n), np.maximum(ends - h, 0)
        out[ends] = (c[hi] - c[lo]) / (hi - lo)
    return out


def _relative_rows(quat: F64, gyro: F64 | None, r: F64, r_rate: F64 | None, T: float, rate_rows: int) -> F64:
    rate = _central_rate(r, T, rate_rows) if r_rate is None else r_rate
    if gyro is None:
        out: F64 = (
            _central_rate(rotate(quat, r), T, rate_rows)
            + rotate(quat, rate)
            - rotate(quat, _central_rate(r, T, rate_rows))
        )
        return out
    turn = _moving_mean(rotate(quat, np.cross(gyro, r)), rate_rows)
    turn += rotate(quat, rate)
    return turn


def _central_rate(x: F64, T: float, h: int) -> F64:
    """(x[k + h] − x[k − h]) / (2 h T), one-sided (shorter) at the ends. (N, k) -> (N, k)."""
    n = len(x)
    if n < 2:
        return np.zeros_like(x)
    out: F64 = np.empty(x.shape)
    inner = max(n - 2 * h, 0)  # rows with h either side: shifted slices, no index arrays (long logs)
    np.subtract(x[2 * h :], x[:inner], out=out[h : h + inner])  # [:inner]: h < n < 2h has none
    out[h : h + inner] /= 2 * h * T
    ends = np.r_[0 : min(h, n), max(h + inner, min(h, n)) : n]
    hi, lo = np.minimum(ends + h, n - 1), np.maximum(ends - h, 0)
    out[ends] = (x[hi] - x[lo]) / ((hi - lo)[:, None] * T)
    return out


def _moving_mean(x: F64, h: int) -> F64:
    """Centred mean over ±h rows (fewer at the ends). (N, k) -> (N, k)."""
    n = len(x)
    c = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    out: F64 = np.empty(x.shape)
    inner = max(n - 2 * h, 0)  # rows with h either side, as shifted slices
    np.subtract(c[2 * h + 1 :], c[:inner], out=out[h : h + inner])  # [:inner]: h < n < 2h has none
    out[h : h + inner] /= 2 * h + 1
    ends = np.r_[0 : min(h, n), max(h + inner, min(h, n)) : n]
    hi, lo = np.minimum(ends + h + 1, n), np.maximum(ends - h, 0)
    out[ends] = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return out


def _moving_mean_at(x: F64, h: int, rows: np.ndarray) -> F64:
    """`_moving_mean(x, h)[rows]`, the same bits, without its (N, k) temporaries (0.17 GB on an hour's
    segment): the running sums go in blocks of _ROWS_BLOCK rows, each carried on from the last one's
    final sum (every sum the same additions in the same order), kept only where the rows' windows end.
    A row's mean is (c[hi] − c[lo]) / (hi − lo) inside as at the ends (the count as a float either way).
    rows ascending: each block's window ends are then one slice of them (found by searchsorted), not
    a mask over all of them per block (that mask and its gathers were 6x the running sums' cost). The
    blocks' sums share one block's room, the carried sum in its first entry (no concatenation a block),
    and go column by column (x's columns are strided views: as (N, k) rows numpy's loops run k long)."""
    n = len(x)
    hi, lo = np.minimum(rows + h + 1, n), np.maximum(rows - h, 0)  # both ascending, as rows
    blocks = []  # (start, stop, and the slices of hi and of lo that end in the block: start < need <= stop)
    for start in range(0, n, _ROWS_BLOCK):
        stop = min(start + _ROWS_BLOCK, n)
        ends = [np.searchsorted(need, (start, stop), side="right").tolist() for need in (hi, lo)]
        blocks.append((start, stop, ends))
    out: F64 = np.empty((len(rows), x.shape[1]))
    room = np.empty(min(n, _ROWS_BLOCK) + 1)  # one block's sums after the last one's
    for k in range(x.shape[1]):
        c_hi, c_lo = np.zeros(len(rows)), np.zeros(len(rows))  # c[i]: the sum of x[:i]; c[0] = 0
        column = x[:, k]
        for start, stop, ends in blocks:
            m = stop - start
            if start == 0:
                sums = np.cumsum(column[start:stop], out=room[:m])  # c[start + 1 : stop + 1]
            else:  # carried on: the last block's final sum first, then this block's
                room[0] = sums[-1]
                room[1 : m + 1] = column[start:stop]
                sums = np.cumsum(room[: m + 1], out=room[: m + 1])[1:]
            for need, c, (i0, i1) in zip((hi, lo), (c_hi, c_lo), ends, strict=True):
                c[i0:i1] = sums[need[i0:i1] - start - 1]
        c_hi -= c_lo
        np.divide(c_hi, hi - lo, out=out[:, k])
    return out


def estimate_motion(
    acc_w: F64, u: F64, contact: Bool, T: float, params: MotionParams | None = None, overwrite: bool = False
) -> Motion:
    """Base and contact-point velocities of one contiguous segment.

    acc_w (N, 3): world acceleration of the IMU, gravity removed, m/s²; u (N, 2, 3): each foot's
    contact-point velocity relative to the IMU (`relative_velocity`), world frame; contact (N, 2) bool.
    overwrite: acc_w is the caller's to lose: its integral is made in its place (on an hour's segment
    86 MB fewer while the smoother's rows are made), the same values as in an array of its own.
    """
    p = params or MotionParams()
    n = len(acc_w)
    W = max(2, p.knot_rows + p.knot_rows % 2)
    K = (n - 1) // W
    if K < 2:  # too short for the filter: the IMU's integral from rest
        vb = np.cumsum(acc_w, axis=0) * T
        return Motion(
            vb,
            u,
            np.zeros((n, 2), dtype=bool),
            p.default_odometry_noise,
            p.accel_noise,
            np.full(n, p.default_odometry_noise),
        )
    # trapezoid integral of a at every row, and the knots at the windows' centres
    integ = acc_w if overwrite else np.zeros((n, 3))  # (in place: each (N, 3) is 86 MB on an hour's grid)
    np.add(acc_w[1:], acc_w[:-1], out=integ[1:])  # (overwriting: numpy reads what it overlaps first)
    integ[0] = 0.0
    integ[1:] *= 0.5 * T
    np.cumsum(integ[1:], axis=0, out=integ[1:])
    centre = np.arange(K) * W + W // 2
    steps = np.diff(integ[centre], axis=0, prepend=integ[centre[:1]])  # (K, 3); the first is zero
    # leg odometry: −(window mean of u) where the foot is in contact over the whole window
    # (knot k's window: rows kW to kW + W, W + 1 of them; sums of reshaped rows: no (N, 2, 3) cumsum)
    meas = -(_window_sums(u[: K * W].reshape(K, W, 2, 3)) + u[W : K * W + 1 : W]) / (W + 1)  # (K, 2, 3)
    has = _all_rows(contact[: K * W].reshape(K, W, 2)) & contact[W : K * W + 1 : W]  # (K, 2)
    dt = W * T
    sigma, accel = _noise_levels(meas, has, steps, dt, p)
    p = replace(p, accel_noise=accel)
    x, weight = _robust_smooth(steps, meas, has, dt, sigma, p)
    vb = _rows(x, integ, centre, W, T, n)
    del integ  # 86 MB on an hour's grid, not needed through the covariance below
    used_k = weight > 0
    # the covariance of the estimate the smoother made, from that solve's weights: not of the feet
    # within the gate of it, which counts dropped knots that happen to agree with the estimate (a
    # third to a half of them on 1 cm/s noise) as if kept, and reads 35 % low across a dropped slide
    var_k = velocity_variance(weight, dt, sigma, p)
    vel_sd = np.interp(np.arange(n, dtype=np.float64), centre.astype(np.float64), var_k)
    np.sqrt(vel_sd, out=vel_sd)
    used = np.zeros((n, 2), dtype=bool)
    for j in range(2):
        used[: K * W, j] = np.repeat(used_k[:, j], W)
    return Motion(vb, u, used, sigma, p.accel_noise, vel_sd)


def _window_sums(windows: F64) -> F64:
    """windows (K, W, ...) -> (K, ...): `.sum(axis=1)`, each window's rows added one by one in their
    order, as numpy's reduction over a middle axis adds them (its bits), without that reduction's loop
    per window over the few entries after the axis (a third slower on the knots' (K, 10, 2, 3) rows)."""
    out: F64 = windows[:, 0].copy()
    for i in range(1, windows.shape[1]):
        out += windows[:, i]
    return out


def _all_rows(windows: Bool) -> Bool:
    """windows (K, W, k) -> (K, k): `.all(axis=1)`, each window's rows and-ed one by one (numpy's
    reduction over the middle axis of a (K, 10, 2) bool array is 3x slower than W slice-wise ands)."""
    out: Bool = windows[:, 0].copy()
    for i in range(1, windows.shape[1]):
        out &= windows[:, i]
    return out


def _robust_smooth(
    steps: F64, meas: F64, has: Bool, dt: float, sigma: float, p: MotionParams
) -> tuple[F64, F64]:
    """The smoothed knots (K, 6) with the slipping feet left out, and the feet's weights (K, 2) in the
    pass that made them (Huber's when nothing was dropped, else 1 for the kept feet and 0 for the
    rest): what the smoother kept, and what its covariance is of. A slipping foot's odometry is an
    outlier, so the smoother is reweighted (Huber: a foot's weight is min(1, huber / residual), the
    residual against the last smoothed estimate in odometry sigmas). Huber's loss is convex, so the
    answer does not depend on which foot was believed first: a forward gate, once the estimate has
    drifted, rejects every foot from then on. Then every foot whose residual fails the chi-square gate
    (one knot either side too: a slip starts and ends gradually) is dropped and the smoother run again,
    until no foot fails anew, so that no part of a slide is averaged into v_b."""
    w = has.astype(np.float64)
    x = _pass(steps, meas, w, dt, sigma, p)
    for _ in range(p.iterations):
        e = _residual(meas, x, sigma)
        new = np.where(has, np.minimum(1.0, p.huber / np.maximum(e, 1e-12)), 0.0)
        settled = float(np.abs(new - w).max()) < 0.01
        w = new
        x = _pass(steps, meas, w, dt, sigma, p)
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
        x = _pass(steps, meas, w, dt, sigma, p)
    if p.leave_out:
        fails = _left_out_fails(steps, meas, has & ~bad, dt, sigma, p)
        if (fails & ~bad).any():
            bad |= fails
            w = (has & ~bad).astype(np.float64)
            x = _pass(steps, meas, w, dt, sigma, p)
    return x, w


def _left_out_fails(steps: F64, meas: F64, kept: Bool, dt: float, sigma: float, p: MotionParams) -> Bool:
    """(K, 2) the feet kept alone at a knot whose odometry fails the chi-square gate against the
    estimate made without that foot, with that estimate's own variance (±1 knot, as in the drop
    rounds). The residual against the estimate that used the foot cannot see a foot the smoother
    followed: alone on the ground (single support) a foot whose slide speeds up gently (0.5 m/s² on the
    bench's imperfect-sensor walks) costs the IMU's process noise less than Huber's loss of rejecting
    it, so v_b followed the sliding foot and its slip speed read 5-9 cm/s low for the rest of the
    stance. Without the foot the IMU bridges the knots between those where feet held, and the foot's
    odometry is tested against that bridge, widened by how far the IMU's noise lets it stray. Only a foot
    alone is tested so: where both feet are kept, either one left out leaves the other to judge it, and
    a foot sliding there would throw out the one that holds (Huber's reweighting settles those)."""
    out = np.zeros_like(kept)
    alone = kept.sum(axis=1) == 1
    for j in range(kept.shape[1]):
        if not (kept[:, j] & alone).any():
            continue
        w = kept.astype(np.float64)
        w[:, j] = 0.0
        x = _pass(steps, meas, w, dt, sigma, p)
        var = velocity_variance(w, dt, sigma, p)  # (K,) per axis
        chi = _foot_squares(meas, x, j) / (sigma**2 + var)
        out[:, j] = kept[:, j] & alone & (chi > p.leave_out_gate)
    out[1:] |= out[:-1].copy()
    out[:-1] |= out[1:].copy()
    return out & kept


def _residual(meas: F64, x: F64, sigma: float) -> F64:
    """(K, 2): each foot's odometry against the smoothed base velocity, in odometry sigmas: for each
    foot, √(Σ (meas − v)²) / σ over the axes in their order (`_squares`' sum, the same bits), one (K,)
    column at a time: meas − v as a (K, 2, 3) broadcast runs numpy's loop 3 entries at a time (the
    drop rounds and the reweighting ask for it 10-20 times a segment)."""
    out: F64 = np.empty(meas.shape[:2])
    for j in range(meas.shape[1]):
        sq = _foot_squares(meas, x, j)
        np.sqrt(sq, out=sq)
        sq /= sigma
        out[:, j] = sq
    return out


def _foot_squares(meas: F64, x: F64, j: int) -> F64:
    """(K,): `_squares(meas[:, j] − x[:, :3])` (the same bits), axis by axis on (K,) columns."""
    d = meas[:, j, 0] - x[:, 0]
    sq: F64 = d * d
    for axis in (1, 2):
        d = meas[:, j, axis] - x[:, axis]
        d *= d
        sq += d
    return sq


def _squares(d: F64) -> F64:
    """(..., 3) -> (...): the sum of the squares of the last axis, d₀² + d₁² + d₂² in that order: the
    bits of np.linalg.norm's (and np.sum's) sum over it, which numpy makes 5x slower on (K, 2, 3)
    arrays (a reduction along a 3-long axis is a loop per element; the smoother runs it a dozen times)."""
    out: F64 = d[..., 0] * d[..., 0]
    out += d[..., 1] * d[..., 1]
    out += d[..., 2] * d[..., 2]
    return out


def _noise_levels(meas: F64, has: Bool, steps: F64, dt: float, p: MotionParams) -> tuple[float, float]:
    """(leg-odometry noise per axis and knot, IMU acceleration noise density), both measured. A foot
    down over knots k apart sees v_b change by what the IMU integrated in between: the rest of the
    change, d_k, has variance 2σ_m² + k·σ_a²·dt (σ_m the odometry's, σ_a the IMU's) while the feet's
    odometry errors of those knots are independent. They are not from one knot to the next: the gyro's
    and the TF's ±rate_rows means (and a coarse TF's wider ones) reach into the neighbouring knot, so
    d_1 would take correlated gyro noise for IMU noise (a gyro 5 times noisier made the IMU look 3
    times noisier, and the smoother then followed a sliding foot). Hence knots NOISE_GAPS apart; a slip
    shows in few knots, so the median absolute deviations ignore it. Both feet's errors from the gyro
    are alike, which is why the feet are not compared with each other.
    The IMU's share is no more than its own steps' scatter (`_white_steps_var`). Floors:
    p.min_odometry_noise and p.accel_noise."""
    near, far = NOISE_GAPS
    if len(has) <= far:
        return p.default_odometry_noise, p.accel_noise
    down = has[far:].copy()  # (K - far, 2): the foot down over the knots `far` apart and all between
    for i in range(1, far + 1):
        down &= has[far - i : len(has) - i]
    if down.sum() < 20:
        return p.default_odometry_noise, p.accel_noise
    cum = np.cumsum(steps, axis=0)
    var = {}
    for k in (near, far):
        moved = cum[far:] - cum[far - k : len(cum) - k]  # the IMU's integral over the k knots ending here
        d = meas[far:] - meas[far - k : len(meas) - k]
        for j in range(d.shape[1]):  # − moved, axis by axis: as a (K, 1, 3) broadcast numpy's loop is 3 long
            for axis in range(3):
                d[:, j, axis] -= moved[:, axis]
        var[k] = _robust_var(d[down].ravel())
    # the growth from near to far is the IMU's, but measured through the odometry's scatter: a noisy
    # gyro widens the trim so far that slips and touch-down bursts count too (5x gyro noise at 200 Hz
    # read the same accelerometer 3x noisier), hence never more than the IMU's own scatter says
    imu = min(max((var[far] - var[near]) / (far - near), 0.0), _white_steps_var(steps))
    sigma = max(p.min_odometry_noise, float(np.sqrt(max(var[near] - near * imu, 0.0) / 2.0)))
    return sigma, max(p.accel_noise, float(np.sqrt(imu / dt)))


def _white_steps_var(steps: F64) -> float:
    """An upper bound on the variance of the IMU's white noise in one knot's integral (m²/s²), from the
    IMU alone: the robust spread of the knots' steps' second differences (6 σ² for independent steps;
    the body's own acceleration, smooth over tens of ms, adds to it, never takes from it; the touch-downs'
    jolts are the outliers the MAD ignores). The integral of an IMU sampled at 200 Hz holds 200 Hz worth
    of samples, so its noise comes out as σ_a² · dt for that rate, whatever the grid."""
    if len(steps) < 20:
        return math.inf
    d = np.diff(steps[1:], n=2, axis=0).ravel()  # steps[0] is zero by construction
    mad = float(np.median(np.abs(d - np.median(d))))
    return (1.4826 * mad) ** 2 / 6.0


def row_noise(u: F64, contact: Bool, knot_rows: int) -> float:
    """The noise per row and axis (m/s) of the horizontal relative velocities u (N, 2, 3) beyond their
    knot means: the robust spread (1.4826·MAD) of u less its centred mean over a knot's window, on the
    rows in contact. The leg-odometry noise (`_noise_levels`) is that of the knots' means, in which white
    encoder noise largely cancels (the mean of central differences telescopes); a row's contact-point
    speed has both."""
    h = max(1, knot_rows // 2)
    stride = max(1, len(u) // ROW_NOISE_SAMPLES)  # a spread needs thousands of rows, not an hour's
    parts = []
    sampled = np.arange(0, len(u), stride)
    for j in range(u.shape[1]):
        horizontal = u[::stride, j, :2] - _moving_mean_at(u[:, j, :2], h, sampled)
        hp = horizontal[contact[::stride, j]]
        if len(hp):
            parts.append(hp.ravel())
    if not parts:
        return 0.0
    d = np.concatenate(parts)  # this function's own: its medians reorder it in place, no copies
    if not all_finite(d):
        return float(1.4826 * np.median(np.abs(d - np.median(d))))  # NaN, as np.median makes it
    np.subtract(d, median_in_place(d), out=d)
    return float(1.4826 * median_in_place(np.abs(d, out=d)))


def _robust_var(d: F64) -> float:
    """The variance of d without its outliers (beyond TRIM robust sigmas of the median: slips), the
    heavy but real tails of an IMU's error (its bursts at touch-downs) kept."""
    med = float(np.median(d))
    sigma = 1.4826 * float(np.median(np.abs(d - med)))
    bulk = d[np.abs(d - med) <= TRIM * sigma] if sigma > 0 else d
    return float(np.mean((bulk - med) ** 2)) if len(bulk) else 0.0


def _pass(steps: F64, meas: F64, weight: F64, dt: float, sigma: float, p: MotionParams) -> F64:
    """The smoothed states (K, 6) [v_xyz, b_xyz] of the Kalman filter and RTS smoother over the knots,
    each foot's odometry with variance σ² / weight (weight 0: left out). The smoother's estimate is the
    least-squares solution of the linear model, so it is solved as one: the prior on the first knot,
    each step's process residual x_k − F x_{k−1} − [s_k, 0] weighed by Q⁻¹ and each foot's odometry
    weighed by weight / σ² give normal equations H x = g whose H is block tridiagonal in the knots'
    states [v_k, b_k] (2 × 2 blocks); the axes share H, so they are three columns of g."""
    K = len(steps)
    iv = 1.0 / (p.accel_noise**2 * dt)
    first = weight[0] > 0
    g = np.zeros((2, 3, K))  # the blocks' index last, as `reduce_symmetric` takes it
    # the prior (_normal_matrix): v from the first knot's feet (or rest), bias 0
    g[0, :, 0] = meas[0, first].mean(axis=0) if first.any() else 0.0
    g[0] += np.einsum("kj,kja->ak", weight, meas) / sigma**2
    s = iv * steps[1:].T  # Q⁻¹ [s_k, 0] on x_k, and −Fᵀ Q⁻¹ [s_k, 0] = [−iv s_k, dt iv s_k] on x_{k−1}
    g[0, :, 1:] += s
    g[0, :, :-1] -= s
    g[1, :, :-1] += dt * s
    x = reduce_symmetric(*_normal_entries(weight, dt, sigma, p), g)
    return x.transpose(2, 0, 1).reshape(K, 6)


def _normal_entries(weight: F64, dt: float, sigma: float, p: MotionParams) -> tuple[Sym, Block]:
    """`_normal_matrix` as `reduce_symmetric` takes it, made entry by entry (the same sums in the same
    order: the same H): the diagonal blocks' (a, b, c) and the upper blocks' entries, which are one
    block for every knot (broadcast views)."""
    K = len(weight)
    iv, ib = 1.0 / (p.accel_noise**2 * dt), 1.0 / (p.bias_walk**2 * dt)
    F = np.array([[1.0, -dt], [0.0, 1.0]])
    Qi = np.diag([iv, ib])
    back = F.T @ Qi @ F
    entries = []
    for i, j, prior in ((0, 0, 1.0), (0, 1, 0.0), (1, 1, 1.0 / 0.04)):
        e = np.zeros(K)
        e[1:] += Qi[i, j]
        e[:-1] += back[i, j]
        if i == j == 0:
            e += _feet_sum(weight) / sigma**2
        e[0] += prior
        entries.append(e)
    up = -F.T @ Qi
    upper = tuple(np.broadcast_to(up[i, j], (K - 1,)) for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
    return (entries[0], entries[1], entries[2]), (upper[0], upper[1], upper[2], upper[3])


def _feet_sum(weight: F64) -> F64:
    """weight.sum(axis=1) of the feet's weights (K, 2), the same bits (the two columns added), without
    a reduction along a 2-long axis (20x slower)."""
    if weight.shape[1] != 2:
        out: F64 = weight.sum(axis=1)
        return out
    both: F64 = weight[:, 0] + weight[:, 1]
    return both


def _normal_matrix(weight: F64, dt: float, sigma: float, p: MotionParams) -> tuple[F64, F64]:
    """H of `_pass` for the feet's weights (K, 2): its diagonal blocks (K, 2, 2) and the blocks
    (k − 1, k) above them (K − 1, 2, 2). H is the inverse of the smoother's covariance (per axis)."""
    K = len(weight)
    iv, ib = 1.0 / (p.accel_noise**2 * dt), 1.0 / (p.bias_walk**2 * dt)  # Q⁻¹ = diag(iv, ib)
    F = np.array([[1.0, -dt], [0.0, 1.0]])
    Qi = np.diag([iv, ib])
    diag = np.zeros((K, 2, 2))
    diag[1:] += Qi  # step k's residual on x_k ...
    diag[:-1] += F.T @ Qi @ F  # ... and on x_{k−1}
    diag[:, 0, 0] += _feet_sum(weight) / sigma**2
    # the prior: v unknown to 1 m/s; bias 0, unknown to 0.2 m/s²
    diag[0] += np.diag([1.0, 1.0 / 0.04])
    upper = np.broadcast_to(-F.T @ Qi, (K - 1, 2, 2))  # H's block (k − 1, k)
    return diag, upper


def velocity_variance(weight: F64, dt: float, sigma: float, p: MotionParams) -> F64:
    """(K,) the smoother's posterior variance of v at each knot, per axis (m²/s²), for the feet's
    weights (K, 2): the [0, 0] entries of H⁻¹'s diagonal blocks (`block_tridiagonal_inverse`). Small
    where a foot held the base, growing across the knots the IMU alone carried (a slide in single
    support): how far a contact-point speed must rise before it is more than the estimate's noise."""
    diag, upper = _normal_matrix(weight, dt, sigma, p)
    cov = block_tridiagonal_inverse(diag, upper)
    out: F64 = np.maximum(cov[:, 0, 0], 0.0)
    return out


def _rows(x: F64, integ: F64, centre: np.ndarray, W: int, T: float, n: int) -> F64:
    """v_b on every row: from the knots either side along the IMU's integral, blended linearly. The rows
    from the first knot to the last are K − 1 windows of W rows, one per pair of knots: reshaped to
    (K − 1, W, 3), each term is a broadcast over them (`_between_knots`), not a gather per row; the
    rows before and after them by `_rows_of` (the per-row form, the same operations: the same bits)."""
    out: F64 = np.empty((n, 3))
    first, last = int(centre[0]), int(centre[-1])
    out[:first] = _rows_of(x, integ, centre, W, T, np.arange(first))
    per = max(1, _ROWS_BLOCK // W)  # knot pairs per block: the temporaries stay a block's size
    for k0 in range(0, len(centre) - 1, per):
        k1 = min(k0 + per, len(centre) - 1)
        rows = slice(first + k0 * W, first + k1 * W)
        _between_knots(x[k0 : k1 + 1], integ[rows], integ[centre[k0 : k1 + 1]], W, T, out=out[rows])
    out[last:] = _rows_of(x, integ, centre, W, T, np.arange(last, n))
    return out


def _between_knots(x: F64, at: F64, knots: F64, W: int, T: float, out: F64 | None = None) -> F64:
    """`_rows_of` on the W (K − 1) rows from the first of the knots x (K, 6) to before the last, their
    integrals `at` (W (K − 1), 3) and the knots' integrals (K, 3): the row t of a window is c0 + t. Into
    `out` (W (K − 1), 3) if given. A window's W rows go as one run of W · 3 entries (pairs, W · 3), each
    pair's terms tiled along it and each row's repeated for its three axes: every operation then runs
    over 30 contiguous entries, not over (pairs, W, 3) broadcasts whose innermost loops are 3 long
    (a third faster), each entry the same operands and operations (the same bits)."""
    pairs = len(x) - 1
    at3 = at.reshape(pairs, W * 3)
    t = np.arange(W)
    w = np.repeat(np.clip(t / W, 0.0, 1.0), 3)[None, :]
    since = np.repeat(t * T, 3)[None, :]  # (rows − c0) T
    until = np.repeat((W - t) * T, 3)[None, :]  # (c1 − rows) T

    def tiled(a: F64) -> F64:  # (pairs, 3) -> (pairs, W · 3): each pair's entries for each of its rows
        out: F64 = np.tile(a, (1, W))
        return out

    # in place, each product and sum as in `_rows_of` (IEEE addition and product commute: the same bits)
    fwd = np.subtract(at3, tiled(knots[:-1]), out=None if out is None else out.reshape(pairs, W * 3))
    fwd += tiled(x[:-1, :3])
    fwd -= tiled(x[:-1, 3:]) * since
    bwd = tiled(knots[1:])
    bwd -= at3
    np.subtract(tiled(x[1:, :3]), bwd, out=bwd)
    bwd += tiled(x[1:, 3:]) * until
    fwd *= 1.0 - w
    bwd *= w
    fwd += bwd
    rows: F64 = fwd.reshape(pairs * W, 3)
    return rows


def _rows_of(x: F64, integ: F64, centre: np.ndarray, W: int, T: float, rows: np.ndarray) -> F64:
    K = len(centre)
    at = integ[rows]
    k = np.clip((rows - centre[0]) // W, 0, K - 2)  # the knot at or before the row (clipped at ends)
    c0, c1 = centre[k], centre[k + 1]
    w = np.clip((rows - c0) / W, 0.0, 1.0)[:, None]
    fwd = x[k, :3] + (at - integ[c0]) - x[k, 3:] * ((rows - c0) * T)[:, None]
    bwd = x[k + 1, :3] - (integ[c1] - at) + x[k + 1, 3:] * ((c1 - rows) * T)[:, None]
    before, after = rows < centre[0], rows > centre[-1]
    out: F64 = (1.0 - w) * fwd + w * bwd
    out[before] = bwd[before]  # k = 0 there: the integral back from the first knot
    out[after] = (
        fwd[after]
        if K < 2
        else (x[-1, :3] + (at - integ[centre[-1]]) - x[-1, 3:] * ((rows - centre[-1]) * T)[:, None])[after]
    )
    return out
