# ruff: noqa: RUF002, RUF003  (the maths is written as maths: σ)
"""Noise floors measured in the log, and the fused detector's thresholds scaled to them.

The defaults (DetectParams: slip_speed 3.5 cm/s, release 2 cm/s, F_thr 15 N) suit sensors like the
bench's. A robot with coarse encoders, backlash or a noisy F/T sensor has a higher floor, and its
noise then crosses those thresholds. Nobody knows that floor beforehand; the log shows it:

- speed: a foot that stands still has a contact-point speed that is all noise. Slips are brief beside
  the stance time of a log, so the median speed over the rows in contact is the still foot's. For a
  2-D velocity noise of σ per axis the speed is Rayleigh, median σ·√(2 ln 2): σ = median / 1.1774.
- force: the F/T sensor's white noise, from the horizontal force's row-to-row differences in contact
  (the ground force changes slowly beside 1 kHz noise): σ = 1.4826 · MAD(ΔF) / √2, robust to the
  touch-downs' jolts.

- position: an encoder's backlash and quantization move the foot seen by up to the play through the
  leg (0.2° at 0.8 m: ~3 mm) wherever a joint's load or motion reverses, and that is no noise a speed
  threshold sees through: the apparent motion is brief and as fast as a creep. A foot that cannot
  slide shows it: by Coulomb, |F_t| ≤ μ·F_n on every row, so a stance's peak traction is at most μ and
  rows loaded at under `creep_share` of it are far below the friction limit (`held_rows`). The
  apparent travel of the contact point over such a held run (the range of its integrated world
  velocity) is all kinematics (`held_ranges`); its median over the log's held runs is the position
  floor, and the largest of them (outliers beyond Tukey's fence left out: a slide the held rule let
  through) the reach of the kinematics, the play itself (`kinematic_reach`): a slide of less net
  displacement than that must show friction opposing it to count (core/fused.py).

Each threshold becomes max(its default, K · σ): on a log as quiet as the bench's nothing changes;
on a noisier one the detector asks the motion to stand out of that log's own noise by as much as it
does of the bench's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vsfs_cli.core.runs import runs
from vsfs_cli.model.finite import all_finite
from vsfs_cli.model.params import DetectParams
from vsfs_cli.model.signals import F64, Bool

RAYLEIGH_MEDIAN = math.sqrt(2 * math.log(2))  # median of a Rayleigh(σ = 1)
K_ON = 7.0  # slip_speed at least K_ON σ_v: a still foot's speed exceeds it for ~5e-11 of its rows
K_RELEASE = 3.5  # the release at least K_RELEASE σ_v (~2 % of a still foot's rows above it)
K_FORCE = 5.0  # F_thr at least K_FORCE σ_F (the bench's 15 N is ~30 σ of its 0.5 N noise)
MIN_ROWS = 200  # fewer rows in contact than this: no floor measured
# the kinematics' reach: the largest apparent travel of a held foot inside Tukey's fence (kinematic_reach;
# the statistics' customary 1.5 IQR, not fitted to any log): 14-bit encoders with 0.2° of backlash
# 3.6-4.2 mm on the bench's walks, the bench's own encoders 0.25-0.7 mm
TUKEY_K = 1.5
MIN_HELD_ROWS = 50  # a held run shorter than this (50 ms) says little of the kinematics' drift
MIN_HELD_RUNS = 5  # fewer held runs than this in the log: no position floor measured


@dataclass(frozen=True)
class NoiseFloors:
    """speed_mps: σ per axis of a still foot's contact-point velocity; force_n: σ of the F/T sensors'
    horizontal force per axis; NaN: not measured."""

    speed_mps: float
    force_n: float


def speed_floor(speed: F64, contact: Bool) -> float:
    """σ (m/s) of the contact-point velocity noise from the speeds (N, 2) in contact (N, 2)."""
    s = speed[contact & np.isfinite(speed)]  # a copy: reordered in place by the median
    return median_in_place(s) / RAYLEIGH_MEDIAN if len(s) >= MIN_ROWS else math.nan


def force_floor(forces: tuple[F64, F64], contact: Bool) -> float:
    """σ (N) of the F/T noise per horizontal axis, from consecutive rows both in contact."""
    # each foot's ΔF_x, ΔF_y on its rows both in contact, interleaved per row as np.diff(f[:, :2])[both]
    # would give them, written straight into one array: the differences only of the rows kept, no
    # (N, 2) difference masked and copied, nor a concatenation of the feet's (~1 M values)
    rows = [np.flatnonzero(contact[1:, j] & contact[:-1, j]) for j in range(len(forces))]
    d = np.empty(2 * sum(len(r) for r in rows))
    at = 0
    for f, r in zip(forces, rows, strict=True):
        part = d[at : at + 2 * len(r)].reshape(-1, 2)
        for axis in (0, 1):
            np.subtract(f[r + 1, axis], f[r, axis], out=part[:, axis])
        at += 2 * len(r)
    if not all_finite(d):  # a NaN or infinity among them (else no copy needed)
        d = d[np.isfinite(d)]
    if len(d) < MIN_ROWS:
        return math.nan
    centre = median_in_place(d)  # d is this function's own copy: no further copies of its ~1 M values
    np.subtract(d, centre, out=d)
    mad = median_in_place(np.abs(d, out=d))
    return 1.4826 * mad / math.sqrt(2)


def median_in_place(a: F64) -> float:
    """np.median of a finite 1-d array, bit for bit (the middle value, or the two middle ones' mean
    (a + b) / 2 as np.mean makes it), found by partitioning `a` itself with np.median's pivots (its
    NaN check's last one too: the same element lands in the middle, to the sign of a zero), not a copy
    of it: on the floors' ~1 M values the copies are a third of the time. `a` is left reordered."""
    n = len(a)
    half = n // 2
    if n % 2:
        a.partition((half, -1))
        return float(a[half])
    a.partition((half - 1, half, -1))
    return float((a[half - 1] + a[half]) / 2)


