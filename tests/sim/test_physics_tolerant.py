"""The tolerant score, slip-time coverage, split slides and slide errors on hand-made truth and detections."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from vsfs_cli.sim.physics.score import (
    Event,
    score_events,
    score_tolerant,
    slide_errors,
    slip_time_coverage,
    split_events,
)

L, R = "left", "right"
MM = 0.001


def run(leg: str, start: float, end: float, mm: float, peak: float = 0.1) -> Event:
    return Event(leg, start, end, mm * MM, peak)


def test_a_missed_run_under_2_mm_costs_no_recall_but_one_of_2_mm_does() -> None:
    runs = [run(L, 1.0, 1.2, 40), run(L, 3.0, 3.02, 1.5), run(R, 5.0, 5.05, 2.0)]
    only_big = score_tolerant(runs, [Event(L, 1.0, 1.1)])
    assert (only_big.score.truth, only_big.score.found) == (2, 1)  # the 1.5 mm run is not required
    assert only_big.score.recall == pytest.approx(0.5)  # the 2.0 mm run is (the bound is inclusive)
    both = score_tolerant(runs, [Event(L, 1.0, 1.1), Event(R, 5.0, 5.04)])
    assert both.score.f1 == 1.0


def test_a_detection_meeting_only_minor_motion_is_neither_true_nor_false() -> None:
    runs = [run(L, 1.0, 1.2, 40), run(R, 3.0, 3.02, 1.0)]
    detected = [Event(L, 1.0, 1.1), Event(R, 2.99, 3.01)]
    tol = score_tolerant(runs, detected)
    assert tol.neutral == 1
    assert (tol.score.detected, tol.score.true_positives, tol.score.false_events) == (1, 1, 0)
    assert tol.score.precision == 1.0
    strict = score_events([r for r in runs if r.distance_m >= 3 * MM], detected)
    assert (strict.false_events, strict.precision) == (1, 0.5)  # strictly it is a false event


def test_a_detection_where_the_foot_never_slid_is_false() -> None:
    runs = [run(L, 1.0, 1.2, 40), run(L, 3.0, 3.02, 1.0)]
    tol = score_tolerant(runs, [Event(L, 1.0, 1.1), Event(L, 6.0, 6.1), Event(R, 3.0, 3.02)])
    # 6.0 s: no run at all; the right foot at 3.0 s: the minor run is the left foot's
    assert (tol.neutral, tol.score.false_events, tol.score.true_positives) == (0, 2, 1)
    assert tol.score.precision == pytest.approx(1 / 3)


def test_a_detection_meeting_a_required_run_and_minor_motion_is_true() -> None:
    runs = [run(L, 1.0, 1.02, 1.0), run(L, 1.05, 1.3, 25)]
    tol = score_tolerant(runs, [Event(L, 0.99, 1.2)])
    assert (tol.neutral, tol.score.true_positives, tol.score.f1) == (0, 1, 1.0)


def test_minor_motion_counts_with_the_same_slack_as_matching() -> None:
    runs = [run(L, 1.0, 1.01, 0.5)]
    assert score_tolerant(runs, [Event(L, 1.05, 1.1)]).neutral == 1  # 40 ms after the run
    late = score_tolerant(runs, [Event(L, 1.07, 1.1)])  # 60 ms after it: the foot never slid there
    assert (late.neutral, late.score.false_events) == (0, 1)


def test_truth_runs_need_their_distance() -> None:
    with pytest.raises(ValueError, match="distance_m"):
        score_tolerant([Event(L, 1.0, 1.1)], [])


def test_no_slip_run_with_minor_motion_only() -> None:
    tol = score_tolerant([run(R, 2.0, 2.01, 0.3)], [Event(R, 2.0, 2.02)])
    assert (tol.score.truth, tol.score.detected, tol.neutral) == (0, 0, 1)
    assert math.isnan(tol.score.f1)


def test_coverage_is_the_share_of_slipping_samples_inside_a_detection_of_that_leg() -> None:
    t = np.arange(1000) * 1e-3
    slipping = (t >= 0.2) & (t < 0.4)  # 200 samples
    assert math.isnan(slip_time_coverage(t, np.zeros(1000, bool), [Event(L, 0, 1)], L))
    assert slip_time_coverage(t, slipping, [Event(L, 0.3, 0.5)], L) == pytest.approx(0.5)
    assert slip_time_coverage(t, slipping, [Event(R, 0.0, 1.0)], L) == 0.0
    two = [Event(L, 0.15, 0.249), Event(L, 0.35, 0.399), Event(L, 0.3, 0.36)]  # ends included, overlaps once
    assert slip_time_coverage(t, slipping, two, L) == pytest.approx((50 + 100) / 200)


def test_a_slide_found_in_pieces_is_split_and_a_neighbours_detection_is_not() -> None:
    truth = [Event(L, 1.0, 1.3), Event(L, 1.34, 1.5), Event(R, 1.0, 1.3)]
    detected = [Event(L, 1.02, 1.1), Event(L, 1.15, 1.29), Event(L, 1.35, 1.5), Event(R, 1.0, 1.3)]
    assert split_events(truth, detected) == 1  # the 1.35 s piece is within slack of the first, not in it
    assert split_events(truth, detected[:1] + detected[2:]) == 0


def test_slide_errors_group_pieces_and_joined_slides() -> None:
    truth = [run(L, 1.0, 1.3, 20, 0.30), run(L, 3.0, 3.1, 5, 0.05), run(L, 3.15, 3.3, 10, 0.10),
             run(R, 6.0, 6.2, 8, 0.08)]  # fmt: skip
    detected = [
        run(L, 1.0, 1.1, 9, 0.25), run(L, 1.15, 1.3, 10, 0.28),  # one slide in two pieces
        run(L, 3.0, 3.3, 16, 0.12),  # two slides as one
        run(L, 8.0, 8.1, 3, 0.05),  # matches nothing: no error to measure
    ]  # fmt: skip
    errors = slide_errors(truth, detected)  # the right foot's slide is missed: no error either
    assert [e.truth_m for e in errors] == pytest.approx([0.020, 0.015])
    assert [e.distance_error_m for e in errors] == pytest.approx([-0.001, 0.001])
    assert [e.peak_speed_error_mps for e in errors] == pytest.approx([-0.02, 0.02])


def test_the_distance_allowance_is_2_mm_or_15_percent_whichever_is_larger() -> None:
    (small,) = slide_errors([run(L, 1.0, 1.1, 10)], [run(L, 1.0, 1.1, 11)])
    assert small.distance_ratio == pytest.approx(0.5)  # 1 mm of 2 mm
    (large,) = slide_errors([run(L, 1.0, 1.1, 100)], [run(L, 1.0, 1.1, 80)])
    assert large.distance_ratio == pytest.approx(20 / 15)  # 20 mm of 15 mm


def test_a_detector_without_distances_gets_nan_errors() -> None:
    (e,) = slide_errors([run(L, 1.0, 1.1, 10)], [Event(L, 1.0, 1.1)])
    assert math.isnan(e.distance_error_m)
    assert math.isnan(e.peak_speed_error_mps)


def test_truth_without_its_distance_cut_keeps_every_run() -> None:
    pytest.importorskip("mujoco")
    from vsfs_cli.sim.physics.truth import slip_events

    n = 400
    point_vel = np.zeros((2, n, 3))
    point_vel[0, 100:110, 0] = 0.1  # 1 mm
    point_vel[0, 200:250, 0] = 0.1  # 5 mm
    rec = SimpleNamespace(point_vel=point_vel, contact=np.ones((n, 2)))
    assert [round(e.distance * 1000, 3) for e in slip_events(rec)] == [5.0]  # type: ignore[arg-type]
    runs = slip_events(rec, min_distance=0.0)  # type: ignore[arg-type]
    assert [(e.start, e.end, round(e.distance * 1000, 3)) for e in runs] == [(100, 110, 1.0), (200, 250, 5.0)]


def test_same_events_as_must_name_a_scenario_of_the_file(tmp_path: Path) -> None:
    from vsfs_cli.errors import ConfigError
    from vsfs_cli.sim.physics.scenarios import load_scenarios

    good = tmp_path / "good.toml"
    good.write_text('[scenario.a]\nsteps = 2\n[scenario.b]\nsteps = 2\nsame_events_as = "a"\n')
    assert load_scenarios(good)["b"].same_events_as == "a"
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario.a]\nsteps = 2\n[scenario.b]\nsteps = 2\nsame_events_as = "c"\n')
    with pytest.raises(ConfigError, match="same_events_as = 'c' names no scenario"):
        load_scenarios(bad)


def test_same_events_needs_each_legs_events_within_the_tolerance() -> None:
    from vsfs_cli.sim.physics.score import same_events

    a = [Event(L, 1.0, 1.2), Event(R, 2.0, 2.3), Event(L, 4.0, 4.1)]
    assert same_events(a, [Event(L, 4.004, 4.1), Event(R, 2.0, 2.303), Event(L, 1.0, 1.2)])
    assert not same_events(a, [Event(L, 1.0, 1.2), Event(R, 2.0, 2.3), Event(L, 4.0, 4.107)])  # 7 ms
    assert not same_events(a, a[:2])  # one missing
    assert not same_events(a, [Event(L, 1.0, 1.2), Event(L, 2.0, 2.3), Event(L, 4.0, 4.1)])  # other leg
    assert same_events([], [])


def test_a_higher_required_distance_makes_the_runs_below_it_minor() -> None:
    runs = [run(L, 1.0, 1.2, 40), run(L, 3.0, 3.1, 2.5)]
    detected = [Event(L, 1.0, 1.1), Event(L, 3.0, 3.1)]
    at_2 = score_tolerant(runs, detected)  # the 2.5 mm run is required and found
    assert (at_2.score.truth, at_2.score.true_positives, at_2.neutral) == (2, 2, 0)
    at_3 = score_tolerant(runs, detected, min_distance=3 * MM)  # now minor: its detection is neutral
    assert (at_3.score.truth, at_3.score.true_positives, at_3.neutral, at_3.score.f1) == (1, 1, 1, 1.0)
    missed = score_tolerant(runs, detected[:1], min_distance=3 * MM)
    assert missed.score.recall == 1.0


def test_uncovered_slip_time_says_why_a_slide_was_not_covered() -> None:
    from vsfs_cli.sim.physics.score import uncovered_slip_time

    t = np.arange(3000) * 1e-3
    slipping = np.ones(3000, bool)
    truth = [Event(L, 0.5, 0.7), Event(L, 1.0, 1.3), Event(L, 2.0, 2.1), Event(R, 2.5, 2.6)]
    detected = [Event(L, 0.55, 0.649), Event(L, 1.0, 1.099), Event(L, 1.2, 1.3), Event(R, 0.0, 3.0)]
    u = uncovered_slip_time(t, slipping, truth, detected, L)
    # 0.5-0.7: 50 ms late, 50 ms after its end; 1.0-1.3: a 100 ms gap between two pieces; 2.0-2.1: missed
    assert (u.late_s, u.rest_s, u.missed_s) == pytest.approx((0.05, 0.05 + 0.1, 0.1))
    right = uncovered_slip_time(t, slipping, truth, detected, R)
    assert (right.late_s, right.rest_s, right.missed_s) == (0.0, 0.0, 0.0)
    still = uncovered_slip_time(t, np.zeros(3000, bool), truth, detected, L)
    assert (still.late_s, still.rest_s, still.missed_s) == (0.0, 0.0, 0.0)  # only slipping samples count
