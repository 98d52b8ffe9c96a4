# ruff: noqa: E501  (tables are wide; en dashes mark "not measured")
"""Issue 23's goals from bench_fused's runs: whole slides, measured slides, scoring at the label's edge.

Per run (scenario, format, detector), from sim.physics.score:
- strict F1 (the truth's >= 3 mm events) and tolerant F1 (runs of >= 2 mm required, detections that meet
  only smaller motion neutral, false only where the foot never slid in contact);
- slip-time coverage per leg: the share of the truth events' slipping samples inside a detection;
- whole slides: truth events split into several detections, onset delay of the first detection;
- per matched slide, distance and peak-speed errors (detected minus truth); peak speeds at 10 ms
  (score.PEAK_BAND_S: the truth's velocity averaged over 10 ms, as the fused detector's is), the raw
  1 ms figure beside.
Scenarios fall into groups by their keys (scenarios.toml): no slip (expect_slip = false), micro-slip
(tag "micro", or a name starting micro / creep), slip (the rest); `same_events_as` pairs a scenario with
the one whose events it must reproduce.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import bench_physics as bp
import numpy as np

from vsfs_cli.sim.physics.logs import PhysicsSimulation
from vsfs_cli.sim.physics.score import (
    Event,
    EventScore,
    SlideError,
    TolerantScore,
    band_peak,
    band_speed,
    same_events,
    score_events,
    score_tolerant,
    slide_errors,
    slip_time_coverage,
    split_events,
    uncovered_slip_time,
)
from vsfs_cli.sim.physics.spec import Scenario
from vsfs_cli.sim.physics.truth import LEGS, PERIOD_S, slip_events, slip_labels

DEFINITIONS = (
    "Strict F1: the truth's events (>= 3 mm), a detection matching one on the same leg with 50 ms slack. "
    "Tolerant F1: the same events are required (never under 2 mm); a detection that meets only smaller slipping "
    "runs is neutral (the neutral column), a false one is where the foot never slid in contact "
    "(vsfs_cli/sim/physics/score.py). In brackets beside the truth events: the slipping runs of >= 2 mm, which "
    "the micro-slip goal counts. Coverage: the share of the truth events' slipping samples inside a detection, "
    "per leg. Distance error: per matched slide (truth events and the detections matching them, pieces added "
    "up), |detected - truth| distance_m, and how many are within 2 mm or 15 %, whichever is larger. Peak-speed "
    "RMS: of detected - truth peak speed over those slides, both at 10 ms (the truth's contact-point velocity "
    "averaged over a centred 10 ms window, as the fused detector's is: score.PEAK_BAND_S), in brackets the raw "
    "figure against the truth's single 1 ms sample (impacts and touch-downs included). False events (strict): detections matching no truth "
    "event. Split slides: truth events overlapped by two or more detections. Uncovered slip time: in missed "
    "slides, before a slide's first detection, after it. A range a–b: the formats differ; counts are the "
    "worst format."
)
COMPACT_DEFINITIONS = (
    "Strict F1 against the truth's >= 3 mm events; tolerant F1 where a detection that meets only smaller "
    "slipping is neutral and one is false only where the foot never slid in contact; coverage: the share of "
    "slip time inside a detection, per leg; errors per matched slide, peak speeds at 10 ms (raw 1 ms in brackets; "
    "benchmarks/RESULTS.md has the full table "
    "and the definitions):"
)
GROUPS = ("slip", "micro", "no slip")
F1_GOAL, COVERAGE_GOAL, MICRO_RECALL_GOAL, SPEED_RMS_GOAL = 0.95, 0.9, 0.8, 0.02
KINEMATIC_FORMATS = ("mcap", "ros1", "ros2")


def goal_group(scn: Scenario) -> str:
    if not scn.expect_slip:
        return "no slip"
    return "micro" if "micro" in scn.tags or scn.name.startswith(("micro", "creep")) else "slip"


@dataclass(frozen=True)
class Slides:
    scenario: str
    fmt: str
    detector: str
    strict: EventScore
    tolerant: TolerantScore  # runs of >= bp.TOLERANT_REQUIRED_M required
    creeps: TolerantScore  # runs of >= 2 mm required (the micro-slip goal)
    coverage: tuple[float, float]  # left, right; NaN: that leg never slips
    splits: int
    uncovered: tuple[float, float, float]  # s, both legs: missed, late start, early end or gaps
    onsets_double_s: tuple[float, ...]  # onset delays of the found slides that start in double support
    errors: tuple[SlideError, ...]
    detected: tuple[Event, ...]


def measure_slides(sim: PhysicsSimulation, run: bp.Run) -> Slides:
    events_csv = run.slip_csv.with_name(run.slip_csv.name.replace(".slip.csv", ".events.csv"))
    # the fused detector's velocity is a central difference over >= ±5 rows of the 1 ms grid: its peak is
    # the 10 ms one already (score.py: peak speed at a stated bandwidth)
    detected = [replace(d, peak_speed_band_mps=d.peak_speed_mps)
                for d in bp.read_events(events_csv, int(sim.stamp_ns[0]))]  # fmt: skip
    labels = slip_labels(sim.record)
    band = [band_speed(sim.record.point_vel[i], PERIOD_S) for i in range(len(LEGS))]
    truth = [replace(t, peak_speed_band_mps=band_peak(band[LEGS.index(e.leg)], labels[LEGS.index(e.leg)],
                                                      e.start, e.end))
             for e, t in zip(sim.events, bp.truth_events(sim.events), strict=True)]  # fmt: skip
    runs = bp.truth_events(slip_events(sim.record, min_distance=0.0))
    in_event = np.zeros_like(labels)
    for e in sim.events:
        in_event[LEGS.index(e.leg), e.start : e.end] = True
    t_s = np.arange(labels.shape[1]) / 1000
    cover = [slip_time_coverage(t_s, labels[i] & in_event[i], detected, leg) for i, leg in enumerate(LEGS)]
    why = [uncovered_slip_time(t_s, labels[i], truth, detected, leg) for i, leg in enumerate(LEGS)]
    uncovered = (sum(u.missed_s for u in why), sum(u.late_s for u in why), sum(u.rest_s for u in why))
    double = [x for e, t in zip(sim.events, truth, strict=True) if e.phase == "double"
              for x in score_events([t], detected).latencies_s]  # fmt: skip
    return Slides(run.scenario, run.fmt, run.detector, run.score, run.tolerant, score_tolerant(runs, detected),
                  (cover[0], cover[1]), split_events(truth, detected), uncovered, tuple(double),
                  tuple(slide_errors(truth, detected)), tuple(detected))  # fmt: skip


def _f(x: float, digits: int = 2) -> str:
    return "–" if math.isnan(x) else f"{x:.{digits}f}"


def span(values: list[float], digits: int = 2) -> str:
    """One value, or the range over the formats when they differ at this rounding."""
    shown = sorted({_f(v, digits) for v in values}, key=lambda c: math.inf if c == "–" else float(c))
    return shown[0] if len(shown) == 1 else f"{shown[0]}–{shown[-1]}"


def _median(xs: list[float]) -> float:
    return float(np.median(xs)) if xs else math.nan


def _rms(xs: list[float]) -> float:
    return float(np.sqrt(np.mean(np.square(xs)))) if xs else math.nan


def _met(ok: bool) -> str:
    return "met" if ok else "NOT met"


def worst(runs: list[Slides], value: Callable[[Slides], list[float]], goal: float) -> tuple[str, bool]:
    """The lowest value over the runs (NaN left out), where it is, and how many reach the goal."""
    vals = [(v, f"{r.scenario} {r.fmt}") for r in runs for v in value(r) if not math.isnan(v)]
    if not vals:
        return "not measured", False
    low = min(vals)
    ok = sum(v >= goal for v, _ in vals)
    return f"worst {_f(low[0])} ({low[1]}), {ok} of {len(vals)} at or above", low[0] >= goal


def _pooled(scores: list[EventScore]) -> EventScore:
    return EventScore(sum(s.truth for s in scores), sum(s.detected for s in scores),
                      sum(s.true_positives for s in scores), sum(s.found for s in scores),
                      tuple(x for s in scores for x in s.latencies_s))  # fmt: skip


def ordered(scenarios: dict[str, Scenario]) -> list[str]:
    """Scenario names by goal group (slip, micro, no slip), file order within a group."""
    return sorted(scenarios, key=lambda n: GROUPS.index(goal_group(scenarios[n])))


def goals_table(slides: list[Slides], scenarios: dict[str, Scenario], compact: bool = False) -> list[str]:
    by: dict[str, list[Slides]] = {}
    for s in slides:
        if s.detector == "fused":
            by.setdefault(s.scenario, []).append(s)
    paper = {(s.scenario, s.fmt): s for s in slides if s.detector == "paper"}
    cols = ["scenario", "paper F1", "strict F1", "tolerant F1", "coverage L / R", "distance error median mm",
            "peak-speed RMS cm/s 10 ms (1 ms)", "false events (strict)"]  # fmt: skip
    if not compact:
        cols[1:1] = ["truth events (>= 2 mm runs)"]
        cols[4:4] = ["neutral"]
        cols += [
            "split slides",
            "onset median / worst ms",
            "uncovered slip ms: missed / late / early end, gaps",
        ]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for name in ordered(scenarios):
        runs = by.get(name, [])
        if not runs:
            continue
        group = goal_group(scenarios[name])
        errs = [list(r.errors) for r in runs]
        dist = span([_median([1000 * abs(e.distance_error_m) for e in es]) for es in errs], 1)
        within = min((sum(e.distance_ratio <= 1 for e in es), len(es)) for es in errs)
        cells = [
            name + ("" if group == "slip" else f" ({group})"),
            span([paper[name, r.fmt].strict.f1 if (name, r.fmt) in paper else math.nan for r in runs]),
            span([r.strict.f1 for r in runs]),
            span([r.tolerant.score.f1 for r in runs]),
            f"{span([r.coverage[0] for r in runs])} / {span([r.coverage[1] for r in runs])}",
            dist + ("" if compact or not within[1] else f" ({within[0]} of {within[1]} within)"),
            span([100 * _rms([e.peak_speed_band_error_mps for e in es]) for es in errs], 1)
            + f" ({span([100 * _rms([e.peak_speed_error_mps for e in es]) for es in errs], 1)})",
            str(max(r.strict.false_events for r in runs)),
        ]
        if not compact:
            cells[1:1] = [f"{runs[0].strict.truth} ({runs[0].creeps.score.truth})"]
            cells[4:4] = [str(max(r.tolerant.neutral for r in runs))]
            worst = max(r.strict.worst_latency_s for r in runs)
            cells += [str(max(r.splits for r in runs)),
                      f"{span([1000 * r.strict.median_latency_s for r in runs], 0)} / {_f(1000 * worst, 0)}",
                      " / ".join(span([1000 * r.uncovered[k] for r in runs], 0) for k in range(3))]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def twins(scenarios: dict[str, Scenario]) -> list[str]:
    """The scenarios that re-log another's physics (`same_events_as`: the *_joints ones): one MuJoCo
    run logged twice, so their slides are their parent's. Pooled figures leave them out (counted
    twice, they would weigh that run double); the same-events line holds them to their parent's events."""
    return [n for n, s in scenarios.items() if s.same_events_as]


