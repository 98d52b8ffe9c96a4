"""Scoring a detector against the physics bench's truth (numpy only; the bench and the tests use it).

Strict (the truth as it is: events of >= 3 mm, truth.py):
- Events match when they are on the same leg and overlap in time, each widened by `slack` (50 ms).
  Precision = matched detections / detections; recall = matched truth events / truth events.
- Onset latency of a found truth event: the start of its earliest matching detection minus its own start.
- Per-sample ROC AUC of a per-leg score (e.g. |F_slip|) against the per-sample slip label, both legs
  pooled: the probability that a slipping sample scores above a non-slipping one (ties count half).

Tolerant (score_tolerant), for the label's edge: the truth's runs of slipping samples (in contact,
faster than 2 cm/s, joined over < 30 ms) without its 3 mm cut, each with its distance:
- a run of at least `min_distance` is required: missing it costs recall. The default, 2 mm
  (TOLERANT_MIN_DISTANCE_M): motion under 2 mm is within the kinematics' noise. The bench
  (benchmarks/bench_physics.py, TOLERANT_REQUIRED_M) passes the larger of 2 mm and the truth's own cut
  (truth.MIN_DISTANCE_M, 3 mm), so that the tolerant score is never stricter than the strict one; the
  micro-slip goal's recall ("of the >= 2 mm creeps") uses 2 mm itself;
- a run under `min_distance` is minor motion: not required, and a detection that matches only minor
  runs is neutral, neither true nor false (left out of precision);
- a detection that matches no run at all is false: the foot never slid in contact there.
Matching is the strict one's (same leg, 50 ms slack).

How much of a slide is found and how well it is measured:
- slip_time_coverage: per leg, the share of the truth events' slipping samples inside a detection;
- uncovered_slip_time: the slipping time left outside detections, by why: the slide was missed, its
  first detection came late, or it ended early / was reported in pieces with a gap between;
- split_events: truth events overlapped by two or more detections (a slide reported in pieces);
- slide_errors: per matched slide, detected minus true distance and peak speed. Truth events and the
  detections that match them form groups (a slide found in pieces, or two slides found as one, is one
  group); a group's distances add up, its peak speed is the largest.

Peak speed at a stated bandwidth (PEAK_BAND_S, 10 ms). The truth's raw peak is one 1 ms sample of the
material point at the centre of pressure, and that sample is often no sliding speed: on the bench, 27 of
127 matched slides have it in the first 2 ms of a touchdown (the swing foot's speed, at 1-20 % of the
weight) or on a 1 ms impact of 2.5-8 times the weight after which the foot leaves the ground. No sensor
a detector reads resolves 1 ms: the fused detector's contact-point velocity is a central difference over
±5 rows of the 1 kHz grid (TF at 200-1000 Hz), the mean velocity over 10 ms. So a slide's peak speed is
also measured at 10 ms: `band_speed`, the speed of the contact point's velocity averaged over a centred
10 ms window (its displacement over 10 ms / 10 ms), its largest value over the slide's slipping samples
(`band_peak`). The estimate's reported peak is already that (its velocity is the 10 ms mean; at TF
slower than 100 Hz a longer one, which then costs it). Event.peak_speed_band_mps and
SlideError.peak_speed_band_error_mps carry it; the raw 1 ms figures stay beside them.
- same_events: whether two detections of one recording agree (a joint_states + URDF log against its TF twin).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

SLACK_S = 0.05
TOLERANT_MIN_DISTANCE_M = 0.002  # truth runs shorter than this are minor motion (kinematic noise)
DISTANCE_TOLERANCE_M = 0.002  # the distance goal: within 2 mm or 15 %, whichever is larger
DISTANCE_TOLERANCE_REL = 0.15
PEAK_BAND_S = 0.010  # peak speeds are compared as the speed of the 10 ms mean velocity (module docstring)


@dataclass(frozen=True)
class Event:
    """A slip on one leg, times in s; distance and peak speed of the contact point, raw and at
    PEAK_BAND_S (NaN: not known)."""

    leg: str
    start_s: float
    end_s: float
    distance_m: float = math.nan
    peak_speed_mps: float = math.nan
    peak_speed_band_mps: float = math.nan


@dataclass(frozen=True)
class EventScore:
    truth: int
    detected: int
    true_positives: int  # detections that match a truth event
    found: int  # truth events matched by a detection
    latencies_s: tuple[float, ...]  # per found truth event

    @property
    def precision(self) -> float:
        return self.true_positives / self.detected if self.detected else math.nan

    @property
    def recall(self) -> float:
        return self.found / self.truth if self.truth else math.nan

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        if math.isnan(p) or math.isnan(r) or p + r == 0:
            return 0.0 if (self.truth and self.detected) else math.nan
        return 2 * p * r / (p + r)

    @property
    def false_events(self) -> int:
        return self.detected - self.true_positives

    @property
    def median_latency_s(self) -> float:
        return float(np.median(self.latencies_s)) if self.latencies_s else math.nan

    @property
    def worst_latency_s(self) -> float:
        return max(self.latencies_s) if self.latencies_s else math.nan


def _overlap(a: Event, b: Event, slack: float) -> bool:
    return a.leg == b.leg and a.start_s - slack <= b.end_s and b.start_s - slack <= a.end_s


def score_events(truth: Sequence[Event], detected: Sequence[Event], slack: float = SLACK_S) -> EventScore:
    tp = sum(any(_overlap(d, t, slack) for t in truth) for d in detected)
    latencies = []
    for t in truth:
        starts = [d.start_s for d in detected if _overlap(d, t, slack)]
        if starts:
            latencies.append(min(starts) - t.start_s)
    return EventScore(len(truth), len(detected), tp, len(latencies), tuple(latencies))


@dataclass(frozen=True)
class TolerantScore:
    score: EventScore  # required runs against the detections that are not neutral
    neutral: int  # detections that met only minor motion


def score_tolerant(
    runs: Sequence[Event],
    detected: Sequence[Event],
    slack: float = SLACK_S,
    min_distance: float = TOLERANT_MIN_DISTANCE_M,
) -> TolerantScore:
    """The tolerant score (module docstring): `runs` are every slipping run of the truth, with distance_m."""
    if any(math.isnan(r.distance_m) for r in runs):
        raise ValueError("score_tolerant: every truth run needs its distance_m")
    required = [r for r in runs if r.distance_m >= min_distance]
    minor = [r for r in runs if r.distance_m < min_distance]

    def neutral(d: Event) -> bool:
        return not any(_overlap(d, r, slack) for r in required) and any(_overlap(d, m, slack) for m in minor)

    counted = [d for d in detected if not neutral(d)]
    return TolerantScore(score_events(required, counted, slack), len(detected) - len(counted))


def slip_time_coverage(t_s: np.ndarray, slipping: np.ndarray, detected: Sequence[Event], leg: str) -> float:
    """Share of one leg's slipping samples (times `t_s`, bool mask `slipping`) that lie inside one of its
    detections, ends included; NaN when the leg never slips."""
    t = np.asarray(t_s, dtype=float)[np.asarray(slipping, dtype=bool)]
    if not len(t):
        return math.nan
    inside = np.zeros(len(t), dtype=bool)
    for d in (d for d in detected if d.leg == leg):
        inside |= (t >= d.start_s) & (t <= d.end_s)
    return float(inside.mean())


@dataclass(frozen=True)
class Uncovered:
    """Slipping time of truth events outside every detection, s, by why (uncovered_slip_time)."""

    missed_s: float  # of truth events that no detection overlaps
    late_s: float  # before the start of the first detection that overlaps its event
    rest_s: float  # after it: the detection ended early, or a gap between the pieces of a split slide


def uncovered_slip_time(
    t_s: np.ndarray, slipping: np.ndarray, truth: Sequence[Event], detected: Sequence[Event], leg: str
) -> Uncovered:
    """One leg's slipping samples (times `t_s`, 1 per grid step; mask `slipping`) inside its truth events
    [start, end) and outside its detections [start, end], attributed as Uncovered says."""
    t = np.asarray(t_s, dtype=float)
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    mine = [d for d in detected if d.leg == leg]
    inside = np.zeros(len(t), dtype=bool)
    for d in mine:
        inside |= (t >= d.start_s) & (t <= d.end_s)
    out = np.zeros(len(t), dtype=bool)
    missed = late = rest = 0
    for e in (e for e in truth if e.leg == leg):
        here = np.asarray(slipping, dtype=bool) & (t >= e.start_s) & (t < e.end_s) & ~inside & ~out
        out |= here  # a sample counts once, should truth events touch
        starts = [d.start_s for d in mine if _overlap(d, e, 0.0)]
        if not starts:
            missed += int(here.sum())
            continue
        before = int((here & (t < min(starts))).sum())
        late += before
        rest += int(here.sum()) - before
    return Uncovered(missed * period, late * period, rest * period)


def split_events(truth: Sequence[Event], detected: Sequence[Event]) -> int:
    """Truth events that two or more detections overlap (no slack: a neighbour's detection is not a piece)."""
    return sum(sum(_overlap(d, t, 0.0) for d in detected) >= 2 for t in truth)


@dataclass(frozen=True)
class SlideError:
    """One matched group (module docstring): its true distance and the detected-minus-true errors."""

    truth_m: float
    distance_error_m: float
    peak_speed_error_mps: float  # raw: the truth's 1 ms sample
    peak_speed_band_error_mps: float = math.nan  # both at PEAK_BAND_S

    @property
    def distance_ratio(self) -> float:
        """|distance error| over what the goal allows (<= 1: within 2 mm or 15 %, whichever is larger)."""
        allowed = max(DISTANCE_TOLERANCE_M, DISTANCE_TOLERANCE_REL * self.truth_m)
        return abs(self.distance_error_m) / allowed


def slide_errors(
    truth: Sequence[Event], detected: Sequence[Event], slack: float = SLACK_S
) -> list[SlideError]:
    """Per group of truth events and the detections matching them, in the order of their first event.
    NaN propagates: a detector that measures no distance (paper) gets NaN errors."""
    group = list(range(len(truth)))  # union-find over truth events that share a detection

    def root(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    hits = [[i for i, t in enumerate(truth) if _overlap(d, t, slack)] for d in detected]
    for h in hits:
        for i in h[1:]:
            group[root(i)] = root(h[0])
    members: dict[int, tuple[list[Event], list[Event]]] = {}
    for i, t in enumerate(truth):
        members.setdefault(root(i), ([], []))[0].append(t)
    for d, h in zip(detected, hits, strict=True):
        if h:
            members[root(h[0])][1].append(d)
    return [
        SlideError(
            sum(t.distance_m for t in ts),
            sum(d.distance_m for d in ds) - sum(t.distance_m for t in ts),
            float(np.max([d.peak_speed_mps for d in ds]) - np.max([t.peak_speed_mps for t in ts])),
            float(np.max([d.peak_speed_band_mps for d in ds]) - np.max([t.peak_speed_band_mps for t in ts])),
        )
        for ts, ds in members.values()
        if ds
    ]


def band_speed(velocity: np.ndarray, period_s: float, band_s: float = PEAK_BAND_S) -> np.ndarray:
    """(N,) the horizontal speed of the velocity (N, >= 2), m/s, averaged over a centred window of
    band_s (±band_s / 2: 11 samples at 1 ms for 10 ms; fewer at the ends): the contact point's
    displacement over the window divided by its duration, what a 1 / band_s measurement of it sees."""
    v = np.asarray(velocity, dtype=float)[:, :2]
    n, h = len(v), max(0, round(band_s / period_s / 2))
    c = np.concatenate([np.zeros((1, 2)), np.cumsum(v, axis=0)])
    i = np.arange(n)
    lo, hi = np.maximum(i - h, 0), np.minimum(i + h + 1, n)
    mean = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return np.asarray(np.hypot(mean[:, 0], mean[:, 1]))


def band_peak(speed: np.ndarray, slipping: np.ndarray, start: int, end: int) -> float:
    """The largest `speed` (N,; band_speed's) over the slipping samples of rows [start, end); NaN if none."""
    s = np.asarray(speed, dtype=float)[start:end][np.asarray(slipping, dtype=bool)[start:end]]
    return float(s.max()) if len(s) else math.nan


def same_events(a: Sequence[Event], b: Sequence[Event], tolerance_s: float = 0.005) -> bool:
    """Do two detections of one recording agree: as many events per leg, in order each starting and
    ending within `tolerance_s` of its counterpart?"""
    for leg in {e.leg for e in (*a, *b)}:
        ea = sorted((e for e in a if e.leg == leg), key=lambda e: e.start_s)
        eb = sorted((e for e in b if e.leg == leg), key=lambda e: e.start_s)
        if len(ea) != len(eb):
            return False
        for x, y in zip(ea, eb, strict=True):
            if abs(x.start_s - y.start_s) > tolerance_s or abs(x.end_s - y.end_s) > tolerance_s:
                return False
    return True


def roc_auc(labels: np.ndarray, scores: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney U with mid-ranks); NaN without both classes."""
    y = np.asarray(labels, dtype=bool).ravel()
    s = np.asarray(scores, dtype=float).ravel()
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        return math.nan
    order = np.argsort(s, kind="mergesort")
    ranks = np.empty(len(s))
    sorted_s = s[order]
    # mid-ranks of ties: every member of a run of equal scores gets the run's mean rank
    first = np.r_[True, sorted_s[1:] != sorted_s[:-1]]
    run = np.cumsum(first) - 1
    starts = np.flatnonzero(first)
    ends = np.r_[starts[1:], len(s)]
    mean_rank = (starts + ends + 1) / 2  # 1-based mean of ranks start+1 .. end
    ranks[order] = mean_rank[run]
    u = ranks[y].sum() - n_pos * (n_pos + 1) / 2
    return float(u / (n_pos * n_neg))


def on_truth_grid(truth_ns: np.ndarray, ns: np.ndarray, values: np.ndarray) -> np.ndarray:
    """`values` (at stamps `ns`, sorted) at each truth stamp: the nearest sample (NaN outside)."""
    idx = np.clip(np.searchsorted(ns, truth_ns), 1, len(ns) - 1)
    left_closer = (truth_ns - ns[idx - 1]) <= (ns[idx] - truth_ns)
    idx = np.where(left_closer, idx - 1, idx)
    out = values[idx].astype(float)
    out[(truth_ns < ns[0] - 1_000_000) | (truth_ns > ns[-1] + 1_000_000)] = math.nan
    return out
