# ruff: noqa: E501  (one line per slide)
"""Where each matched slide's peak-speed error comes from (issue 23 item 5), per slide of the named scenarios.

    python benchmarks/peak_breakdown.py patch_one patch_single fast light imperfect_tf200_slip [--out DIR]

Each scenario is simulated once, written as MCAP and analysed in process (`--detector fused`). Truth
events and the detections that match them are grouped as in sim.physics.score.slide_errors; per group:
- the truth's peak at 10 ms (score.band_speed, its largest value over the slipping samples) and where
  it is in its foot's contact: `td+K` K ms after the touch-down, `lo-K` K ms before the lift-off (the
  truth's contact: the floor pushing with > 1 % of the weight), `AIR` off the ground; the load there
  (truth F_z / m·g) and the estimate's speed on that row;
- the detection's reported peak, the row it was taken on (the row of the event whose estimated speed
  equals it), where that row is in the truth's contact and the truth's 10 ms speed there;
- the error, detected minus truth. A peak on an `AIR` row is the event's extent; an error where both
  peaks are on one row is the velocity's.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import bench_physics as bp
import numpy as np
import pandas as pd

import vsfs_cli
from vsfs_cli.sim.physics import simulate_physics, write_physics
from vsfs_cli.sim.physics.logs import PhysicsSimulation
from vsfs_cli.sim.physics.scenarios import load_scenarios
from vsfs_cli.sim.physics.score import band_speed, on_truth_grid
from vsfs_cli.sim.physics.truth import PERIOD_S, TruthEvent, slip_labels

LEGS = ("left", "right")
SLACK_MS = 50  # score.SLACK_S on the 1 ms truth grid


def _where(contact: np.ndarray, k: int) -> str:
    """Row k's place in its contact run: td+K / lo-K, or AIR."""
    if not contact[k]:
        return "AIR"
    a = k - int(np.argmin(contact[k::-1])) + 1 if not contact[: k + 1].all() else 0
    rest = contact[k:]
    b = k + (int(np.argmin(rest)) if not rest.all() else len(rest))
    return f"td+{k - a}/lo-{b - k}"


def _groups(
    truth: list[TruthEvent], detected: list[tuple[str, int, int, float]]
) -> list[tuple[list[TruthEvent], list[tuple[str, int, int, float]]]]:
    """Truth events and the detections (leg, first row, row after the last, peak) matching them, as score.slide_errors groups them."""
    group = list(range(len(truth)))

    def root(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    def hit(d: tuple[str, int, int, float], t: TruthEvent) -> bool:
        return d[0] == t.leg and d[1] - SLACK_MS <= t.end and t.start - SLACK_MS <= d[2]

    hits = [[i for i, t in enumerate(truth) if hit(d, t)] for d in detected]
    for h in hits:
        for i in h[1:]:
            group[root(i)] = root(h[0])
    members: dict[int, tuple[list[TruthEvent], list[tuple[str, int, int, float]]]] = {}
    for i, t in enumerate(truth):
        members.setdefault(root(i), ([], []))[0].append(t)
    for d, h in zip(detected, hits, strict=True):
        if h:
            members[root(h[0])][1].append(d)
    return list(members.values())


def breakdown(sim: PhysicsSimulation, log: Path) -> list[tuple[str, float]]:
    """Print one line per matched group; return (leg, error m/s) per group."""
    r = vsfs_cli.analyze(log, detector="fused")
    slip, events = r.slip, r.events
    ns = slip["stamp_ns"].to_numpy(np.int64)
    t0, rec = int(sim.stamp_ns[0]), sim.record
    labels = slip_labels(rec)
    weight = sim.spec.mass * 9.81
    speed = [
        on_truth_grid(sim.stamp_ns, ns, np.hypot(slip[f"vel_{leg}_x"], slip[f"vel_{leg}_y"]).to_numpy())
        for leg in LEGS
    ]
    band = [band_speed(rec.point_vel[i], PERIOD_S) for i in range(2)]
    detected = [(str(e.leg), int((e.start_stamp_ns - t0) // 1_000_000), int((e.end_stamp_ns - t0) // 1_000_000) + 1, float(e.peak_speed_mps))
                for e in events.itertuples()]  # fmt: skip
    out = []
    for ts, ds in _groups(list(sim.events), detected):
        if not ds:
            continue
        i = LEGS.index(ts[0].leg)
        contact, fz = rec.contact[:, i] > 0, rec.grf[i, :, 2] / weight
        slipping = [(k, band[i][k]) for t in ts for k in range(t.start, t.end) if labels[i, k]]
        kt, peak_t = max(slipping, key=lambda x: x[1])
        leg, a, b, peak_d = max(ds, key=lambda d: d[3])
        rows = np.arange(a, b)
        kd = int(rows[np.argmin(np.abs(speed[i][a:b] - peak_d))])  # the row the reported peak was taken on
        err = peak_d - peak_t
        slides = "+".join(f"{t.start / 1000:.3f}({1000 * t.distance:.0f} mm)" for t in ts)
        print(f"  {leg[0]} {slides}: error {100 * err:+5.1f} cm/s | truth {peak_t:.3f} at {kt / 1000:.3f} {_where(contact, kt)} "
              f"F_z {fz[kt]:.2f} W, estimate there {speed[i][kt]:.3f} | detected {peak_d:.3f} at {kd / 1000:.3f} "
              f"{_where(contact, kd)}, truth there {band[i][kd]:.3f}")  # fmt: skip
        out.append((leg, err))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--out", type=Path, default=None, help="where the logs go (default: a temporary folder)")
    args = ap.parse_args()
    scenarios = load_scenarios()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out or Path(tmp)
        errors = []
        for name in args.scenarios:
            sim = simulate_physics(scenarios[name])
            kind, suffix = bp.FORMATS["mcap"]
            log = root / name / f"{name}{suffix}"
            log.parent.mkdir(parents=True, exist_ok=True)
            write_physics(sim, log, kind)
            print(f"{name}:")
            mine = breakdown(sim, log)
            errors += [(name, e) for _, e in mine]
            if mine:
                e = np.array([x for _, x in mine])
                print(
                    f"  peak-speed RMS {100 * np.sqrt(np.mean(e**2)):.2f} cm/s over {len(e)} (mean {100 * e.mean():+.2f})"
                )
        table = pd.DataFrame(errors, columns=["scenario", "error"])
        e = table["error"].to_numpy()
        print(f"all: peak-speed RMS {100 * np.sqrt(np.mean(e**2)):.3f} cm/s over {len(e)} slides")


if __name__ == "__main__":
    main()
