"""The lag between the encoders' TF and the IMU, estimated from the log and taken out of the kinematics.

A robot's TF and IMU often run on different clocks: robot_state_publisher stamps the joint states
when it gets them, a few ms off the IMU driver's stamps. Nobody writes that lag down, and 8 ms of it
turns every swing of the base over the stance foot into a contact-point velocity.

The two sensors measure one motion: a foot that holds still gives v + R(ω × r) = −R ṙ (v the IMU's
velocity, r the foot's contact point in the IMU frame from TF, R the IMU's orientation, ω its gyro).
Each side is on one clock: the left on the IMU's (v = ∫ a dt, a its world acceleration; the gyro),
the right on the TF's (ṙ; R only turns it, a slow factor; r on the left is a position, slow too).
Leg odometry's usual v = −R(ω × r + ṙ) mixes the clocks: its ω × r matches the IMU at no lag whatever
the TF's, and the peak lands between the two (the bench's TF 8 ms behind read 11.1 ms; with the
robot layout's IMU 0.15 m above the base, more of the motion in ω × r, 0.9 ms). Both sides are
band-passed alike (high-passed: the integral drifts and the accelerometer has a bias; smoothed: TF
steps and noise) and compared as accelerations, their rates: the gait's slow sway would time the
match only loosely, the quicker motion (weight shifts, touch-downs) times it to about a ms. The lag
is where their cross-correlation peaks, refined between rows by a parabola, taken in chunks of
CHUNK_S and their median kept, and applied only when MIN_CHUNKS or more agree (AGREE). A sliding
stance foot is no leg odometry: rows where the two sides part by SLIDE_PARTS times their median
parting (the log's own sensor level; at most SLIDE_SPEED) at the first estimate are left out and the
chunks estimated again. Only single support counts, away from its ends
(SUPPORT_MARGIN_S): the forces (on the IMU's clock) say which foot stands, and near a switch a
lagging TF would already show the lifting foot moving, pulling the estimate towards 0. Only the
first WINDOW_S of the longest segment is read: a clock offset does not wander within a log, and an
hour's log then costs what a minute's does.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from vsfs_cli.align.kinematics import Kinematics
from vsfs_cli.model.finite import all_finite
from vsfs_cli.model.rotation import BLOCK, cross, matrices, normalized
from vsfs_cli.model.signals import F64, I64, Bool

MAX_LAG_S = 0.05  # lags searched within ±50 ms
WINDOW_S = 120.0  # the estimate reads at most this much of the log
HIGH_PASS_S = 1.0  # the velocities less their centred 1 s mean: drift and bias out, the gait's sway in
SMOOTH_S = 0.03  # both smoothed twice over 30 ms (a 60 ms triangle): TF at 100 Hz, encoder steps, noise
MIN_CORRELATION = 0.5  # below it the two velocities do not describe one motion: no estimate
APPLY_ABOVE_S = 0.002  # a lag under 2 ms is within the estimate's own error (~1 ms on the bench): left
MIN_WINDOW_S = 2.0  # fewer seconds of single support than this: no estimate
CHUNK_S = 2.0  # the lag is the median of the estimates of 2 s chunks: a slide fools one or two of them
MIN_CHUNK_S = 0.5  # a chunk counts with this much single support in it
AGREE = 1.5  # the chunks' estimates may spread over 1.5 times the lag, no more, for it to be applied
MIN_CHUNKS = 3  # and at least this many must give one (two chunks of a log that slides agreed on -7 ms)
SINGLE_SHARE = 0.95  # single support: one foot carries this share of the force on both
SUPPORT_MARGIN_S = 0.05  # rows this close to a change of support are left out
SLIDE_SPEED = 0.1  # m/s: the two sides this far apart is a stance foot sliding (sensors part by 3 cm/s)
# or this many times the median parting of the log's single-support rows, if less: the bench's clean
# walk parts by at most 2.4 times its median (0.4 cm/s), patch_one's slow stance slides by up to 10
# times its (0.6 cm/s); 0.1 m/s left those in, and the slip walks read 0.4-0.9 ms short
SLIDE_PARTS = 4.0
# and the rows this close to them, as near a change of support: a slide's start and end, its rates
# already large, and the band's reach (two 30 ms boxes); 0.1 s lost whole chunks once the level was the log's
SLIDE_MARGIN_S = 0.05


@dataclass(frozen=True)
class Lag:
    """lag_s: the TF stamps' lag behind the IMU's, s (positive: TF stamped earlier than the IMU for the
    same instant), NaN when it could not be estimated; correlation: the peak's (normalised); applied:
    the kinematics were shifted by it."""

    lag_s: float
    correlation: float
    applied: bool

    def report(self) -> dict[str, float | bool] | None:
        """What the summary's "tf_lag" holds (None: the log could not tell)."""
        if not np.isfinite(self.lag_s):
            return None
        return {"estimate_ms": self.lag_s * 1e3, "correlation": self.correlation, "applied": self.applied}

    def note(self) -> str | None:
        """The warning the analysis reports, or None when there is nothing to say."""
        if not np.isfinite(self.lag_s):
            return None
        if not self.applied and abs(self.lag_s) >= APPLY_ABOVE_S:
            return (f"TF stamps maybe {self.lag_s * 1e3:.1f} ms off the IMU's, but the parts of the log "
                    "disagree: kinematics left on their own stamps")  # fmt: skip
        if self.applied:
            side = "behind" if self.lag_s > 0 else "ahead of"
            return (f"TF stamps {abs(self.lag_s) * 1e3:.1f} ms {side} the IMU's (estimated from their "
                    f"motion, correlation {self.correlation:.2f}): kinematics shifted by it")  # fmt: skip
        return None


