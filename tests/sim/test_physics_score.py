"""The bench's scorer on hand-made event lists and labels."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from vsfs_cli.sim.physics.score import Event, on_truth_grid, roc_auc, score_events

L, R = "left", "right"


def test_exact_matches_score_one() -> None:
    truth = [Event(L, 1.0, 1.2), Event(R, 2.0, 2.5)]
    s = score_events(truth, [Event(L, 1.05, 1.1), Event(R, 2.1, 2.2)])
    assert (s.precision, s.recall, s.f1) == (1.0, 1.0, 1.0)
    assert s.latencies_s == pytest.approx((0.05, 0.1))
    assert s.median_latency_s == pytest.approx(0.075)
    assert s.worst_latency_s == pytest.approx(0.1)
    assert s.false_events == 0


def test_other_leg_does_not_match() -> None:
    s = score_events([Event(L, 1.0, 1.2)], [Event(R, 1.0, 1.2)])
    assert (s.true_positives, s.found, s.false_events) == (0, 0, 1)
    assert s.precision == 0.0
    assert s.recall == 0.0
    assert s.f1 == 0.0


def test_slack_is_50_ms_either_side() -> None:
    truth = [Event(L, 1.0, 1.2)]
    assert score_events(truth, [Event(L, 1.24, 1.3)]).found == 1  # starts 40 ms after the end
    assert score_events(truth, [Event(L, 1.26, 1.3)]).found == 0  # 60 ms after
    assert score_events(truth, [Event(L, 0.9, 0.96)]).found == 1  # ends 40 ms before the start
    assert score_events(truth, [Event(L, 0.9, 0.94)]).found == 0
    early = score_events(truth, [Event(L, 0.97, 1.0)])
    assert early.latencies_s == pytest.approx((-0.03,))  # a detection may lead the truth


def test_precision_recall_f1_counts() -> None:
    truth = [Event(L, 1.0, 1.1), Event(L, 3.0, 3.1), Event(R, 5.0, 5.1), Event(R, 7.0, 7.1)]
    detected = [Event(L, 1.02, 1.05), Event(L, 1.06, 1.08), Event(R, 5.0, 5.2), Event(L, 9.0, 9.1)]
    s = score_events(truth, detected)
    assert (s.truth, s.detected, s.true_positives, s.found) == (4, 4, 3, 2)
    assert s.precision == pytest.approx(0.75)
    assert s.recall == pytest.approx(0.5)
    assert s.f1 == pytest.approx(2 * 0.75 * 0.5 / 1.25)
    assert s.latencies_s == pytest.approx((0.02, 0.0))  # the earliest matching detection counts


def test_empty_lists() -> None:
    none = score_events([], [])
    assert math.isnan(none.precision)
    assert math.isnan(none.recall)
    assert math.isnan(none.f1)
    false_only = score_events([], [Event(L, 1.0, 1.1)])
    assert false_only.false_events == 1
    assert false_only.precision == 0.0
    missed = score_events([Event(L, 1.0, 1.1)], [])
    assert missed.recall == 0.0
    assert math.isnan(missed.median_latency_s)


def _auc_by_pairs(labels: np.ndarray, scores: np.ndarray) -> float:
    pos, neg = scores[labels], scores[~labels]
    wins = sum((p > n) + 0.5 * (p == n) for p, n in itertools.product(pos, neg))
    return wins / (len(pos) * len(neg))


def test_auc_agrees_with_counting_pairs() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        labels = rng.random(40) < 0.3
        scores = np.round(rng.normal(labels * 0.7, 1.0), 1)  # rounding makes ties
        if labels.any() and (~labels).any():
            assert roc_auc(labels, scores) == pytest.approx(_auc_by_pairs(labels, scores))


def test_auc_extremes() -> None:
    labels = np.array([0, 0, 1, 1], dtype=bool)
    assert roc_auc(labels, np.array([0.1, 0.2, 0.8, 0.9])) == 1.0
    assert roc_auc(labels, np.array([0.9, 0.8, 0.2, 0.1])) == 0.0
    assert roc_auc(labels, np.ones(4)) == 0.5
    assert math.isnan(roc_auc(np.zeros(4, dtype=bool), np.arange(4.0)))


def test_nearest_sample_on_truth_grid() -> None:
    ns = np.array([10, 20, 30], dtype=np.int64) * 1_000_000
    values = np.array([1.0, 2.0, 3.0])
    truth = np.array([9, 14, 16, 30, 45], dtype=np.int64) * 1_000_000
    out = on_truth_grid(truth, ns, values)
    assert out[:4].tolist() == [1.0, 1.0, 2.0, 3.0]
    assert math.isnan(out[4])
