"""The detector scored against physics: every scenario of vsfs_cli/sim/physics/scenarios.toml, simulated
in MuJoCo (vsfs_cli.sim.physics), written in every log format, analysed by `vsfs analyze`, scored
against the contact-point-velocity truth.

    python benchmarks/bench_physics.py [--detector paper,fused] [--only clean,patch_one]
                                       [--formats mcap,ros1,ros2,csv] [--out DIR] [--no-results]

Per scenario, format and detector: truth and detected events, precision / recall / F1 (same leg,
overlapping with 50 ms slack), the tolerant F1 (sim.physics.score), median and worst onset latency, the
per-sample ROC AUC of the per-leg |F_slip| against the slip label, and the false events. Then, from the
MCAP runs, what |F_slip| does on a sliding foot in single versus double support. Tables are printed and
written into benchmarks/RESULTS.md between the physics-bench markers.

`--detector` is passed to `vsfs analyze` when it has that option; without it only `paper` (today's
detector, §1 of the design) can run, and the others are reported as not available.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from vsfs_cli.sim.physics import simulate_physics, write_physics
from vsfs_cli.sim.physics.logs import PhysicsSimulation
from vsfs_cli.sim.physics.scenarios import load_scenarios
from vsfs_cli.sim.physics.score import (
    TOLERANT_MIN_DISTANCE_M,
    Event,
    EventScore,
    TolerantScore,
    on_truth_grid,
    roc_auc,
    score_events,
    score_tolerant,
)
from vsfs_cli.sim.physics.truth import MIN_DISTANCE_M, TruthEvent, slip_events, slip_labels
from vsfs_cli.writers.atomic import atomic_write

if TYPE_CHECKING:
    from vsfs_cli.api import Result

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "RESULTS.md"
START, END = "<!-- physics-bench:start -->", "<!-- physics-bench:end -->"
# the tolerant F1 requires the truth's own events (>= 3 mm today, never under 2 mm), so it is never stricter
# than the strict F1; detections that meet only smaller slipping runs are neutral (score.py)
TOLERANT_REQUIRED_M = max(TOLERANT_MIN_DISTANCE_M, MIN_DISTANCE_M)
# name -> (sim.logfiles format, file name suffix; "" = a ROS 2 bag directory)
FORMATS = {
    "mcap": ("mcap", ".mcap"),
    "ros1": ("bag", ".bag"),
    "ros2": ("rosbag2-sqlite3", ""),
    "csv": ("csv", ".csv"),
}


@dataclass(frozen=True)
class Run:
    scenario: str
    fmt: str
    detector: str
    score: EventScore
    tolerant: TolerantScore  # truth runs of >= TOLERANT_REQUIRED_M required (score.py)
    auc: float
    analyze_s: float
    slip_csv: Path


def analyze_has_detector() -> bool:
    out = subprocess.run(
        [sys.executable, "-m", "vsfs_cli", "analyze", "--help"], capture_output=True, text=True
    )
    return "--detector" in out.stdout


def read_events(path: Path, t0_ns: int) -> list[Event]:
    """events.csv as score.Events, times from t0_ns; distance and peak speed NaN where it has none."""
    table = pd.read_csv(path)
    nan = pd.Series(math.nan, index=table.index)
    dist, speed = table.get("distance_m", nan), table.get("peak_speed_mps", nan)
    return [
        Event(str(r.leg), (int(r.start_stamp_ns) - t0_ns) / 1e9, (int(r.end_stamp_ns) - t0_ns) / 1e9,
              float(d), float(v))
        for r, d, v in zip(table.itertuples(), dist, speed, strict=True)
    ]  # fmt: skip


def slip_magnitude(slip_csv: Path, truth_ns: np.ndarray) -> np.ndarray:
    """(2, N) |F_slip| per leg on the truth's grid."""
    table = pd.read_csv(
        slip_csv, usecols=["stamp_ns", "slip_left_x", "slip_left_y", "slip_right_x", "slip_right_y"]
    )
    ns = table["stamp_ns"].to_numpy(np.int64)
    return np.stack([
        on_truth_grid(truth_ns, ns, np.hypot(table[f"slip_{leg}_x"], table[f"slip_{leg}_y"]).to_numpy())
        for leg in ("left", "right")
    ])  # fmt: skip


