# ruff: noqa: E501  (tables are wide; en dashes mark "not measured")
"""The fused detector's goals (issues 13 and 23), measured on the physics bench beside `--detector paper`.

    python benchmarks/bench_fused.py [--only clean,patch_one] [--formats mcap,ros1,ros2,csv]
                                     [--out DIR] [--no-results]

Issue 23's goals (slide_goals.py: strict and tolerant F1, slip-time coverage, whole slides, distance and
peak-speed errors per matched slide) come first; they go into RESULTS.md and, compact, into the README,
between the fused-goals markers. Then issue 13's:

Every scenario of vsfs_cli/sim/physics/scenarios.toml is simulated once, written in every format and run
through `vsfs analyze --detector paper` and `--detector fused` (bench_physics.run_one). MCAP and the two
bag formats carry /tf (base -> foot from the encoders; the `*_joints` scenarios /joint_states and the
URDF instead, their scenario's `tf_layout`): the kinematic goals are measured on them. The
CSV log carries what CSV can hold, no TF: the forces-only goal (fused never worse than paper).
Per scenario, over the TF formats (worst of the three) and the CSV:
- event F1 (same leg, overlapping with 50 ms slack), false events on the no-slip cases, median onset
  latency of the found events (bench_physics / sim.physics.score);
- slip speed: RMS of |v| (slip.csv vel_<leg>) minus the truth's contact-point speed over the samples the
  truth labels as sliding and vsfs has in contact; the truth at 10 ms (its velocity averaged over a
  centred 10 ms window, as the fused detector's is: sim.physics.score.PEAK_BAND_S), the raw 1 ms truth
  in brackets;
- kinetic μ: per slipped stance of steps.csv with a mu_kinetic whose foot stands on a low-μ patch (its
  centre of pressure at mid-stance), |mu_kinetic − the patch's μ|; stances that skid on the floor are
  counted apart (their F/T reading at touch-down includes the foot's own deceleration).
The goals table goes into benchmarks/RESULTS.md between the fused-goals markers.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import bench_physics as bp
import numpy as np
import pandas as pd
import slide_goals as sg

from vsfs_cli.sim.physics import simulate_physics
from vsfs_cli.sim.physics.logs import PhysicsSimulation
from vsfs_cli.sim.physics.run import _patches
from vsfs_cli.sim.physics.scenarios import load_scenarios
from vsfs_cli.sim.physics.score import band_speed, on_truth_grid
from vsfs_cli.sim.physics.truth import PERIOD_S, slip_labels, speeds

START, END = "<!-- fused-goals:start -->", "<!-- fused-goals:end -->"
README = bp.HERE.parent / "README.md"
TF_FORMATS = ("mcap", "ros1", "ros2")
MU_TOLERANCE = 0.03


@dataclass(frozen=True)
class Measured:
    run: bp.Run
    speed_rms: float  # m/s, while sliding, against the truth at 10 ms
    speed_rms_raw: float  # m/s, against the truth's 1 ms samples
    mu_errors: tuple[float, ...]  # per slipped stance with a mu_kinetic
    slides: sg.Slides

    @property
    def mu_error(self) -> float:
        return float(np.median(self.mu_errors)) if self.mu_errors else math.nan


def ground_mu(sim: PhysicsSimulation, xy: np.ndarray) -> float:
    """μ of the ground at a world point: the patch it lies on, else the floor."""
    for p in _patches(sim.scenario, sim.reference):
        c, s = math.cos(math.radians(p.yaw_deg)), math.sin(math.radians(p.yaw_deg))
        dx, dy = xy[0] - p.x, xy[1] - p.y
        if abs(c * dx + s * dy) <= p.length / 2 and abs(-s * dx + c * dy) <= p.width / 2:
            return float(p.mu)
    return float(sim.scenario.mu)


def measure(sim: PhysicsSimulation, run: bp.Run) -> Measured:
    table = pd.read_csv(run.slip_csv)
    ns = table["stamp_ns"].to_numpy(np.int64)
    labels = slip_labels(sim.record)
    truth_speed = speeds(sim.record)
    errors, band_errors = [], []
    for i, leg in enumerate(("left", "right")):
        v = np.hypot(table[f"vel_{leg}_x"], table[f"vel_{leg}_y"]).to_numpy()
        contact = table[f"contact_{leg}"].to_numpy(np.float64)
        sp = on_truth_grid(sim.stamp_ns, ns, v)
        ok = labels[i] & np.isfinite(sp) & (on_truth_grid(sim.stamp_ns, ns, contact) > 0.5)
        errors.append(sp[ok] - truth_speed[i][ok])
        band_errors.append(sp[ok] - band_speed(sim.record.point_vel[i], PERIOD_S)[ok])
    e, eb = np.concatenate(errors), np.concatenate(band_errors)
    rms = float(np.sqrt(np.mean(e**2))) if len(e) else math.nan
    rms_band = float(np.sqrt(np.mean(eb**2))) if len(eb) else math.nan
    steps = pd.read_csv(run.slip_csv.with_name(run.slip_csv.name.replace(".slip.csv", ".steps.csv")))
    mu_err = []
    t0 = int(sim.stamp_ns[0])
    for s in steps.itertuples():
        if not (s.slipped and np.isfinite(s.mu_kinetic)):
            continue
        k = int(
            np.clip(
                ((int(s.start_stamp_ns) + int(s.end_stamp_ns)) // 2 - t0) // 1_000_000,
                0,
                len(sim.stamp_ns) - 1,
            )
        )
        i = 0 if s.leg == "left" else 1
        mu = ground_mu(sim, sim.record.cop[i, k, :2])
        if mu < sim.scenario.mu:  # on a patch
            mu_err.append(abs(float(s.mu_kinetic) - mu))
    return Measured(run, rms_band, rms, tuple(mu_err), sg.measure_slides(sim, run))


def _f(x: float, digits: int = 2) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def goals_table(measured: list[Measured], no_slip: set[str], sims: dict[str, PhysicsSimulation]) -> list[str]:
    by = {(m.run.scenario, m.run.fmt, m.run.detector): m for m in measured}
    lines = [
        "| scenario | truth events | paper F1 (TF logs) | fused F1 (TF logs) | false events paper / fused | "
        "onset median ms fused | slip speed RMS cm/s fused, 10 ms (1 ms) | kinetic μ error fused (patch stances) | "
        "forces only (CSV) F1 paper / fused |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, sim in sims.items():
        tf = [f for f in TF_FORMATS if (name, f, "fused") in by]

        def span(det: str, name: str = name, tf: list[str] = tf) -> str:
            vals = [by[name, f, det].run.score.f1 for f in tf]
            lo, hi = min(vals), max(vals)
            return _f(lo) if math.isnan(lo) or abs(hi - lo) < 5e-3 else f"{_f(lo)}–{_f(hi)}"

        false = {d: max(by[name, f, d].run.score.false_events for f in tf) for d in ("paper", "fused")}
        lat = [by[name, f, "fused"].run.score.median_latency_s for f in tf]
        lat = [x for x in lat if not math.isnan(x)]
        rms = max(by[name, f, "fused"].speed_rms for f in tf)
        rms_raw = max(by[name, f, "fused"].speed_rms_raw for f in tf)
        mu = [e for f in tf[:1] for e in by[name, f, "fused"].mu_errors]
        csv = ("csv", "csv")
        forces = (
            f"{_f(by[name, 'csv', 'paper'].run.score.f1)} / {_f(by[name, 'csv', 'fused'].run.score.f1)}"
            if all((name, c, d) in by for c, d in zip(csv, ("paper", "fused"), strict=True))
            else "–"
        )
        tag = " (no slip)" if name in no_slip else ""
        lines.append(
            f"| {name}{tag} | {len(sim.events)} | {span('paper')} | {span('fused')} | {false['paper']} / {false['fused']} | "
            f"{_f(1000 * max(lat), 0) if lat else '–'} | {_f(100 * rms, 1)} ({_f(100 * rms_raw, 1)}) | "
            f"{_f(float(np.median(mu)), 3) if mu else '–'} ({len(mu)}) | {forces} |"
        )
    return lines


def verdicts(measured: list[Measured], no_slip: set[str], twins: list[str]) -> list[str]:
    """Issue 13's verdicts; `twins` (slide_goals.twins: scenarios re-logging another's physics) stay out
    of the pooled slip figures, the no-slip count takes every run."""
    fused_tf = [m for m in measured if m.run.detector == "fused" and m.run.fmt in TF_FORMATS]
    slip = [m for m in fused_tf if m.run.scenario not in no_slip and m.run.scenario not in twins]
    f1 = [m.run.score.f1 for m in slip]
    false = sum(m.run.score.false_events for m in fused_tf if m.run.scenario in no_slip)
    lats = [x for m in slip for x in m.run.score.latencies_s]
    rms = [m.speed_rms for m in slip if not math.isnan(m.speed_rms)]
    raw = [m.speed_rms_raw for m in slip if not math.isnan(m.speed_rms_raw)]
    mu = [e for m in slip if m.run.fmt == "mcap" for e in m.mu_errors]
    by = {(m.run.scenario, m.run.fmt, m.run.detector): m for m in measured}
    worse = [s for (s, f, d) in by if f == "csv" and d == "fused" and (s, f, "paper") in by
             and _worse(by[s, f, "fused"].run.score, by[s, f, "paper"].run.score)]  # fmt: skip
    met = lambda ok: "met" if ok else "NOT met"  # noqa: E731
    left_out = sorted(
        {m.run.scenario for m in fused_tf if m.run.scenario in twins and m.run.scenario not in no_slip}
    )
    return [
        f"- pooled over the TF-format runs of the slip scenarios ({len(slip)} runs)"
        + (
            f", without the re-logged {', '.join(left_out)} (their parents' physics, held to their events on the "
            "same-events line)"
            if left_out
            else ""
        )
        + "; the no-slip count takes every run",
        f"- event F1 >= 0.95 on every slip scenario (TF logs): worst {_f(min(f1))}, "
        f"{sum(v >= 0.95 for v in f1)} of {len(f1)} runs: {met(min(f1) >= 0.95)}",
        f"- no false events on the no-slip cases: {false}: {met(false == 0)}",
        f"- median onset latency <= 20 ms: {_f(1000 * float(np.median(lats)), 0)} ms over {len(lats)} found "
        f"events: {met(float(np.median(lats)) <= 0.02)}",
        f"- slip speed within 2 cm/s RMS while sliding, truth at 10 ms: worst scenario {_f(100 * max(rms), 1)} cm/s, "
        f"median {_f(100 * float(np.median(rms)), 1)} cm/s (raw 1 ms truth: worst {_f(100 * max(raw), 1)}, median "
        f"{_f(100 * float(np.median(raw)), 1)}): {met(max(rms) <= 0.02)}",
        f"- kinetic μ within {MU_TOLERANCE} of the patch's: median error {_f(float(np.median(mu)), 3)}, "
        f"{sum(e <= MU_TOLERANCE for e in mu)} of {len(mu)} slipped patch stances within: "
        f"{met(bool(mu) and float(np.median(mu)) <= MU_TOLERANCE)}",
        f"- forces only (CSV), fused never worse than paper: {'worse on ' + ', '.join(worse) if worse else 'never worse'}: "
        f"{met(not worse)}"
        if any(f == "csv" for (_, f, _) in by)
        else "- forces only (CSV), fused never worse than paper: not measured (no csv format in this run)",
    ]


def _worse(fused: object, paper: object) -> bool:
    f, p = fused.f1, paper.f1  # type: ignore[attr-defined]
    if math.isnan(f) or math.isnan(p):
        return fused.false_events > paper.false_events  # type: ignore[attr-defined]
    return f < p - 1e-9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=Path, default=None, help="default: the scenarios shipped with vsfs")
    ap.add_argument("--only", default="")
    ap.add_argument("--formats", default=",".join(bp.FORMATS))
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--no-results", action="store_true")
    args = ap.parse_args()
    scenarios = load_scenarios(args.scenarios)
    if args.only:
        scenarios = {n: scenarios[n] for n in args.only.split(",")}
    formats = args.formats.split(",")
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out or Path(tmp)
        sims: dict[str, PhysicsSimulation] = {}
        measured: list[Measured] = []
        for name, scn in scenarios.items():
            sims[name] = sim = simulate_physics(scn)
            for fmt in formats:
                for det in ("paper", "fused"):
                    measured.append(measure(sim, bp.run_one(sim, fmt, det, root, True)))
            print(f"{name}: done ({time.perf_counter() - t_start:.0f} s)", flush=True)
        no_slip = {n for n, s in scenarios.items() if not s.expect_slip}
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=bp.HERE).stdout.strip()  # fmt: skip
        slides = [m.slides for m in measured]
        how = (f"`python benchmarks/bench_fused.py --formats {','.join(formats)}` at {commit}, {time.strftime('%Y-%m-%d')}; "
               "one configuration (the defaults) for every scenario. ")  # fmt: skip
        lines = [
            "## The fused detector's goals (issues 13 and 23)",
            "",
            f"{how}Issue 23's goals first. {sg.DEFINITIONS}",
            "",
            *sg.goals_table(slides, scenarios),
            "",
            "Goals (issue 23):",
            "",
            *sg.verdicts(slides, scenarios),
            "- speed, whatever the kinematics source: not measured by this bench (see the robot-log sections)",
            "",
            "Issue 13's goals, same runs (F1 as the range over the TF formats; false events, latency and speed RMS "
            "the worst of them; the forces-only column needs the csv format):",
            "",
            *goals_table(measured, no_slip, sims),
            "",
            *verdicts(measured, no_slip, sg.twins(scenarios)),
        ]
        text = "\n".join(lines)
        print(text)
        if not args.no_results:
            bp.write_between(bp.RESULTS, START, END, text)
            compact = [
                f"{how}{sg.COMPACT_DEFINITIONS}",
                "",
                *sg.goals_table(slides, scenarios, compact=True),
                "",
                *sg.verdicts(slides, scenarios),
            ]
            if not args.only:  # the README shows the whole bench only
                bp.write_between(README, START, END, "\n".join(compact))
            print(f"wrote {bp.RESULTS}" + ("" if args.only else f" and {README}"))


if __name__ == "__main__":
    main()
