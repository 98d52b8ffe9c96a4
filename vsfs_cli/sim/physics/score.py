"""Scoring a detector against the physics bench's truth (numpy only; the bench and the tests use it).

- Events match when they are on the same leg and overlap in time, each widened by `slack` (50 ms).
  Precision = matched detections / detections; recall = matched truth events / truth events.
- Onset latency of a found truth event: the start of its earliest matching detection minus its own start.
- Per-sample ROC AUC of a per-leg score (e.g. |F_slip|) against the per-sample slip label, both legs
  pooled: the probability that a slipping sample scores above a non-slipping one (ties count half).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

SLACK_S = 0.05


@dataclass(frozen=True)
class Event:
    leg: str
    start_s: float
    end_s: float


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