def slide_window(doc: str) -> tuple[argparse.Namespace, PhysicsSimulation, Result]:
    """The per-slide tools' start (touch_rows.py, flight_terms.py): their arguments (scenario, leg,
    start_s, stop_s), the scenario simulated, and its MCAP analysed in process (`--detector fused`)."""
    import vsfs_cli

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("leg", choices=["left", "right"])
    ap.add_argument("start_s", type=float, help="from this time (s since the log's start)")
    ap.add_argument("stop_s", type=float)
    args = ap.parse_args()
    sim = simulate_physics(load_scenarios()[args.scenario])
    with tempfile.TemporaryDirectory() as tmp:
        kind, suffix = FORMATS["mcap"]
        log = Path(tmp) / f"{args.scenario}{suffix}"
        write_physics(sim, log, kind)
        return args, sim, vsfs_cli.analyze(log, detector="fused")


def run_one(sim: PhysicsSimulation, fmt: str, detector: str, root: Path, pass_detector: bool) -> Run:
    kind, suffix = FORMATS[fmt]
    name = sim.scenario.name
    folder = root / name / fmt
    log = folder / (f"{name}{suffix}" if suffix else name)
    write_physics(sim, log, kind)
    out = folder / f"vsfs_{detector}"
    cmd = [sys.executable, "-m", "vsfs_cli", "analyze", str(log), "--out", str(out), "--format", "csv"]
    if pass_detector:
        cmd += ["--detector", detector]
    t = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    elapsed = time.perf_counter() - t
    if done.returncode != 0:
        raise SystemExit(f"vsfs analyze failed on {log}: {done.stderr.strip()}")
    t0 = int(sim.stamp_ns[0])
    truth = truth_events(sim.events)
    detected = read_events(out / f"{log.name if not suffix else log.stem}.events.csv", t0)
    slip_csv = out / f"{log.name if not suffix else log.stem}.slip.csv"
    mag = slip_magnitude(slip_csv, sim.stamp_ns)
    labels = slip_labels(sim.record)
    ok = ~np.isnan(mag)
    runs = truth_events(slip_events(sim.record, min_distance=0.0))
    tolerant = score_tolerant(runs, detected, min_distance=TOLERANT_REQUIRED_M)
    return Run(name, fmt, detector, score_events(truth, detected), tolerant, roc_auc(labels[ok], mag[ok]),
               elapsed, slip_csv)  # fmt: skip


def truth_events(events: Iterable[TruthEvent]) -> list[Event]:
    """Truth events (1 ms sample indices) as score.Events, times from the log's first sample."""
    return [Event(e.leg, e.start / 1000, e.end / 1000, e.distance, e.peak_speed) for e in events]


def _f(x: float, digits: int = 2) -> str:
    return "-" if math.isnan(x) else f"{x:.{digits}f}"


def _ms(x: float) -> str:
    return "-" if math.isnan(x) else f"{x * 1000:.0f}"


def _row(*cells: object) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _header(*names: str) -> list[str]:
    return [_row(*names), _row(*["---"] * len(names))]


def scenario_table(sims: dict[str, PhysicsSimulation]) -> list[str]:
    lines = _header("scenario", "simulated s", "generated s", "fell", "truth events (single/double)",
                    "longest slide mm", "total slide mm L / R")  # fmt: skip
    for name, sim in sims.items():
        ev = sim.events
        total = {leg: 1000 * sum(e.distance for e in ev if e.leg == leg) for leg in ("left", "right")}
        single = sum(e.phase == "single" for e in ev)
        longest = 1000 * max((e.distance for e in ev), default=0)
        lines.append(
            _row(
                name,
                f"{sim.scenario.duration_s:.1f}",
                f"{sim.generation_s:.1f}",
                "yes" if sim.record.fell else "no",
                f"{len(ev)} ({single}/{len(ev) - single})",
                f"{longest:.1f}",
                f"{total['left']:.0f} / {total['right']:.0f}",
            )
        )
    return lines


