"""Resampling a RawLog onto the grid: one stamp every period_ns, on multiples of period_ns.

Per channel: pick header or log stamps, sort, drop duplicate stamps and non-finite samples, then
interpolate linearly (quaternions: normalized linear interpolation, signs made continuous first).
Grid rows farther than max_gap from real samples of any required channel are dropped; the rows that
remain form contiguous segments. Everything is vectorized (searchsorted + one weighted blend).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from vsfs_cli.align.feet import Foot, log_tree, world_feet
from vsfs_cli.align.sensor_height import tf_sensor_heights
from vsfs_cli.align.tftree import TfTree
from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.finite import all_finite
from vsfs_cli.model.params import ChannelParams, TimeSource
from vsfs_cli.model.roles import GYRO_FIELDS, OPTIONAL_FIELDS, POSE_FIELDS, REQUIRED_FIELDS, SIGNAL_ROLES
from vsfs_cli.model.signals import F64, GRID_PERIOD_NS, I64, Bool, Channel, RawLog, Signals

if TYPE_CHECKING:
    from collections.abc import Callable

    from vsfs_cli.align.kinematics import Holes, Kinematics

MIN_ROWS = 10  # fewer rows than this (a segment or the whole log) cannot be analysed
OFFSET_WARN_NS = 50_000_000  # start/end or header-vs-log differences above this get a warning
ALIGN_ROLES = SIGNAL_ROLES
_REQUIRED = {**REQUIRED_FIELDS, "left_pose": POSE_FIELDS, "right_pose": POSE_FIELDS}
_OPTIONAL = OPTIONAL_FIELDS
_GYRO = GYRO_FIELDS  # the IMU's angular velocity, rad/s: optional, for the fused detector
_ABSURD_GYRO = 1e3  # rad/s
_NO_STAMPS = np.zeros(0, dtype=np.int64)
# Magnitudes no sensor of a walking robot reports (a 100-tonne foot force, 10 000 g, a ZMP 100 km away):
# such samples are glitches, bit flips or unit mix-ups, treated like NaN (missing) with a warning.
# Below these limits values are trusted; a whole channel beyond them leaves no usable samples.
ABSURD: dict[str, float] = {"imu": 1e5, "left": 1e6, "right": 1e6, "zmp": 1e5,
                             "left_pose": 1e5, "right_pose": 1e5}  # fmt: skip
_ABSURD_OPTIONAL: dict[str, float] = {"imu": 1e3, "left": 1e6, "right": 1e6}  # quaternion, torques


@dataclass(frozen=True)
class _Series:
    """One channel's samples, sorted, unique, finite: t (n,), v (n, k)."""

    t: I64
    v: F64


@dataclass(frozen=True)
class _Cleaned:
    role: str
    topic: str
    required: _Series
    optional: _Series | None  # None: the channel has no such fields, or none finite
    warnings: tuple[str, ...]
    gyro: _Series | None = None  # the IMU's angular velocity, when asked for and valid


def _ms(ns: float) -> str:
    return f"{ns / 1e6:.0f} ms"


def _absurd(v: F64, limit: float) -> Bool:
    """Rows of v with a finite value beyond ±limit."""
    if len(v) and -limit <= v.min() and v.max() <= limit:  # the usual log: two passes, no temporaries
        return np.zeros(len(v), dtype=bool)  # (a NaN fails the comparisons and takes the full check)
    with np.errstate(invalid="ignore"):
        rows: Bool = np.asarray((np.isfinite(v) & (np.abs(v) > limit)).any(axis=1))
    return rows


def _series(t: I64, v: F64) -> tuple[_Series, int, int]:
    """Finite rows of (t, v), sorted by t (stable), first sample of each stamp kept.
    Returns the series, the number of non-finite rows, the number of duplicates dropped."""
    # the usual log: all finite and strictly increasing: nothing to drop or sort, no copies
    if all_finite(v) and (len(t) < 2 or bool((t[1:] > t[:-1]).all())):
        return _Series(t, v), 0, 0
    finite = np.isfinite(v).all(axis=1)
    t, v = t[finite], v[finite]
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    first = np.ones(len(t), dtype=bool)
    first[1:] = t[1:] != t[:-1]
    return _Series(t[first], v[first]), int((~finite).sum()), int((~first).sum())


def _columns(ch: Channel, names: tuple[str, ...]) -> F64:
    """The fields as an (n, k) array whose columns are contiguous (Fortran order): np.interp reads
    each column without copying it first, and stacking rows is faster than interleaving them."""
    cols: F64 = np.stack([np.asarray(ch.fields[f], dtype=np.float64) for f in names]).T
    return cols


# A channel's stamps that step back onto a span holding RESTAMPED times as many samples as its rate
# gives were stamped twice: its clock was reset or stepped back, and sorting would interleave two
# stretches of the walk. Messages merely stored out of order fill the span at the usual rate.
STEP_BACK_PERIODS = 10  # a step back of more than this many median periods is looked at
RESTAMPED = 1.5