def _box(x: F64, rows: int) -> F64:
    """Centred moving mean over `rows` rows (odd), per column; the ends over what is there."""
    if rows <= 1:
        return x
    c = np.cumsum(np.vstack([np.zeros((1, x.shape[1])), x]), axis=0)
    n, h = len(x), rows // 2
    out: F64 = np.empty(x.shape)
    inner = max(n - 2 * h, 0)  # rows with the whole window: shifted slices, no gathers (the same values)
    np.subtract(c[2 * h + 1 : 2 * h + 1 + inner], c[:inner], out=out[h : h + inner])
    out[h : h + inner] /= 2 * h + 1
    ends = np.r_[0 : min(h, n), h + inner : n] if inner else np.arange(n)
    hi, lo = np.minimum(ends + h + 1, n), np.maximum(ends - h, 0)
    out[ends] = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return out


def _band(v: F64, T: float) -> F64:
    """High-passed over HIGH_PASS_S, smoothed twice over SMOOTH_S. Twice: the gyro's noise that ω × r
    brings to the IMU's side, differentiated in the compared rates, leaks through one box's side lobes,
    and noise on the shifted side moves the normalised correlation's peak (the bench's clean walk with
    its gyro's noise ×5 read -2.5 ms through one 20 ms box, -0.05 ms through two of 30 ms)."""
    hp = v - _box(v, round(HIGH_PASS_S / T) | 1)
    rows = round(SMOOTH_S / T) | 1
    return _box(_box(hp, rows), rows)