def detector_table(runs: list[Run], detector: str, no_slip: set[str], twins: Iterable[str] = ()) -> list[str]:
    """Per-run rows, then the pooled scores; `twins` (scenarios re-logging another's physics: the
    *_joints ones, `same_events_as`) are left out of the pooled precision, recall, F1 and AUC, whose
    slides they would count twice; the no-slip count takes every run."""
    lines = [f"Detector `{detector}`:", ""]
    lines += _header("scenario", "format", "truth", "detected", "precision", "recall", "F1", "tolerant F1",
                     "onset median / worst ms", "AUC", "false events", "analyze s")  # fmt: skip
    for r in (r for r in runs if r.detector == detector):
        s = r.score
        name = r.scenario + (" (no slip)" if r.scenario in no_slip else "")
        onset = f"{_ms(s.median_latency_s)} / {_ms(s.worst_latency_s)}"
        lines.append(
            _row(
                name,
                r.fmt,
                s.truth,
                s.detected,
                _f(s.precision),
                _f(s.recall),
                _f(s.f1),
                _f(r.tolerant.score.f1),
                onset,
                _f(r.auc),
                s.false_events,
                f"{r.analyze_s:.1f}",
            )
        )
    mine = [r for r in runs if r.detector == detector]
    twins = sorted(set(twins))
    once = [r for r in mine if r.scenario not in twins]
    if mine:
        tp = sum(r.score.true_positives for r in once)
        det = sum(r.score.detected for r in once)
        found = sum(r.score.found for r in once)
        truth = sum(r.score.truth for r in once)
        p = tp / det if det else math.nan
        rc = found / truth if truth else math.nan
        f1 = 2 * p * rc / (p + rc) if det and truth and p + rc > 0 else math.nan
        aucs = [r.auc for r in once if not math.isnan(r.auc)]
        false_no_slip = sum(r.score.detected for r in mine if r.scenario in no_slip)
        median_auc = _f(float(np.median(aucs)) if aucs else math.nan)
        no_slip_runs = sum(1 for r in mine if r.scenario in no_slip)
        left_out = (f" (without the {len(mine) - len(once)} runs of {', '.join(twins)}, which re-log another"
                    " scenario's physics)" if len(once) < len(mine) else "")  # fmt: skip
        pooled = (
            f"All {len(once)} runs pooled{left_out}: "
            f"precision {_f(p)}, recall {_f(rc)}, F1 {_f(f1)}, median AUC {median_auc}, "
            f"events on the no-slip cases {false_no_slip} (over {no_slip_runs} runs)."
        )
        lines += ["", pooled]
    return lines


def phase_table(runs: list[Run], sims: dict[str, PhysicsSimulation], detector: str) -> list[str]:
    """|F_slip| of a foot while it slides, in single vs double support, against the same support phase
    without any slip (MCAP runs of the slip scenarios)."""
    groups: dict[str, list[np.ndarray]] = {k: [] for k in ("slide_single", "slide_double", "other_double",
                                                           "still_single", "still_double")}  # fmt: skip
    found = {"single": [0, 0], "double": [0, 0]}
    for r in runs:
        if r.detector != detector or r.fmt != "mcap":
            continue
        sim = sims[r.scenario]
        rec = sim.record
        mag = slip_magnitude(r.slip_csv, sim.stamp_ns)
        labels = slip_labels(rec)
        contact = rec.contact.T > 0
        double = contact[0] & contact[1]
        any_slip = labels[0] | labels[1]
        for i in (0, 1):
            groups["slide_single"].append(mag[i][labels[i] & ~double])
            groups["slide_double"].append(mag[i][labels[i] & double])
            groups["other_double"].append(mag[1 - i][labels[i] & double & ~labels[1 - i]])
            groups["still_single"].append(mag[i][contact[i] & ~double & ~any_slip])
            groups["still_double"].append(mag[i][double & ~any_slip])
        detected = read_events(
            r.slip_csv.with_name(r.slip_csv.name.replace(".slip.csv", ".events.csv")), int(sim.stamp_ns[0])
        )
        for e in sim.events:
            hit = any(
                d.leg == e.leg and d.start_s - 0.05 <= e.end / 1000 and e.start / 1000 - 0.05 <= d.end_s
                for d in detected
            )
            found[e.phase][0] += int(hit)
            found[e.phase][1] += 1
    names = {
        "slide_single": "the sliding foot, single support",
        "slide_double": "the sliding foot, double support",
        "other_double": "the other (still) foot while one slides in double support",
        "still_single": "stance foot, single support, no slip anywhere",
        "still_double": "either foot, double support, no slip anywhere",
    }
    lines = [f"|F_slip| (N) on the 1 ms truth grid, detector `{detector}`, MCAP runs, all scenarios:", "",
             "| samples | n | median | 90th pct |", "|---|---|---|---|"]  # fmt: skip
    for key, label in names.items():
        v = np.concatenate(groups[key]) if groups[key] else np.zeros(0)
        v = v[~np.isnan(v)]
        med = float(np.median(v)) if len(v) else math.nan
        p90 = float(np.percentile(v, 90)) if len(v) else math.nan
        lines.append(f"| {label} | {len(v)} | {_f(med, 1)} | {_f(p90, 1)} |")
    for phase, (hit, total) in found.items():
        lines.append("")
        lines.append(f"Truth events starting in {phase} support found: {hit} of {total}.")
    return lines