def held_rows(mean_traction: F64, peak: F64, loaded: Bool, share: float) -> Bool:
    """(N,): rows where a foot cannot slide: loaded, its traction (a 20-row mean, core.score's
    stance_traction) under `share` of its stance's peak (stance_peak; the peak is at most μ)."""
    with np.errstate(invalid="ignore"):
        out: Bool = loaded & np.isfinite(mean_traction) & (mean_traction < share * peak)
    return out


def held_ranges(vel: F64, held: Bool, period_s: float) -> F64:
    """(R,) m: over each held run (`held_rows`, per foot (N, 2), at least MIN_HELD_ROWS long) the range
    of the contact point's apparent position, the integral of its horizontal world velocity vel
    (N, 2, 2) over the run: how far the kinematics move a foot that does not slide."""
    reach = []
    for j in range(held.shape[1]):
        starts, stops = runs(held[:, j])
        keep = stops - starts >= MIN_HELD_ROWS
        if not keep.any():
            continue
        # one integral per foot: a run's range does not depend on where the integral started
        p = np.array(vel[:, j])  # NaN rows (no contact point known) count as still, as nan_to_num
        if not all_finite(p):  # (its four passes over the rows only where they find something)
            np.nan_to_num(p, copy=False)
        np.cumsum(p, axis=0, out=p)
        edges = np.column_stack([starts[keep], stops[keep]]).ravel()
        if edges[-1] == len(p):  # reduceat's last slot runs to the end by itself
            edges = edges[:-1]
        span = np.maximum.reduceat(p, edges)[::2] - np.minimum.reduceat(p, edges)[::2]
        reach.append(np.hypot(span[:, 0], span[:, 1]) * period_s)
    out: F64 = np.concatenate(reach) if reach else np.empty(0)
    return out


def position_floor(vel: F64, held: Bool, period_s: float) -> float:
    """The median (m) of the held runs' apparent travel (`held_ranges`); NaN with fewer than
    MIN_HELD_RUNS runs."""
    return median_range(held_ranges(vel, held, period_s))