def velocities(
    acc: F64, quat: F64, gyro: F64 | None, kin: Kinematics, load: tuple[F64, F64], T: float
) -> tuple[F64, F64, F64]:
    """(the IMU's side, the TF's side, the rows' weights: 1 in single support away from its ends) over
    the rows given, horizontal, world, band-passed alike: the IMU's velocity from its acceleration plus
    the stance foot's R(ω × r), and −R ṙ (the module's docstring). acc (N, 3): specific force, IMU
    frame; quat (N, 4) IMU to world; gyro (N, 3) or None (no ω × r: a still base only); load: |F| per
    foot (N,)."""
    spins = [] if gyro is None else [cross(gyro, r) for r in (kin.left, kin.right)]
    a_w, *turned = _horizontal(quat, acc, kin.left_rate, kin.right_rate, *spins)
    rates, spins = turned[:2], turned[2:]
    # the velocity at each row, trapezoids: a plain running sum reads it half a row later
    v_imu = np.cumsum(a_w, axis=0) * T - 0.5 * T * a_w
    total = load[0] + load[1]
    w = [np.divide(f, total, out=np.zeros_like(f), where=total > 0) for f in load]
    odo = np.zeros((len(acc), 2))
    # axis by axis: wi[:, None] times the (N, 2) rows runs numpy's loop 2 entries at a time
    for i, wi in enumerate(w):
        for k in range(2):
            odo[:, k] -= wi * rates[i][:, k]
            if spins:
                v_imu[:, k] += wi * spins[i][:, k]
    # single support on a loaded foot (most of the standing load), away from a change of support
    loaded = total > 0.5 * np.median(total[total > 0]) if np.any(total > 0) else np.zeros(len(acc), bool)
    single = (loaded & (np.maximum(w[0], w[1]) > SINGLE_SHARE)).astype(float)
    margin = round(SUPPORT_MARGIN_S / T)
    kept = _box(single[:, None], 2 * margin + 1)[:, 0] > 1 - 1e-9
    return _band(v_imu, T), _band(odo, T), kept.astype(float)


def _horizontal(q: F64, *vectors: F64) -> list[F64]:
    """R(q) v (N, 2) of each of `vectors` (N, 3), its world x and y only (all the estimate reads): R(q) of
    each row made once for them all, each component's three terms summed as `rotate` sums them (the
    same bits), the z component not made and the vectors not copied."""
    n = len(q)
    out = [np.empty((n, 2)) for _ in vectors]
    for start in range(0, n, BLOCK):
        rows = slice(start, start + BLOCK)
        m = matrices(q[rows])
        for v, o in zip(vectors, out, strict=True):
            vx, vy, vz = v[rows, 0], v[rows, 1], v[rows, 2]
            for k in range(2):
                row = m[3 * k] * vx
                row += m[3 * k + 1] * vy
                row += m[3 * k + 2] * vz
                o[rows, k] = row
    return out


def cross_lag(a: F64, b: F64, weight: F64, max_rows: int) -> tuple[float, float]:
    """(rows, peak correlation): the shift k at which a(t + k) best matches b(t), weighted rows, with
    a parabola through the peak and its neighbours. a, b (N, d); weight (N,).

    Each shift's three weighted sums, over the rows t where both a(t + k) and b(t) exist, are
    correlations of the whole columns (a zero-padded by max_rows each side, so rows past its ends add
    nothing): one compiled pass per column and sum instead of a Python loop over 2·max_rows + 1 shifts.
    The same sums as shift by shift, added in another order (to rounding)."""
    n, m = len(a), max_rows
    pad = np.zeros(m)
    xy, xx, yy = (np.zeros(2 * m + 1) for _ in range(3))
    inside = np.concatenate([pad, np.ones(n), pad])  # which padded rows are a's
    for d in range(a.shape[1]):
        x, y = np.concatenate([pad, a[:, d], pad]), b[:, d]
        xy += np.correlate(x, weight * y, "valid")
        xx += np.correlate(x * x, weight, "valid")
        yy += np.correlate(inside, weight * y * y, "valid")
    den = np.sqrt(xx * yy)
    overlap = n - np.abs(np.arange(-m, m + 1))  # rows a shift compares
    best = np.full(2 * m + 1, np.nan)
    ok = (overlap >= 2) & (den > 0)
    best[ok] = xy[ok] / den[ok]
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


