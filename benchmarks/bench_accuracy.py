"""Accuracy of the two force splits against the simulator's ground truth.

    python benchmarks/bench_accuracy.py

For each scenario and split: the worst RMSE over the four slip components (N), the injected slips found
(start within 50 ms, right leg), the false events, and the worst start error. This is what chose the
default split (see README, "Force split").
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from vsfs_cli.align.grid import to_grid
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams, RobotParams
from vsfs_cli.readers import read_log
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

SLIPS = (
    InjectedSlip(leg="left", start_s=3.0, duration_s=0.2, force_n=40.0, direction_deg=0.0),
    InjectedSlip(leg="right", start_s=6.2, duration_s=0.25, force_n=35.0, direction_deg=90.0),
    InjectedSlip(leg="left", start_s=8.3, duration_s=0.15, force_n=50.0, direction_deg=180.0),
)
SCENARIOS = {
    "slips": GaitSpec(slips=SLIPS, seed=11),
    "slips, heading 30°": GaitSpec(slips=SLIPS, seed=12, heading_deg=30.0),
    "clean": GaitSpec(seed=13),
    "clean, IMU bias": GaitSpec(seed=14, imu_bias=(0.08, -0.06, 0.02)),
    "clean, 8 steps": GaitSpec(seed=15, steps=8),
}
TOLERANCE_NS = 50_000_000


def score(analysis, truth: pd.DataFrame, events: pd.DataFrame) -> dict[str, float]:
    est = analysis.estimate
    _, i_est, i_truth = np.intersect1d(est.stamp_ns, truth["stamp_ns"].to_numpy(), return_indices=True)
    rmse = 0.0
    for leg in ("left", "right"):
        mine = est.leg(leg).slip[i_est]
        for j, axis in enumerate("xy"):
            err = mine[:, j] - truth[f"slip_{leg}_{axis}"].to_numpy()[i_truth]
            rmse = max(rmse, float(np.sqrt(np.mean(err**2))))
    found, worst = 0, 0.0
    matched = set()
    for _, want in events.iterrows():
        for k, e in enumerate(analysis.events):
            d = abs(e.start_ns - int(want["start_stamp_ns"]))
            if e.leg == want["leg"] and d <= TOLERANCE_NS and k not in matched:
                matched.add(k)
                found += 1
                worst = max(worst, d / 1e6)
                break
    return {
        "worst_rmse_n": rmse,
        "found": found,
        "injected": len(events),
        "false_events": len(analysis.events) - len(matched),
        "worst_start_ms": worst,
    }


def main() -> int:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, spec in SCENARIOS.items():
            log = Path(tmp) / "gait.mcap"
            write_simulation(simulate(spec), log)
            truth = pd.read_csv(log.with_name("gait.truth.csv"))
            events = pd.read_csv(log.with_name("gait.truth_events.csv"))
            sig = to_grid(read_log(log, ChannelParams()), "header")
            robot = RobotParams(mass=spec.mass, com_height=spec.com_height)
            for split in ("fz", "alpha"):
                analysis = analyze_signals(sig, robot, FilterParams(), DetectParams(split=split))
                rows.append({"scenario": name, "split": split, **score(analysis, truth, events)})
    table = pd.DataFrame(rows)
    print(table.to_markdown(index=False, floatfmt=".2f") if _has_tabulate() else table.to_string(index=False))
    return 0


def _has_tabulate() -> bool:
    try:
        import tabulate  # noqa: F401
    except ImportError:
        return False
    return True


if __name__ == "__main__":
    sys.exit(main())