def _refuse_clock_step(label: str, t: I64, time_source: TimeSource) -> None:
    """InputError, saying what to do, when the channel's clock steps back over samples it already
    stamped; nothing for messages only out of order (sorted by the caller)."""
    d = np.diff(t)
    ahead = d[d > 0]
    if not len(ahead):
        return
    period = float(np.median(ahead))
    for k in np.flatnonzero(d < -STEP_BACK_PERIODS * period):
        lo, hi = int(t[k + 1]), int(t[k])
        inside = int(np.count_nonzero((t >= lo) & (t <= hi)))
        if inside > RESTAMPED * ((hi - lo) / period + 1):
            fix = ("analyse it with --time-source log (the recorder's clock)" if time_source == "header"
                   else "analyse the parts before and after it with --start / --end")  # fmt: skip
            back = (hi + period - lo) / 1e9  # the next stamp expected minus the one it got
            raise InputError(
                f"{label}: its {time_source} time steps back {back:.3f} s after sample {k + 1} of {len(t)},"
                f" onto times it had already stamped (a clock reset or step): its samples cannot be put"
                f" in order; {fix}"
            )


def _clean(role: str, ch: Channel, time_source: TimeSource, gyro: bool = False) -> _Cleaned:
    t = np.asarray(ch.header_ns if time_source == "header" else ch.log_ns, dtype=np.int64)
    missing = [f for f in _REQUIRED[role] if f not in ch.fields]
    if missing:
        raise InputError(f"{ch.topic} ({role}): no field(s) {', '.join(missing)}")
    label = f"{role} ({ch.topic})"
    warnings = []
    backwards = int((np.diff(t) < 0).sum())
    if backwards:
        _refuse_clock_step(label, t, time_source)
        warnings.append(f"{label}: {backwards} samples out of order ({time_source} time), sorted")
    values = _columns(ch, _REQUIRED[role])
    if len(values) != len(t):
        raise InputError(f"{label}: {len(t)} stamps but {len(values)} samples; the reader is inconsistent")
    limit = ABSURD.get(role, 1e5)  # a role added later: positions-like
    absurd = _absurd(values, limit)
    if absurd.any():
        worst = float(np.max(np.abs(values[absurd][np.isfinite(values[absurd])])))
        first = int(np.flatnonzero(absurd)[0])
        warnings.append(
            f"{label}: {int(absurd.sum())} samples with |value| above {limit:g} (up to {worst:.3g}, "
            f"first at {t[first] / 1e9:.3f} s) treated as missing: a sensor glitch or wrong units?"
        )
        values = np.where(absurd[:, None], np.nan, values)
    req, nonfinite, dups = _series(t, values)
    nonfinite -= int(absurd.sum())
    if dups:
        warnings.append(f"{label}: {dups} duplicate {time_source} stamps, the later samples dropped")
    if nonfinite:
        warnings.append(f"{label}: {nonfinite} samples with NaN/inf treated as missing")
    opt = None
    names = _OPTIONAL.get(role, ())
    if names and all(f in ch.fields for f in names):
        extra = _columns(ch, names)
        absurd = _absurd(extra, _ABSURD_OPTIONAL.get(role, 1e6))
        if absurd.any():
            extra = np.where(absurd[:, None], np.nan, extra)
        opt, bad, _ = _series(t, extra)
        what = "orientation" if role == "imu" else "torque"
        if len(opt.t) == 0:
            opt = None
            warnings.append(f"{label}: no valid {what} in any sample, ignored")
        elif bad:
            warnings.append(f"{label}: {bad} samples without valid {what}, interpolated from neighbours")
    rates = _gyro(ch, t, warnings) if gyro and role == "imu" else None
    return _Cleaned(role, ch.topic, req, opt, tuple(warnings), rates)


def _gyro(ch: Channel, t: I64, warnings: list[str]) -> _Series | None:
    """The IMU's angular velocity, sorted, unique, finite; None (with a warning) if it has none valid."""
    if not all(f in ch.fields for f in _GYRO):
        return None
    v = _columns(ch, _GYRO)
    absurd = _absurd(v, _ABSURD_GYRO)
    if absurd.any():  # else no copy: 86 MB on an hour's log while its raw fields are still alive
        v = np.where(absurd[:, None], np.nan, v)
    gyro, _, _ = _series(t, v)
    if len(gyro.t) >= 2:
        return gyro
    warnings.append(f"imu ({ch.topic}): no valid angular velocity, ignored")
    return None


def _since(t: I64, t0: np.int64) -> F64:
    """t - t0 as float64: subtracted in int64 (exact), cast on the way out (no int64 temporary)."""
    out: F64 = np.subtract(t, t0, out=np.empty(len(t)), casting="unsafe")
    return out


