"""The base-velocity smoother (core/motion.py) against its oracle, the Kalman filter + RTS smoother as
plain loops (tests/core/motion_reference.py), on the smoother's real inputs from logs (issue 20).

    python benchmarks/bench_smoother.py                      # the bench's 5-minute TF log
    python benchmarks/bench_smoother.py LOG...               # these logs (e.g. physics scenarios)
    python benchmarks/bench_smoother.py --events LOG...      # also: the events with either smoother

Each log is analysed once (auto detector: fused with kinematics) while the smoother's arguments are
recorded, segment by segment; both smoothers then run on them. Reported per log: knots, passes, time
per pass and total of each (best of --repeat), and the largest difference of the estimates (m/s for
v, m/s² for b). --events analyses the log again with the oracle in place and compares the events.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "core"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import motion_reference  # noqa: E402

import vsfs_cli  # noqa: E402
from vsfs_cli.core import motion  # noqa: E402


def recorded_inputs(log: Path) -> tuple[list[tuple[Any, ...]], Any]:
    """The smoother's arguments of every segment of `log`, and the analysis' events."""
    calls: list[tuple[Any, ...]] = []
    production = motion._robust_smooth

    def record(*args: Any) -> Any:
        calls.append(args)
        return production(*args)

    motion._robust_smooth = record
    try:
        result = vsfs_cli.analyze(log)
    finally:
        motion._robust_smooth = production
    return calls, result.events


def timed(fn: Any, args: tuple[Any, ...], repeat: int, passes: list[int]) -> tuple[Any, float]:
    """fn(*args) best of `repeat`, counting the passes it makes (the last run's) into passes[0]."""
    best, out = float("inf"), None
    for _ in range(repeat):
        passes[0] = 0
        t = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t)
    return out, best


def counting(module: Any, name: str, passes: list[int]) -> Any:
    inner = getattr(module, name)

    def wrapper(*args: Any) -> Any:
        passes[0] += 1
        return inner(*args)

    setattr(module, name, wrapper)
    return inner


def compare(log: Path, repeat: int, events: bool) -> None:
    calls, ev = recorded_inputs(log)
    motion._pass(*calls[0][:2], calls[0][2].astype(float), *calls[0][3:])  # scipy imported before timing
    knots = passes_new = passes_ref = 0
    t_new = t_ref = dv = db = 0.0
    count = [0]
    for args in calls:
        knots += len(args[0])
        inner = counting(motion, "_pass", count)
        try:
            (x_new, _), t = timed(motion._robust_smooth, args, repeat, count)
        finally:
            motion._pass = inner
        t_new, passes_new = t_new + t, passes_new + count[0]
        inner = counting(motion_reference, "pass_reference", count)
        try:
            (x_ref, _), t = timed(motion_reference.robust_smooth_reference, args, 1, count)
        finally:
            motion_reference.pass_reference = inner
        t_ref, passes_ref = t_ref + t, passes_ref + count[0]
        dv = max(dv, float(np.abs(x_new[:, :3] - x_ref[:, :3]).max()))
        db = max(db, float(np.abs(x_new[:, 3:] - x_ref[:, 3:]).max()))
    print(
        f"{log.name}: {len(calls)} segment(s), {knots} knots; one solve: {passes_new} passes, "
        f"{1e3 * t_new / passes_new:.2f} ms/pass, {t_new:.3f} s; loops {passes_ref} passes, "
        f"{1e3 * t_ref / passes_ref:.1f} ms/pass, {t_ref:.2f} s; max |dv| {dv:.1e} m/s, |db| {db:.1e} m/s2",
        flush=True,
    )
    if events:
        production = motion._robust_smooth
        motion._robust_smooth = motion_reference.robust_smooth_reference
        try:
            ev_ref = vsfs_cli.analyze(log).events
        finally:
            motion._robust_smooth = production
        same = ev.equals(ev_ref)
        print(f"    events: {len(ev)}, identical with the oracle: {same}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("logs", nargs="*", type=Path)
    ap.add_argument("--work", type=Path, default=Path("/tmp/vsfs_bench"))
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--events", action="store_true")
    args = ap.parse_args()
    logs = args.logs
    if not logs:
        import bench_analyze

        args.work.mkdir(parents=True, exist_ok=True)
        logs = [bench_analyze.make_tf_mcap(args.work, args.minutes)]
    for log in logs:
        compare(log, args.repeat, args.events)


if __name__ == "__main__":
    main()