def estimate_lag(
    stamps: I64, segments: tuple[tuple[int, int], ...], acc: F64, quat: F64, gyro: F64 | None,
    kin: Kinematics, load: tuple[F64, F64],
) -> Lag:  # fmt: skip
    """The TF's lag behind the IMU from the first WINDOW_S of the longest segment."""
    if len(stamps) < 3:
        return Lag(float("nan"), float("nan"), False)
    T = float(np.median(np.diff(stamps))) / 1e9
    a, b = max(segments or ((0, len(stamps)),), key=lambda s: s[1] - s[0])
    b = min(b, a + int(WINDOW_S / T))
    if (b - a) * T < MIN_WINDOW_S:
        return Lag(float("nan"), float("nan"), False)
    part = replace(kin, left=kin.left[a:b], right=kin.right[a:b], left_rate=kin.left_rate[a:b],
                   right_rate=kin.right_rate[a:b])  # fmt: skip
    part, unseen = _holes_filled(part)
    q = normalized(quat[a:b])
    v_imu, v_odo, w = velocities(acc[a:b], q, None if gyro is None else gyro[a:b], part,
                                 (load[0][a:b], load[1][a:b]), T)  # fmt: skip
    edge = round(HIGH_PASS_S / T)  # the high-pass's ends are biased
    w[:edge], w[-edge:] = 0.0, 0.0
    if unseen is not None:  # and so are the rows its window reaches from a hole in the TF
        w[_box(unseen[:, None].astype(float), 2 * edge + 1)[:, 0] > 0] = 0.0
    if w.sum() * T < MIN_WINDOW_S:
        return Lag(float("nan"), float("nan"), False)
    rate_imu, rate_odo = np.gradient(v_imu, axis=0), np.gradient(v_odo, axis=0)
    m = round(MAX_LAG_S / T)
    chunks = _chunk_lags(rate_imu, rate_odo, w, m, T)
    found = [c for c in chunks.values() if c is not None]
    if not found:
        return Lag(float("nan"), float("nan"), False)
    # a stance foot sliding is no leg odometry: where the two sides part by SLIDE_PARTS times their
    # median parting (at most SLIDE_SPEED) at the lag found, those rows (and SLIDE_MARGIN_S about them)
    # are left out and the chunks estimated again
    first = float(np.median([r for r, _ in found]))
    gap = shifted(v_imu, -first) - v_odo
    parting = np.sqrt(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1])  # np.linalg.norm's bits
    apart = parting > min(SLIDE_SPEED, SLIDE_PARTS * float(np.median(parting[w > 0])))
    if np.any(apart & (w > 0)):
        near = _box(apart[:, None].astype(float), 2 * round(SLIDE_MARGIN_S / T) + 1)[:, 0] > 0
        # only the chunks that lose rows are estimated again: the others' weights are as they were
        size = round(CHUNK_S / T)
        lost = near & (w > 0)
        changed = [c0 for c0 in chunks if lost[c0 : c0 + size].any()]
        chunks.update(_chunk_lags(rate_imu, rate_odo, np.where(near, 0.0, w), m, T, changed))
        found = [c for c in chunks.values() if c is not None]
    if not found:
        return Lag(float("nan"), float("nan"), False)
    each = np.array([r for r, _ in found])
    lag = float(np.median(each)) * T
    peak = float(np.median([p for _, p in found]))
    # the chunks must agree: one sign, spread within AGREE of the lag (coarse encoders' backlash moves
    # each chunk's estimate by several ms either way; a clock offset moves them all alike)
    agree = bool(
        len(each) >= MIN_CHUNKS
        and np.all(np.sign(each) == np.sign(lag))
        and np.ptp(each) * T <= AGREE * abs(lag)
    )
    return Lag(lag, peak, bool(abs(lag) >= APPLY_ABOVE_S) and agree)


def _holes_filled(kin: Kinematics) -> tuple[Kinematics, Bool | None]:
    """kin with its rows without kinematics (NaN: a hole in the TF, align/kinematics.find_holes) zero,
    and those rows (None: none): the running sums of the band-pass would carry a NaN to every row."""
    arrays = (kin.left, kin.right, kin.left_rate, kin.right_rate)
    if all(all_finite(x) for x in arrays):  # the usual log: one pass each
        return kin, None
    unseen = np.zeros(len(kin.left), dtype=bool)
    for x in arrays:
        unseen |= ~np.isfinite(x).all(axis=1)
    if not unseen.any():
        return kin, None
    left, right, left_rate, right_rate = (np.where(unseen[:, None], 0.0, x) for x in arrays)
    return replace(kin, left=left, right=right, left_rate=left_rate, right_rate=right_rate), unseen