def _interp(s: _Series, grid: I64) -> F64:
    """Linear interpolation of every column of s onto grid; held constant beyond the ends. (N, k)

    np.interp per column (one C pass each; gathering whole rows was 5x slower), on times relative to
    the first sample so that float64 holds them exactly (to 2^53 ns, 104 days)."""
    t0 = s.t[0]
    x, xp = _since(grid, t0), _since(s.t, t0)
    out = np.empty((len(grid), s.v.shape[1]))
    for k in range(s.v.shape[1]):
        out[:, k] = np.interp(x, xp, s.v[:, k])
    return out


def _covered(s: _Series, grid: I64, max_gap_ns: int) -> Bool:
    """Grid stamps (sorted) on a sample or between two samples at most max_gap_ns apart.

    Found from the other side: all stamps within the samples' span, except those strictly inside a
    longer gap (few, so no per-stamp search)."""
    t = s.t
    covered: Bool = (grid >= t[0]) & (grid <= t[-1])
    gaps = np.flatnonzero(np.diff(t) > max_gap_ns)
    if not len(gaps):
        return covered
    starts = np.searchsorted(grid, t[gaps], side="right")  # first stamp after the gap's first sample
    stops = np.searchsorted(grid, t[gaps + 1], side="left")  # first stamp on or after its last one
    inside = np.zeros(len(grid) + 1, dtype=np.int64)
    np.add.at(inside, starts, 1)
    np.add.at(inside, stops, -1)
    covered &= np.cumsum(inside[:-1]) == 0
    return covered


def _slerp_ready(q: F64) -> F64:
    """Unit quaternions with signs flipped so that neighbours have a non-negative dot product."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate(([1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))))
    return q * flips[:, None]


def _interp_quat(s: _Series, grid: I64) -> F64:
    """Normalized linear interpolation (nlerp) of quaternions w, x, y, z onto grid. (N, 4)"""
    q = _interp(_Series(s.t, _slerp_ready(s.v)), grid)
    unit: F64 = q / np.linalg.norm(q, axis=1, keepdims=True)
    return unit


def _segments(rows: I64, min_rows: int) -> tuple[Bool, tuple[tuple[int, int], ...]]:
    """Contiguous runs of grid indices; runs shorter than min_rows are dropped.
    Returns the mask of rows kept and the [start, stop) ranges in the kept rows."""
    breaks = np.flatnonzero(np.diff(rows) > 1) + 1
    starts = np.concatenate(([0], breaks))
    stops = np.concatenate((breaks, [len(rows)]))
    long_enough = (stops - starts) >= min_rows
    keep = np.repeat(long_enough, stops - starts)
    lengths = (stops - starts)[long_enough]
    ends = np.cumsum(lengths)
    return keep, tuple((int(e - n), int(e)) for e, n in zip(ends, lengths, strict=True))


def _clock_warnings(raw: RawLog, cleaned: list[_Cleaned], sources: dict[str, TimeSource]) -> list[str]:
    out = []
    starts = {c.role: int(c.required.t[0]) for c in cleaned}
    ends = {c.role: int(c.required.t[-1]) for c in cleaned}
    for what, stamps, pick in (("start", starts, max), ("end", ends, min)):
        spread = max(stamps.values()) - min(stamps.values())
        if spread > OFFSET_WARN_NS:
            worst = pick(stamps, key=lambda r: stamps[r])
            out.append(
                f"channel {what} times differ by up to {_ms(spread)} ({worst} {what}s "
                f"{'last' if what == 'start' else 'first'}): a clock offset or a late sensor; "
                "the grid covers only the span all channels share"
            )
    lag = _lags(raw, set(starts))
    used = ", ".join(sorted(set(sources.values())))
    if lag and max(lag.values()) - min(lag.values()) > OFFSET_WARN_NS:
        listed = ", ".join(f"{r} {_ms(v)}" for r, v in lag.items())
        out.append(f"log time minus header stamp differs between channels ({listed}): "
                   f"the sensors' clocks disagree; {_clock_fix(raw, lag, sources)}")  # fmt: skip
    elif lag and max(abs(v) for v in lag.values()) > OFFSET_WARN_NS:
        listed = ", ".join(f"{r} {_ms(v)}" for r, v in lag.items())
        out.append(f"header stamps and log time disagree consistently ({listed}): "
                   "the robot's and the recorder's clocks differ; output stamps use the "
                   f"{used} time")  # fmt: skip
    return out


def _lags(raw: RawLog, roles: set[str]) -> dict[str, float]:
    """Median log time minus header stamp (ns) of the channels of `roles` that have one; {} when no
    clock warning could come of them."""
    ranges = {}
    for role, ch in raw.channels.items():
        d = ch.log_ns - ch.header_ns
        if role in roles and len(d) and d.any():
            ranges[role] = (int(d.min()), int(d.max()))
    if not ranges:
        return {}
    # each median lies within its channel's range: when all ranges fit in one window of
    # OFFSET_WARN_NS around 0 and each other, neither warning can fire (skips a partition per channel)
    low, high = min(r[0] for r in ranges.values()), max(r[1] for r in ranges.values())
    if high - low <= OFFSET_WARN_NS and max(-low, high) <= OFFSET_WARN_NS:
        return {}
    return {r: float(np.median(raw.channels[r].log_ns - raw.channels[r].header_ns)) for r in ranges}


def _clock_fix(raw: RawLog, lag: dict[str, float], sources: dict[str, TimeSource]) -> str:
    """The fix for disagreeing clocks: the log time for the channels off the others' clock."""
    mid = float(np.median(list(lag.values())))
    odd = [r for r, v in lag.items() if abs(v - mid) > OFFSET_WARN_NS] or list(lag)
    on_header = [r for r in odd if sources.get(r) == "header"]
    if not on_header:
        return f"log time is used for {', '.join(odd)}, as it should be"
    lines = "; ".join(
        f'[channels] {r} = {{ topic = "{raw.channels[r].topic}", time_source = "log" }}' for r in on_header
    )
    return f"use the log time for {', '.join(on_header)}: {lines} (or --time-source log for all)"