def median_range(ranges: F64) -> float:
    """The median of the held runs' ranges (R,) m; NaN with fewer than MIN_HELD_RUNS."""
    return float(np.median(ranges)) if len(ranges) >= MIN_HELD_RUNS else math.nan


def kinematic_reach(ranges: F64) -> float:
    """The kinematics' reach (m): the largest apparent travel of a held foot (the held runs' ranges
    (R,)), the runs beyond Tukey's upper fence (Q3 + 1.5 IQR) left out. Backlash shows its whole play
    only in the held runs where a joint's load reverses; the others show next to nothing (on 14-bit
    encoders with 0.2° of backlash two clusters, 0.2-0.7 mm and 2.3-4.2 mm), so a median or any one
    quantile lands between them by the log's mix of runs, and 3x the median overshoots the play where
    reversals are common. The largest range is the play itself, but a held run can still hold a slide
    (the held rule bounds the traction, not the motion: 40 mm on the bench's patch walk): those lie far
    beyond the fence and are dropped as outliers. NaN with fewer than MIN_HELD_RUNS runs."""
    if len(ranges) < MIN_HELD_RUNS:
        return math.nan
    q1, q3 = np.percentile(ranges, [25.0, 75.0])
    inside = ranges[ranges <= q3 + TUKEY_K * (q3 - q1)]
    return float(inside.max())


def measure(speed: F64, forces: tuple[F64, F64], contact: Bool, force_n: float | None = None) -> NoiseFloors:
    """The floors; force_n: `force_floor(forces, contact)` when the caller made it already."""
    return NoiseFloors(
        speed_floor(speed, contact), force_floor(forces, contact) if force_n is None else force_n
    )


def measure_floors(
    detect: DetectParams, speed: F64, forces: tuple[F64, F64], contact: Bool, force_n: float | None = None
) -> tuple[DetectParams, dict[str, float]]:
    """The thresholds scaled to the floors measured (speed (N, 2), world forces (N, 3) per foot, contact
    (N, 2)), and what the summary reports of them: the floors and the thresholds used. force_n: the
    force floor (`force_floor`) when made already (it needs no velocity: made beside them)."""
    floors = measure(speed, forces, contact, force_n)
    used = scaled(detect, floors)
    report = {
        "speed_mps": floors.speed_mps,
        "force_n": floors.force_n,
        "slip_speed_mps": used.slip_speed,
        "slip_speed_release_mps": used.slip_speed_release,
        "slip_threshold_n": used.slip_threshold,
    }
    return used, report


def at_least_the_floor(speed_sd: F64, floor: float, creep_z: float) -> F64:
    """The speed's standard deviation (N,) no lower than the still foot's noise measured, scaled so that
    a speed creep_z of them is at least K_ON σ_v: the creep evidence (z = s / sd, core.score) must stand
    out of the log's own noise as the speed threshold does. The smoother's posterior and the rows'
    noise take the noise as white; an encoder's quantization steps and backlash are not, and would
    otherwise pass as creeps. On sensors like the bench's (σ_v ≈ 0.6 mm/s) this changes nothing."""
    if not math.isfinite(floor):
        return speed_sd
    return np.maximum(speed_sd, K_ON * floor / creep_z)


def scaled(detect: DetectParams, floors: NoiseFloors) -> DetectParams:
    """The thresholds raised to the log's noise floors (never lowered below the defaults given)."""
    v_on, v_rel, f_thr = detect.slip_speed, detect.slip_speed_release, detect.slip_threshold
    if math.isfinite(floors.speed_mps):
        v_on = max(v_on, K_ON * floors.speed_mps)
        v_rel = max(v_rel, K_RELEASE * floors.speed_mps)
    if math.isfinite(floors.force_n):
        f_thr = max(f_thr, K_FORCE * floors.force_n)
    if (v_on, v_rel, f_thr) == (detect.slip_speed, detect.slip_speed_release, detect.slip_threshold):
        return detect
    release = detect.release() * f_thr / detect.slip_threshold  # the paper's release, in proportion
    return replace(
        detect, slip_speed=v_on, slip_speed_release=v_rel, slip_threshold=f_thr, slip_release=release
    )
