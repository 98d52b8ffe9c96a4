"""What the fused detector adds over the paper's, stage by stage, in one process (issue 20):

    python benchmarks/bench_stages.py LOG [--repeat 3]

The log is read once per detector; then `--repeat` rounds of align (to_grid) and core (analyze_signals),
each stage's CPU time (time.process_time, cumulative: a stage's time includes the stages it calls)
summed per round and its least over the rounds kept. CPU, not wall: on a machine shared with others the
wall times scatter by more than the stages' differences. Run it with PYTHONPATH set to another tree (e.g.
`git archive main` extracted) for that tree's figures.
"""

from __future__ import annotations

import argparse
import collections
import importlib
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

STAGES = [  # (module, function): the fused-only stages and the shared ones they sit beside
    ("vsfs_cli.align.grid", "_kinematics"),
    ("vsfs_cli.align.grid", "_without_tf_lag"),
    ("vsfs_cli.align.grid", "world_feet"),
    ("vsfs_cli.align.kinematics", "_leg_points"),
    ("vsfs_cli.align.kinematics", "_material_rows"),
    ("vsfs_cli.align.lag", "estimate_lag"),
    ("vsfs_cli.core.fused", "fuse"),
    ("vsfs_cli.core.fused", "_velocities"),
    ("vsfs_cli.core.fused", "relative_velocities"),
    ("vsfs_cli.core.fused", "estimate_motion"),
    ("vsfs_cli.core.fused", "row_noise"),
    ("vsfs_cli.core.motion", "_robust_smooth"),
    ("vsfs_cli.core.motion", "_pass"),
    ("vsfs_cli.core.motion", "velocity_variance"),
    ("vsfs_cli.core.fused", "measure_floors"),
    ("vsfs_cli.core.fused", "held_ranges"),
    ("vsfs_cli.core.fused", "_score_events"),
    ("vsfs_cli.core.fused", "stance_steps"),
]


def _timed(spent: dict[str, float], key: str, f: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t = time.process_time()
        try:
            return f(*args, **kwargs)
        finally:
            spent[key] += time.process_time() - t

    return wrapper


def stages(log: Path, repeat: int) -> dict[str, dict[str, float]]:
    """{detector: {stage: least CPU s over the rounds}} for fused and paper."""
    from vsfs_cli.config.options import Options
    from vsfs_cli.engine.compute import _analyze_signals, _to_grid, resolve_config
    from vsfs_cli.engine.read import read_and_hash

    spent: dict[str, float] = collections.defaultdict(float)
    for mod, name in STAGES:
        module = importlib.import_module(mod)
        setattr(module, name, _timed(spent, f"{mod.rsplit('.', 1)[-1]}.{name}", getattr(module, name)))
    out: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_stages_") as tmp:
        for detector in ("fused", "paper"):
            config = resolve_config(log, Options(out_dir=Path(tmp), formats=("csv",), detector=detector))
            raw, _ = read_and_hash(log, config.channels, None, None)
            robot = config.robot_params(raw.metadata, log=str(log))
            best: dict[str, float] = {}
            for _ in range(repeat):
                spent.clear()
                t = time.process_time()
                sig = _to_grid([raw], config.channels, robot.ft_sensor_height, config.detect.tries_kinematics)
                spent["align"] = time.process_time() - t
                t = time.process_time()
                _analyze_signals(sig, robot, config.filter, config.detect)
                spent["core"] = time.process_time() - t
                spent["align + core"] = spent["align"] + spent["core"]
                for k, v in spent.items():
                    best[k] = min(best.get(k, v), v)
            out[detector] = best
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    got = stages(args.log, args.repeat)
    fused, paper = got["fused"], got["paper"]
    print("| stage | fused CPU s | paper CPU s |")
    print("|---|---|---|")
    for key in [
        "align",
        "core",
        "align + core",
        *(k for k in fused if k not in ("align", "core", "align + core")),
    ]:
        print(f"| {key} | {fused.get(key, 0.0):.3f} | {f'{paper[key]:.3f}' if key in paper else '-'} |")
    print(f"| fused minus paper (align + core) | {fused['align + core'] - paper['align + core']:.3f} | |")


if __name__ == "__main__":
    main()