def _chunk_lags(
    rate_imu: F64, rate_odo: F64, w: F64, m: int, T: float, starts: list[int] | None = None
) -> dict[int, tuple[float, float] | None]:
    """Per CHUNK_S chunk (its first row; those of `starts` only, if given) its (rows, peak), or None
    when it has less than MIN_CHUNK_S of weighted rows or its peak is under MIN_CORRELATION; the
    chunk's rows weighted, the m rows either side only shifted into."""
    size = round(CHUNK_S / T)
    found: dict[int, tuple[float, float] | None] = {}
    for c0 in range(0, len(w), size) if starts is None else starts:
        c1 = min(c0 + size, len(w))
        found[c0] = None
        if w[c0:c1].sum() * T < MIN_CHUNK_S:
            continue
        lo, hi = max(c0 - m, 0), min(c1 + m, len(w))
        weight = np.zeros(hi - lo)
        weight[c0 - lo : c1 - lo] = w[c0:c1]
        rows, peak = cross_lag(rate_imu[lo:hi], rate_odo[lo:hi], weight, m)
        if np.isfinite(rows) and peak >= MIN_CORRELATION:
            found[c0] = (rows, peak)
    return found


def shifted(x: F64, rows: float) -> F64:
    """x (N, d) delayed by `rows` (fractional): out[t] = x[t − rows], linear between rows, the ends held."""
    n = len(x)
    src = np.clip(np.arange(n) - rows, 0, n - 1)
    i0 = np.floor(src).astype(np.int64)
    i1 = np.minimum(i0 + 1, n - 1)
    out: F64 = np.empty(x.shape)
    _blend(x, i0, i1, src - i0, out)
    return out


def _blend(x: F64, i0: np.ndarray, i1: np.ndarray, f: F64, out: F64) -> None:
    """out[:, k] <- x[i0, k] (1 − f) + x[i1, k] f for each column k: the (N, d) rows' products and sum
    (the same bits), column by column (f as an (N, 1) broadcast runs numpy's loop d entries at a time)."""
    g = 1 - f
    for k in range(x.shape[1]):
        part = x[i0, k] * g
        part += x[i1, k] * f
        out[:, k] = part


def shift_in_place(x: F64, rows: float, block: int = 65536) -> None:
    """x <- `shifted(x, rows)`, in blocks of rows, with no copy of x: a block's rows are computed from
    rows not yet overwritten (a delay reads earlier rows, so the blocks go from the end; an advance
    from the start) and only then written. The same values as `shifted`, row by row."""
    n = len(x)
    starts = list(range(0, n, block))
    for start in reversed(starts) if rows > 0 else starts:
        stop = min(start + block, n)
        src = np.clip(np.arange(start, stop) - rows, 0, n - 1)
        i0 = np.floor(src).astype(np.int64)
        i1 = np.minimum(i0 + 1, n - 1)
        _blend(x, i0, i1, src - i0, x[start:stop])  # a column's rows gathered before it is written


def undo_lag(kin: Kinematics, lag: Lag, T: float, in_place: bool = False) -> Kinematics:
    """The kinematics on the IMU's clock: each row from lag_s earlier in the TF's rows. in_place: the
    arrays of `kin` are shifted themselves (their owner lets the unshifted ones go: on an hour's log
    the copies would be 0.35 GB more, beside their temporaries)."""
    if not lag.applied:
        return kin
    k = lag.lag_s / T
    if in_place:
        for x in (kin.left, kin.right, kin.left_rate, kin.right_rate):
            shift_in_place(x, k)
        return kin
    return replace(kin, left=shifted(kin.left, k), right=shifted(kin.right, k),
                   left_rate=shifted(kin.left_rate, k), right_rate=shifted(kin.right_rate, k))  # fmt: skip
