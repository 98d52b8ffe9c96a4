"""The fused detector's two threads on a loaded machine: each thread's own CPU time (time.thread_time)
per stage, and the wall time they would take on two idle cores (issue 20, branch ratio5).

    python benchmarks/bench_threads.py LOG [--repeat 5]

On a machine shared with others the wall time says little of what a second core buys (both cores are
busy anyway), while each thread's CPU time does not depend on who else runs. In process, on the grid
made once, the fused core (analyze_signals) `--repeat` times; per round:
- pre: the pipeline thread's CPU up to `_estimate` (the world acceleration, contact, bias lock);
- main to wait: its CPU when it takes the smoother's result (the paper's stages, the rows' noise and
  fuse's force-only terms before it), from the round's start;
- relative, smoother: the pool thread's tasks (fused.relative_motion, then the smoother after it);
- tail: the pipeline thread's CPU from the smoother's result to fuse's end, plus, per `_per_foot` and
  the held feet's motion, what the pool's half took beyond the pipeline's (its wait);
- two cores: max(main to wait, max(relative, pre) + smoother) + tail.
Align (to_grid): the pipeline thread's CPU, plus what the TF's lag on the pool took beyond the wrenches'
turn and the sensors' heights beside it. Run with PYTHONPATH set to another tree (`git archive main`
extracted) for that tree's figures: a tree without the pool's stages is modelled as main was (the
velocities as one task beside the paper's stages, the rest serial).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def _marked(ev: dict[str, tuple[bool, float]], name: str, f: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        ev[name + ">"] = (threading.current_thread() is threading.main_thread(), time.thread_time())
        try:
            return f(*args, **kwargs)
        finally:
            ev[name + "<"] = (threading.current_thread() is threading.main_thread(), time.thread_time())

    return wrapper


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("log", type=Path)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    import vsfs_cli.align.grid as grid
    import vsfs_cli.core.fused as fused
    import vsfs_cli.core.pipeline as pipeline
    from vsfs_cli.config.options import Options
    from vsfs_cli.engine.compute import _analyze_signals, _to_grid, resolve_config
    from vsfs_cli.engine.read import read_and_hash

    ev: dict[str, tuple[bool, float]] = {}
    waits: list[float] = []
    new = hasattr(pipeline, "relative_motion")
    if new:
        pipeline.relative_motion = _marked(ev, "rel", pipeline.relative_motion)  # type: ignore[attr-defined]
        pipeline._velocities_after = _marked(ev, "mot", pipeline._velocities_after)  # type: ignore[attr-defined]
        pipeline.with_row_noise = _marked(ev, "got", pipeline.with_row_noise)  # type: ignore[attr-defined]
        fused._held_motion = _marked(ev, "held", fused._held_motion)  # type: ignore[attr-defined]
        fused.measure_floors = _marked(ev, "floors", fused.measure_floors)
        per_foot = fused._per_foot  # type: ignore[attr-defined]

        def timed_feet(pool: Any, fn: Callable[[int], Any]) -> list[Any]:
            spent: dict[int, float] = {}

            def each(j: int) -> Any:
                t = time.thread_time()
                try:
                    return fn(j)
                finally:
                    spent[j] = time.thread_time() - t

            out = per_foot(pool, each)
            waits.append(max(0.0, spent[1] - spent[0]))
            return list(out)

        fused._per_foot = timed_feet  # type: ignore[attr-defined]
    else:
        pipeline.contact_velocities = _marked(ev, "mot", pipeline.contact_velocities)
    pipeline._estimate = _marked(ev, "est", pipeline._estimate)
    pipeline.fuse = _marked(ev, "fuse", pipeline.fuse)
    side: dict[str, tuple[bool, float]] = {}
    for name in ("_without_tf_lag", "world_feet", "tf_sensor_heights"):
        setattr(grid, name, _marked(side, name, getattr(grid, name)))

    with tempfile.TemporaryDirectory(prefix="bench_threads_") as tmp:
        config = resolve_config(args.log, Options(out_dir=Path(tmp), formats=("csv",), detector="fused"))
        raw, _ = read_and_hash(args.log, config.channels, None, None)
        robot = config.robot_params(raw.metadata, log=str(args.log))
        aligns = []
        for _ in range(args.repeat):
            side.clear()
            t0 = time.thread_time()
            sig = _to_grid([raw], config.channels, robot.ft_sensor_height, config.detect.tries_kinematics)
            main_cpu = time.thread_time() - t0

            def took(name: str) -> float:
                return side[name + "<"][1] - side[name + ">"][1]

            beside = not side["_without_tf_lag>"][0]
            lag_over = took("_without_tf_lag") - took("world_feet") - took("tf_sensor_heights")
            aligns.append(main_cpu + (max(0.0, lag_over) if beside else 0.0))
        rows = []
        for _ in range(args.repeat):
            ev.clear()
            waits.clear()
            t0 = time.thread_time()
            _analyze_signals(sig, robot, config.filter, config.detect)
            e = {k: v[1] - (t0 if v[0] else 0.0) for k, v in ev.items()}
            pre, smoother = e["est>"], e["mot<"] - e["mot>"]
            if new:
                relative = e["rel<"] - e["rel>"]
                wait_at = e["got>"]
                tail = e["fuse<"] - wait_at + sum(waits)
                tail += max(0.0, (e["held<"] - e["held>"]) - (e["floors<"] - e["floors>"]))
                two = max(wait_at, max(relative, pre) + smoother) + tail
            else:
                relative, wait_at = 0.0, e["fuse>"]
                tail = e["fuse<"] - e["fuse>"]
                two = max(wait_at, pre + smoother) + tail
            rows.append((two, pre, wait_at, relative, smoother, tail))
    rows.sort()
    print(f"{args.log}: core, CPU s per thread (best {min(3, len(rows))} of {len(rows)} by two-core wall)")
    print("| two cores | pre | main to wait | relative | smoother | tail |")
    print("|---|---|---|---|---|---|")
    for r in rows[:3]:
        print("| " + " | ".join(f"{x:.3f}" for x in r) + " |")
    print(f"median two-core core {statistics.median(r[0] for r in rows):.3f} s; "
          f"align two-core min {min(aligns):.3f}, median {statistics.median(aligns):.3f} s")  # fmt: skip


if __name__ == "__main__":
    main()
