"""Batch scaling: wall time of `vsfs batch` over 40 simulated logs, 1 and 2 local jobs and a 2-worker
local Dask cluster (127.0.0.1 only, no dashboard).

    python benchmarks/bench_batch.py                 # print the table
    python benchmarks/bench_batch.py --record        # and replace the "## Batch scaling" section of
                                                     # benchmarks/RESULTS.md (other sections are kept)

Each configuration analyses every log from scratch (--force into a fresh output directory); a final
row shows the cost of a second, fully up-to-date run (hashing the inputs and reading the stamps only).
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vsfs_cli.batch.execute import execute  # noqa: E402
from vsfs_cli.config.options import Options  # noqa: E402
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip  # noqa: E402
from vsfs_cli.sim.lipm import simulate  # noqa: E402
from vsfs_cli.sim.logfiles import write_simulation  # noqa: E402

HEADING = "## Batch scaling"


def make_logs(root: Path, n: int, steps: int) -> float:
    """n simulated walks, half MCAP and half CSV, in 4 folders; returns the total log duration in s."""
    total = 0.0
    for i in range(n):
        slips = (InjectedSlip("left", 2.0, 0.2, 60.0),) if i % 2 == 0 else ()
        spec = GaitSpec(steps=steps, stand_start=0.5, stand_end=0.5, slips=slips, seed=i)
        suffix = ".mcap" if i % 2 == 0 else ".csv"
        write_simulation(simulate(spec), root / f"robot_{i % 4}" / f"walk_{i:02d}{suffix}")
        total += spec.duration_s
    return total


REPEAT = 3


def timed(label: str, logs: Path, out: Path, **kw: object) -> tuple[str, float, float, int]:
    """(label, first run, best of the others, skipped). The first run pays for starting the workers
    and their imports, as one `vsfs batch` command does; the best of the others is the least
    disturbed measurement of the analysis itself (the machine may be shared)."""
    walls = []
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        result = execute([logs], out, Options(), show_progress=False, **kw)  # type: ignore[arg-type]
        walls.append(time.perf_counter() - t0)
        if result.failed:
            bad = next(r for r in result.rows if r["status"] != "ok")
            raise SystemExit(
                f"bench: {label}: {result.failed} logs failed, e.g. {bad['log']}: {bad['error']}"
            )
    print(f"  {label}: " + ", ".join(f"{w:.2f}" for w in walls) + " s", file=sys.stderr)
    return label, walls[0], min(walls[1:] or walls), result.skipped


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--logs", type=int, default=40)
    parser.add_argument("--steps", type=int, default=12, help="steps per simulated walk (12: a 19 s log)")
    parser.add_argument("--record", action="store_true", help="write the table into benchmarks/RESULTS.md")
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument(
        "--repeat", type=int, default=REPEAT, help="runs per configuration; the best is shown"
    )
    args = parser.parse_args()
    globals()["REPEAT"] = max(1, args.repeat)
    load_before = os.getloadavg()[0]

    with tempfile.TemporaryDirectory(prefix="vsfs-bench-") as tmp:
        work = Path(tmp)
        t0 = time.perf_counter()
        total_s = make_logs(work / "logs", args.logs, args.steps)
        gen = time.perf_counter() - t0
        rows = [
            timed("local, --jobs 1", work / "logs", work / "out1", jobs=1, force=True),
            timed("local, --jobs 2", work / "logs", work / "out2", jobs=2, force=True),
        ]
        if not args.no_dask:
            from distributed import LocalCluster

            with LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=None, worker_dashboard_address=None,
            ) as cluster:  # fmt: skip
                rows.append(timed("Dask LocalCluster, 2 workers", work / "logs", work / "out3",
                                  scheduler=cluster.scheduler_address, force=True))  # fmt: skip
        rows.append(timed("local, --jobs 2, all up to date", work / "logs", work / "out2", jobs=2))

    cold, warm = rows[0][1], rows[0][2]
    lines = [
        f"{args.logs} simulated logs ({total_s / args.logs:.1f} s of walking each, 1 kHz IMU and F/T, "
        f"half MCAP, half CSV; generated in {gen:.1f} s), `--format csv`. "
        f"Machine: {os.cpu_count()} cores, Python {platform.python_version()}, {platform.machine()}; "
        f"1-min load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after (a shared machine "
        f"inflates and scatters the times). {REPEAT} runs each; speed-ups against 1 local job.",
        "",
        "| run | first run, s | speed-up | best of the others, s | logs/s | speed-up | skipped |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    lines += [
        f"| {label} | {first:.2f} | {cold / first:.2f}x | {best:.2f} | {args.logs / best:.1f}"
        f" | {warm / best:.2f}x | {skipped} |"
        for label, first, best, skipped in rows
    ]
    if max(load_before, os.getloadavg()[0]) > (os.cpu_count() or 1):
        lines += [
            "",
            "The machine was busy with other work (load average above its core count), so a second job or "
            "worker found little free CPU: these speed-ups are a lower bound, not the scaling of an idle "
            "machine. Rerun there with `--record`.",
        ]
    table = "\n".join(lines)
    print(table)
    if args.record:
        record(ROOT / "benchmarks" / "RESULTS.md", table)


def record(path: Path, table: str) -> None:
    """Replace (or append) our section; everything outside it is left as it was."""
    how = "Reproduce: `python benchmarks/bench_batch.py --record`."
    section = f"{HEADING}\n\n{table}\n\n{how}\n"
    text = path.read_text(encoding="utf-8") if path.exists() else "# Benchmark results\n"
    pattern = re.compile(rf"^{re.escape(HEADING)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _: section + "\n", text, count=1).rstrip("\n") + "\n"
    else:
        text = text.rstrip("\n") + "\n\n" + section
    path.write_text(text, encoding="utf-8")
    print(f"recorded in {path}")


if __name__ == "__main__":
    main()