def _grid(cleaned: list[_Cleaned], period_ns: int, path: str, time_source: TimeSource) -> I64:
    start = max(int(c.required.t[0]) for c in cleaned)
    end = min(int(c.required.t[-1]) for c in cleaned)
    first = -(-start // period_ns) * period_ns  # first multiple of the period at or after start
    last = (end // period_ns) * period_ns
    n = (last - first) // period_ns + 1 if last >= first else 0
    if n < MIN_ROWS:
        spans = ", ".join(
            f"{c.role} {c.required.t[0] / 1e9:.3f}..{c.required.t[-1] / 1e9:.3f} s" for c in cleaned
        )
        raise InputError(
            f"{path}: the channels share only {max(n, 0)} grid steps of {_ms(period_ns)} ({spans}); "
            f"need at least {MIN_ROWS}: a log too short, or {time_source} stamps on different clocks "
            "(try --time-source log|header)"
        )
    return np.arange(first, last + 1, period_ns, dtype=np.int64)


def _check_grid_args(period_ns: int, max_gap_s: float, time_source: str) -> None:
    if period_ns <= 0 or max_gap_s <= 0:
        raise ConfigError(f"period and max_gap must be positive (got {period_ns} ns, {max_gap_s} s)")
    if time_source not in ("header", "log"):
        raise ConfigError(f"time source {time_source!r}: use header or log")


def _roles_to_align(raw: RawLog, need_zmp: bool) -> list[str]:
    """The roles to resample: the required ones, and the foot poses when the ZMP must be computed.
    InputError naming what is missing."""
    absent = [r for r in ALIGN_ROLES if r not in raw.channels and r != "zmp"]
    if (
        need_zmp
        and raw.transforms is None
        and not ("left_pose" in raw.channels and "right_pose" in raw.channels)
    ):
        absent.append("zmp")
    if absent:
        raise InputError(f"{raw.path}: no {', '.join(absent)} channel to align")
    roles = [r for r in ALIGN_ROLES if r in raw.channels]
    if need_zmp:
        roles += [r for r in ("left_pose", "right_pose") if r in raw.channels]
    return roles


def _cleaned(raw: RawLog, roles: list[str], sources: dict[str, TimeSource], gyro: bool) -> list[_Cleaned]:
    """Each role's channel cleaned; InputError if one has fewer than 2 usable samples. Each channel in
    `raw.channels` loses its fields once cleaned (the cleaned copies replace them; stamps, topic and
    frame stay), so that the caller's samples and the copies are not held together."""
    cleaned = []
    for role in roles:
        ch = raw.channels[role]
        cleaned.append(_clean(role, ch, sources[role], gyro))
        raw.channels[role] = replace(ch, fields={})
        del ch
    for c in cleaned:
        if len(c.required.t) < 2:
            why = "; ".join(c.warnings)
            raise InputError(
                f"{raw.path}: {c.role} ({c.topic}) has {len(c.required.t)} usable samples"
                + (f" ({why})" if why else "")
                + "; a channel needs at least 2 finite samples: check the channel, or analyse a longer span"
                " (--start / --end)"
            )
    return cleaned


def _rows_without_gaps(
    grid: I64, cleaned: list[_Cleaned], max_gap_ns: int, path: str
) -> tuple[I64, tuple[tuple[int, int], ...], list[str]]:
    """The grid stamps every channel covers (no gap longer than max_gap), in segments of at least
    MIN_ROWS rows, and a warning if rows were dropped. InputError if no segment is left."""
    covered = {c.role: _covered(c.required, grid, max_gap_ns) for c in cleaned}
    ok = np.logical_and.reduce(list(covered.values()))
    rows = np.flatnonzero(ok)
    keep, segments = _segments(rows, MIN_ROWS)
    if not segments:
        slow = [f"{c.role} every {_ms(float(np.median(np.diff(c.required.t))))}" for c in cleaned]
        raise InputError(
            f"{path}: no stretch of {MIN_ROWS} rows without a gap longer than max_gap "
            f"{_ms(max_gap_ns)} (median sample intervals: {', '.join(slow)}); raise max_gap in [channels]"
        )
    warnings = []
    dropped = len(grid) - int(keep.sum())
    if dropped:
        gappy = [r for r, m in covered.items() if not m.all()]
        warnings.append(
            f"{dropped} of {len(grid)} grid rows fall in gaps longer than {_ms(max_gap_ns)} "
            f"(in {', '.join(gappy) or 'short segments'}); analysed as {len(segments)} segment(s)"
        )
    return grid[rows[keep]], segments, warnings


def _feet(by_role: dict[str, _Cleaned], stamps: I64, raw: RawLog) -> dict[str, Foot]:
    """Both feet on the grid; each foot's cleaned channels leave `by_role` as they are interpolated."""
    feet = {}
    for leg in ("left", "right"):
        ch, pose = by_role.pop(leg), by_role.pop(f"{leg}_pose", None)
        feet[leg] = Foot(
            force=_interp(ch.required, stamps),
            torque=_interp(ch.optional, stamps) if ch.optional is not None else None,
            frame_id=raw.channels[leg].frame_id,
            position=_interp(pose.required, stamps) if pose is not None else None,
        )
        del ch, pose
    return feet


def to_grid(
    raw: RawLog,
    time_source: TimeSource = "header",
    period_ns: int = GRID_PERIOD_NS,
    max_gap_s: float = 0.02,
    channels: ChannelParams | None = None,
    ft_sensor_height: float = 0.0,
    kinematics: bool = False,
) -> Signals:
    """Resample the channels of `raw` onto multiples of period_ns over the span they all cover.

    `channels` (optional) gives per-channel time sources (overriding `time_source`) and the frames for
    feet.py: wrenches are rotated into the world through TF, and a log without a ZMP channel gets the
    ZMP computed from the foot wrenches and foot positions (pose topics or TF).
    kinematics: also the IMU's angular velocity and the feet's contact points in the IMU frame from
    the encoders' TF (kinematics.py), for the fused detector; absent (None) when the log has none.
    Without: the angular velocity and the IMU's lever arm still, when TF fixes the IMU off the base
    (the core then gives the paper's filter the base's acceleration).
    Signals.warnings holds raw.warnings first, then what alignment found. InputError if a required
    channel is missing or empty, or fewer than MIN_ROWS rows remain.
    """
    _check_grid_args(period_ns, max_gap_s, time_source)
    chans = channels or ChannelParams(time_source=time_source)
    need_zmp = "zmp" not in raw.channels
    roles = _roles_to_align(raw, need_zmp)
    sources = {role: chans.time_source_of(role) if channels else time_source for role in roles}
    # `raw` is taken apart as alignment goes, in a RawLog and a channel dict of its own (the caller's
    # is left as it was): each channel's fields go once cleaned, the TF table once the tree has its
    # edges. When the caller has handed `raw` over (engine.compute_raw does), the 1-hour robot log's
    # 1.8 GB of samples are freed while aligning, not after.
    raw = replace(raw, channels=dict(raw.channels))
    # the tree first: it keeps of the TF table only its edges' poses and one copy of each clock's
    # stamps, so the rest (parents, children, the other time source, most stamps: 0.3 GB on the 1-hour
    # robot log) is gone before the channels are cleaned beside their raw samples
    tree = log_tree(raw, chans)
    raw = replace(raw, transforms=None)
    # the gyro also for the paper's detector when TF may fix the IMU off the base (its lever arm)
    cleaned = _cleaned(raw, roles, sources, gyro=kinematics or tree is not None)
    warnings = [*raw.warnings, *(w for c in cleaned for w in c.warnings)]
    warnings += _clock_warnings(raw, cleaned, sources)

    # past the clock checks a channel is its topic and frame: its stamps go too (those of the time
    # source in use stay, in the cleaned series, until interpolated)
    raw.channels.update(
        {r: replace(ch, header_ns=_NO_STAMPS, log_ns=_NO_STAMPS) for r, ch in raw.channels.items()}
    )
    grid = _grid(cleaned, period_ns, raw.path, time_source)
    stamps, segments, gap_warnings = _rows_without_gaps(grid, cleaned, round(max_gap_s * 1e9), raw.path)
    warnings += gap_warnings
    del grid

    # each channel's cleaned copy is dropped as soon as it is interpolated: on the 1-hour log the
    # copies of the channels done first (~0.4 GB) would otherwise still be held at align's peak
    by_role = {c.role: c for c in cleaned}
    del cleaned
    feet = _feet(by_role, stamps, raw)
    imu = by_role.pop("imu")
    imu_acc = _interp(imu.required, stamps)
    imu_quat = _interp_quat(imu.optional, stamps) if imu.optional is not None else None
    extra: dict[str, object] = {}
    lever = None if kinematics else _paper_lever(raw, chans, tree, stamps, feet)
    if (kinematics or lever is not None) and imu.gyro is not None:
        extra["imu_gyro"] = _interp(imu.gyro, stamps)
        if lever is not None:
            extra["imu_lever"] = lever
    del imu
    kin_warnings: list[str] = []
    if kinematics:  # before the wrenches are turned into the world: it needs them as measured
        extra_kin, kin_warnings = _kinematics(raw, chans, tree, stamps, ft_sensor_height, feet, imu_quat)
        extra.update(extra_kin)
        del extra_kin  # `extra` holds them: _without_tf_lag lets them go before its second pass
        imu_frame = raw.channels["imu"].frame_id
        redo = _kinematics_on(tree, chans, imu_frame, stamps, ft_sensor_height, feet, imu_quat)
        extra, lag_warnings = _without_tf_lag(extra, stamps, segments, imu_acc, imu_quat, feet, redo)
        kin_warnings += lag_warnings
        del redo
    world = world_feet(stamps, feet, raw.path, chans, ft_sensor_height, need_zmp, tree)
    # the frame ft_sensor_height is measured from, as feet.py takes it
    sensors = {leg: getattr(chans, f"{leg}_frame") or foot.frame_id for leg, foot in feet.items()}
    heights = tf_sensor_heights(tree, stamps, sensors)
    # the paper's path (asked for, or the fused detector's without a base -> foot chain): its TF holes,
    # interpolated across
    if tree is not None and "left_in_imu" not in extra:
        paper_gaps = _interpolated_holes(tree, world.looked_up, stamps, raw.kinematics_source, need_zmp)
        if paper_gaps is not None:
            extra["kinematic_gaps"], hole_warning = paper_gaps
            kin_warnings.append(hole_warning)
    del feet, tree
    warnings += [*world.warnings, *kin_warnings]
    zmp = world.zmp if world.zmp is not None else _interp(by_role.pop("zmp").required, stamps)
    return Signals(
        stamp_ns=stamps,
        imu_acc=imu_acc,
        imu_quat=imu_quat,
        left_force=world.left.force,
        right_force=world.right.force,
        zmp=zmp,
        segments=segments,
        period_ns=period_ns,
        warnings=tuple(warnings),
        ft_sensor_heights=heights,
        **extra,  # type: ignore[arg-type]
    )


_KIN_KEYS = ("left_in_imu", "right_in_imu", "left_rate_in_imu", "right_rate_in_imu", "kin")
FootPoses = dict[str, tuple[F64, F64]]  # per leg the base -> foot pose on the grid (the first pass's)


def _without_tf_lag(
    extra: dict[str, object], stamps: I64, segments: tuple[tuple[int, int], ...], acc: F64,
    quat: F64 | None, feet: dict[str, Foot],
    redo: Callable[[int, FootPoses | None], Kinematics | None] | None = None,
) -> tuple[dict[str, object], list[str]]:  # fmt: skip
    """The kinematics of `extra` on the IMU's clock: the TF's lag behind it estimated and taken out
    (lag.py); `tf_lag` beside them (what was found).

    A contact point is the foot's pose from TF (the TF's clock) with the centre of pressure from the
    wrench (the F/T sensors', the IMU's clock) on it. Shifting the made points by the lag would move
    the CoP, and the hold that gives a flight's rows the point the foot lands on (kinematics.
    _held_from_load), by the lag too: on the bench's 8 ms walk the touch-downs' speeds were then
    6-7 cm/s off even at the true lag. So, given `redo` (the kinematics made again with each row's TF
    looked up that many ns earlier, the wrenches as they are), the points are made again with the TF
    on the IMU's clock; and on those the lag is estimated once more: the first estimate read the mixed
    clocks (8 ms as 7.15), the second only what is left (+0.4), which is added and shifted out (a CoP
    a fraction of a ms off its clock moves nothing). `extra`'s kinematics are let go of first: the
    second pass's arrays are not held beside them (an hour's are 0.35 GB). Without `redo` the made
    points are shifted (`undo_lag`). `extra`'s foot_poses (the first pass's, if it kept them) are
    handed to `redo`: shifted on the grid, they spare it composing the feet's chains again."""
    from vsfs_cli.align.kinematics import Kinematics
    from vsfs_cli.align.lag import Lag, estimate_lag, undo_lag

    out = dict(extra)
    poses = out.pop("foot_poses", None)
    extra.pop("foot_poses", None)
    kin = out.pop("kin", None)
    if not isinstance(kin, Kinematics) or quat is None:
        return out, []
    gyro = extra.get("imu_gyro")
    gyro = gyro if isinstance(gyro, np.ndarray) else None
    load = (_magnitudes(feet["left"].force), _magnitudes(feet["right"].force))
    lag = estimate_lag(stamps, segments, acc, quat, gyro, kin, load)
    T = float(np.median(np.diff(stamps))) / 1e9
    if not lag.applied or redo is None:
        kin = undo_lag(kin, lag, T, in_place=True)  # align's own arrays
        del poses
    else:
        for key in _KIN_KEYS:
            extra.pop(key, None)
            out.pop(key, None)
        del kin
        again = redo(round(lag.lag_s * 1e9), poses if isinstance(poses, dict) else None)
        del poses
        if again is None:  # the tree that gave the first pass gives this one: not on a real log
            return out, []
        kin = again
        rest = estimate_lag(stamps, segments, acc, quat, gyro, kin, load)
        if np.isfinite(rest.lag_s):
            kin = undo_lag(kin, Lag(rest.lag_s, rest.correlation, True), T, in_place=True)
            lag = Lag(lag.lag_s + rest.lag_s, rest.correlation, True)
    out.update(left_in_imu=kin.left, right_in_imu=kin.right, left_rate_in_imu=kin.left_rate,
               right_rate_in_imu=kin.right_rate, tf_lag=lag.report())  # fmt: skip
    note = lag.note()
    return out, [note] if note else []


def _kinematics_on(
    tree: TfTree | None, chans: ChannelParams, imu_frame: str, stamps: I64, d: float, feet: dict[str, Foot],
    imu_quat: F64 | None,
) -> Callable[[int, FootPoses | None], Kinematics | None]:  # fmt: skip
    """The `redo` of `_without_tf_lag`: the feet's kinematics with each row's TF looked up lag_ns
    before its stamp (a TF stamped lag_ns behind the IMU holds the pose of the IMU's instant there),
    the wrenches on the grid's rows as measured (their own clock, the IMU's); None when there are none.
    Given the first pass's foot poses on an evenly spaced grid, those poses are read lag_ns earlier
    between the grid's rows (kinematics.poses_delayed) instead of composing the feet's chains again (most
    of a pass: 0.3 of 0.4 s on a 5-minute robot log); a grid with gaps (segments) looks them up, as
    the blend would bridge the gap. The poses are taken out of `poses` as they are read."""
    from vsfs_cli.align.kinematics import Wrench, foot_kinematics, poses_delayed

    def redo(lag_ns: int, poses: FootPoses | None = None) -> Kinematics | None:
        if tree is None:
            return None
        wrenches = {leg: Wrench(f.force, f.torque, f.frame_id) for leg, f in feet.items()}
        at = stamps - np.int64(lag_ns)
        given = None
        steps = np.diff(stamps)
        even = len(steps) > 0 and steps.min() == steps.max()
        if poses is not None and set(poses) == {"left", "right"} and even:
            # each leg's first-pass poses let go of as its shifted ones are made (the caller's too)
            rows = lag_ns / float(steps[0])
            given = {leg: poses_delayed(*poses.pop(leg), rows) for leg in ("left", "right")}
        kin, _ = foot_kinematics(tree, at, chans, imu_frame, wrenches, imu_quat, d, keep=False, given=given)
        return kin

    return redo


def _magnitudes(v: F64) -> F64:
    """|v| per row of (N, k) vectors, the bits of np.linalg.norm(v, axis=1) (its squares summed in
    column order), column by column: numpy's reduction along a 3-long axis is a loop per row, 5x
    slower (the lag's loads: 15 ms on a 5-minute grid)."""
    out: F64 = v[:, 0] * v[:, 0]
    for k in range(1, v.shape[1]):
        out += v[:, k] * v[:, k]
    return np.sqrt(out, out=out)


def _paper_lever(
    raw: RawLog, chans: ChannelParams, tree: TfTree | None, stamps: I64, feet: dict[str, Foot]
) -> F64 | None:
    """Without the feet's kinematics (the paper's detector): the IMU's lever arm alone, so that the core
    moves its acceleration to the base as for the fused detector (kinematics.imu_lever)."""
    from vsfs_cli.align.kinematics import imu_lever

    if tree is None:
        return None
    frames = {leg: f.frame_id for leg, f in feet.items()}
    try:
        return imu_lever(tree, chans, raw.channels["imu"].frame_id, frames, stamps)
    except InputError:  # frames configured for kinematics this detector does not read: no lever, as before
        return None


def _kinematics(
    raw: RawLog, chans: ChannelParams, tree: TfTree | None, stamps: I64, d: float, feet: dict[str, Foot],
    imu_quat: F64 | None,
) -> tuple[dict[str, object], list[str]]:  # fmt: skip
    """Signals fields of the fused detector's kinematic inputs: left/right_in_imu, their rates and
    `kinematics`; `feet`: the wrenches on the grid as the sensors gave them."""
    from vsfs_cli.align.kinematics import Wrench, foot_kinematics

    if tree is None:
        return {}, ["kinematic evidence not used: the log has no TF (base -> foot transforms)"]
    wrenches = {leg: Wrench(f.force, f.torque, f.frame_id) for leg, f in feet.items()}
    poses: dict[str, tuple[F64, F64]] = {}
    kin, warnings = foot_kinematics(tree, stamps, chans, raw.channels["imu"].frame_id, wrenches, imu_quat, d,
                                    poses=poses)  # fmt: skip
    if kin is None:
        return {}, warnings
    # `kin` and the feet's poses too: _without_tf_lag takes them out again
    out: dict[str, object] = dict(
        left_in_imu=kin.left, right_in_imu=kin.right, left_rate_in_imu=kin.left_rate,
        right_rate_in_imu=kin.right_rate, kinematics=kin.frames, imu_lever=kin.lever, kin=kin,
        foot_poses=poses,
    )  # fmt: skip
    if kin.holes is not None:
        gaps = _gaps_report(kin.holes, stamps, _kinematics_topic(raw.kinematics_source))
        out["kinematic_gaps"] = gaps
        warnings.append(_gaps_warning(gaps))
    return out, warnings


def _interpolated_holes(
    tree: TfTree, frames: tuple[str, ...], stamps: I64, source: str, zmp: bool
) -> tuple[dict[str, float | int | str], str] | None:  # fmt: skip
    """The paper's detector reads TF only through the feet's world poses and the wrenches' rotations
    (and the ZMP from them, `zmp`: the log has none): across a hole in the edges above those frames
    they are interpolated between its two sides. Nothing is dropped there (the slip table keeps its
    rows, and a standing foot's pose barely changes over a hole), but the summary's `kinematic_gaps`
    and a warning say where: the holes within the TF, found as the fused detector's are
    (kinematics.find_holes), or None. TF starting late or ending early is held, not interpolated:
    feet.py's own warning says so."""
    from vsfs_cli.align.kinematics import find_holes

    edges = dict.fromkeys(c for f in frames if tree.has(f) for c in tree.chain(f)[:-1])
    _, holes = find_holes(tree, edges, stamps, at_ends=False)
    if holes is None:
        return None
    gaps = _gaps_report(holes, stamps, _kinematics_topic(source))
    what = "the feet's world poses, the wrenches' rotations" + (" and the ZMP from them" if zmp else "")
    return gaps, _gaps_warning(gaps, f": {what} are interpolated across it there")


def _kinematics_topic(source: str) -> str:
    """The topic the base -> foot kinematics come from, as the reader named its source ("tf (/tf,
    /tf_static)": /tf; "joint_states+urdf (/joint_states, ...)": /joint_states); "TF" if it did not."""
    _, _, inputs = source.partition(": ")[0].partition(" (")
    return inputs.split(",")[0].removesuffix(")").strip() or "TF"


def _gaps_report(holes: Holes, stamps: I64, topic: str) -> dict[str, float | int | str]:
    """The summary's `kinematic_gaps`: the holes of the kinematics' topic (`kinematics.find_holes`),
    times in s from the grid's first row."""
    t0, step = int(stamps[0]), float(np.median(np.diff(stamps))) if len(stamps) > 1 else 0.0
    lengths = [(b - a + step) / 1e9 for a, b in holes.spans]  # a row stands for its period
    longest = int(np.argmax(lengths))
    return {
        "topic": topic,
        "gaps": len(holes.spans),
        "over_s": round(holes.limit_ns / 1e9, 6),
        "longest_s": lengths[longest],
        "longest_at_s": (holes.spans[longest][0] - t0) / 1e9,
        "without_kinematics_s": holes.rows * step / 1e9,
    }


def _gaps_warning(
    gaps: dict[str, float | int | str],
    there: str = " without kinematics: no contact point there, the slip score the VSFS evidence alone",
) -> str:
    """The warning for a `_gaps_report`: where the holes are, and what they mean `there`."""
    n = int(gaps["gaps"])
    return (
        f"{gaps['topic']} has {n} gap{'s' if n > 1 else ''} over {float(gaps['over_s']) * 1e3:.0f} ms "
        f"(longest {float(gaps['longest_s']):.2f} s at {float(gaps['longest_at_s']):.1f} s), "
        f"{float(gaps['without_kinematics_s']):.1f} s{there}"
    )