def write_between(path: Path, start: str, end: str, text: str) -> None:
    """Replace what lies between the markers in `path` (appended when they are missing), atomically."""
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    block = f"{start}\n{text}\n{end}"
    if start in old and end in old:
        new = old[: old.index(start)] + block + old[old.index(end) + len(end) :]
    else:
        new = old.rstrip("\n") + "\n\n" + block + "\n"
    with atomic_write(path, encoding="utf-8") as f:
        f.write(new)


def write_results(text: str) -> None:
    write_between(RESULTS, START, END, text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=Path, default=None, help="default: the scenarios shipped with vsfs")
    ap.add_argument("--only", default="", help="comma-separated scenario names (default: all)")
    ap.add_argument("--formats", default=",".join(FORMATS))
    ap.add_argument("--detector", default="paper", help="comma-separated: paper, fused")
    ap.add_argument(
        "--out", type=Path, default=None, help="keep the logs and results here (default: a temp dir)"
    )
    ap.add_argument("--no-results", action="store_true", help="do not write benchmarks/RESULTS.md")
    args = ap.parse_args()
    scenarios = load_scenarios(args.scenarios)
    if args.only:
        wanted = args.only.split(",")
        missing = [n for n in wanted if n not in scenarios]
        if missing:
            raise SystemExit(
                f"no scenario {', '.join(missing)} in {args.scenarios or 'the scenarios shipped with vsfs'};"
                f" have {', '.join(scenarios)}"
            )
        scenarios = {n: scenarios[n] for n in wanted}
    formats = args.formats.split(",")
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise SystemExit(f"unknown format {', '.join(bad)}; use any of {', '.join(FORMATS)}")
    detectors = args.detector.split(",")
    has_flag = analyze_has_detector()
    runnable = [d for d in detectors if has_flag or d == "paper"]
    skipped = [d for d in detectors if d not in runnable]
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out or Path(tmp)
        sims: dict[str, PhysicsSimulation] = {}
        runs: list[Run] = []
        for name, scn in scenarios.items():
            sims[name] = simulate_physics(scn)
            sim = sims[name]
            print(
                f"{name}: simulated in {sim.generation_s:.1f} s, {len(sim.events)} truth events", flush=True
            )
            for fmt in formats:
                for det in runnable:
                    runs.append(run_one(sims[name], fmt, det, root, has_flag))
        no_slip = {n for n, s in scenarios.items() if not s.expect_slip}
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=HERE
        ).stdout.strip()
        lines = [
            "## Physics bench (issue 12): the detector against MuJoCo slips",
            "",
            f"`python benchmarks/bench_physics.py --detector {','.join(detectors)}` at "
            f"{commit or 'this checkout'}, {time.strftime('%Y-%m-%d')}; formats {', '.join(formats)}. "
            "Truth: a foot slips while in contact and its contact point moves faster than 2 cm/s; events "
            "join gaps < 30 ms and travel >= 3 mm. A detection matches a truth event on the same leg "
            "overlapping it with 50 ms slack. AUC: per-sample ROC AUC of |F_slip| per leg "
            "against the label, both legs pooled.",
            "",
            "Scenarios:",
            "",
            *scenario_table(sims),
            "",
        ]
        for det in runnable:
            twins = [n for n, s in scenarios.items() if s.same_events_as]
            lines += [*detector_table(runs, det, no_slip, twins), "", *phase_table(runs, sims, det), ""]
        for det in skipped:
            lines += [
                f"Detector `{det}`: not run (`vsfs analyze` has no --detector option in this checkout).",
                "",
            ]
        text = "\n".join(lines)
        print(text)
        if not args.no_results:
            write_results(text)
            print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