def pools_what(scenarios: dict[str, Scenario]) -> str:
    """What the pooled verdicts pool, as a line above them."""
    left_out = twins(scenarios)
    if not left_out:
        return "- pooled over every run (scenario × format) of its group"
    return (f"- pooled over the runs (scenario × format) of each group, without the {len(left_out)} scenario(s) that "
            f"re-log another's physics ({', '.join(left_out)}: the same slides, held to their parent's events on "
            "the same-events line); the no-slip count takes every run")  # fmt: skip


def verdicts(slides: list[Slides], scenarios: dict[str, Scenario]) -> list[str]:
    fused = [s for s in slides if s.detector == "fused"]
    group = {n: goal_group(s) for n, s in scenarios.items()}
    pooled_once = [s for s in fused if s.scenario not in twins(scenarios)]
    slip = [s for s in pooled_once if group[s.scenario] == "slip"]
    micro = [s for s in pooled_once if group[s.scenario] == "micro"]
    still = [s for s in fused if group[s.scenario] == "no slip"]
    met = _met
    tolerant, tolerant_ok = worst(slip, lambda r: [r.tolerant.score.f1], F1_GOAL)
    strict, _ = worst(slip, lambda r: [r.strict.f1], F1_GOAL)
    cover, cover_ok = worst(slip, lambda r: list(r.coverage), COVERAGE_GOAL)
    out = [
        pools_what(scenarios),
        f"- tolerant F1 >= {F1_GOAL} on every slip scenario: {tolerant}: {met(tolerant_ok)} (strict F1: {strict})",
        f"- slip-time coverage >= {COVERAGE_GOAL} per leg on every slip scenario (legs that slip): {cover}: {met(cover_ok)}",
    ]
    events = sum(s.strict.detected for s in still)
    named = sorted({f"{s.scenario} {s.fmt}" for s in still if s.strict.detected})
    out.append(f"- no-slip scenarios, 0 events (strict): {events} over {len(still)} runs"
               f"{' (' + ', '.join(named) + ')' if named else ''}: {met(events == 0)}")  # fmt: skip
    if micro:
        pooled = _pooled([s.creeps.score for s in micro])
        false = sum(s.creeps.score.false_events for s in micro)
        ok = pooled.recall >= MICRO_RECALL_GOAL and false == 0
        out.append(f"- micro-slip scenarios, recall >= {MICRO_RECALL_GOAL} of the >= 2 mm creeps with 0 false events: "
                   f"recall {_f(pooled.recall)} ({pooled.found} of {pooled.truth}), false events {false} tolerant / "
                   f"{sum(s.strict.false_events for s in micro)} strict: {met(ok)}")  # fmt: skip
    else:
        out.append(
            '- micro-slip scenarios: not measured, none in the scenario file (tag "micro" or a name micro* / creep*)'
        )
    errs = [e for s in slip + micro for e in s.errors]
    ratio = _median([e.distance_ratio for e in errs])
    out.append(f"- distance error per matched slide, median within 2 mm or 15 % (whichever is larger): median |error| "
               f"{_f(_median([1000 * abs(e.distance_error_m) for e in errs]), 1)} mm, "
               f"{_f(_median([100 * abs(e.distance_error_m) / e.truth_m for e in errs]), 0)} % of the slide, "
               f"{sum(e.distance_ratio <= 1 for e in errs)} of {len(errs)} slides within: {met(ratio <= 1)}")  # fmt: skip
    rms = _rms([e.peak_speed_band_error_mps for e in errs])
    bias = float(np.mean([e.peak_speed_band_error_mps for e in errs])) if errs else math.nan
    raw = _rms([e.peak_speed_error_mps for e in errs])
    raw_bias = float(np.mean([e.peak_speed_error_mps for e in errs])) if errs else math.nan
    out.append(f"- peak-speed error RMS <= {100 * SPEED_RMS_GOAL:.0f} cm/s, both at 10 ms: {_f(100 * rms, 1)} cm/s over "
               f"{len(errs)} slides (mean {_f(100 * bias, 1)} cm/s; against the truth's raw 1 ms sample "
               f"{_f(100 * raw, 1)}, mean {_f(100 * raw_bias, 1)}): {met(rms <= SPEED_RMS_GOAL)}")  # fmt: skip
    out.append(same_events_line(fused, scenarios))
    double = [x for s in slip for x in s.onsets_double_s]
    split = [f"{s.scenario} {s.fmt} ({s.splits})" for s in slip + micro if s.splits]
    why = [1000 * sum(s.uncovered[k] for s in slip) for k in range(3)]
    out.append(f"- whole slides (item 4, measured, no goal of its own): truth events split into several detections: "
               f"{sum(s.splits for s in slip + micro)} over {len(slip + micro)} runs{': ' + ', '.join(split) if split else ''}; "
               f"onset delay of the first detection, slides starting in double support: median "
               f"{_f(1000 * _median(double), 0)} ms, worst {_f(1000 * max(double, default=math.nan), 0)} ms ({len(double)} found); "
               f"slip time outside detections on the slip scenarios, ms: {why[0]:.0f} in missed slides, {why[1]:.0f} before "
               f"the first detection, {why[2]:.0f} after it (early ends, gaps between pieces)")  # fmt: skip
    return out


def same_events_line(fused: list[Slides], scenarios: dict[str, Scenario]) -> str:
    pairs = [(n, s.same_events_as) for n, s in scenarios.items() if s.same_events_as]
    if not pairs:
        return ("- joint_states + URDF logs give the same events as the TF logs: not measured, no scenario declares "
                "same_events_as")  # fmt: skip
    # the logs that carry kinematics: a CSV log has no /joint_states (nor /tf) to compare
    by = {(s.scenario, s.fmt): s for s in fused if s.fmt in KINEMATIC_FORMATS}
    parts, ok = [], True
    for name, twin in pairs:
        same = [
            same_events(by[name, f].detected, by[twin, f].detected)
            for (n, f) in by
            if n == name and (twin, f) in by
        ]
        parts.append(
            f"{name} vs {twin}: " + (f"same in {sum(same)} of {len(same)} formats" if same else "not run")
        )
        ok = ok and bool(same) and all(same)
    return (f"- joint_states + URDF logs give the same events as the TF logs (starts and ends within 5 ms): "
            f"{'; '.join(parts)}: {_met(ok)}")  # fmt: skip
