"""Read time against the share of the log a time window (--start/--end) selects (issue 15).

One simulated walk of `--minutes` (IMU and both wrenches at 1 kHz, ZMP at 500 Hz), written as MCAP,
ROS 1 bag and ROS 2 sqlite3 bag. For each format and each window share (centred in the log) it times
`readers.read_log` (decode the mapped channels, cut them to the window), best of `--repeat`, and
prints the time, its ratio to the whole read, and the messages kept. The baseline is the whole read:
what reading everything and dropping the rest outside the window would cost at least.

Run: python benchmarks/bench_window.py [--minutes 10] [--repeat 3] [--formats mcap,bag,rosbag2-sqlite3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers import read_log
from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

FORMATS = {"mcap (zstd)": ("mcap", "walk.mcap"), "ROS 1 bag (lz4)": ("bag", "walk.bag"),
           "ROS 2 sqlite3": ("rosbag2-sqlite3", "walk_ros2")}  # fmt: skip
SHARES = (0.01, 0.05, 0.1, 0.25, 0.5, 1.0)
STEP_S = 1.5  # single + double support of GaitSpec's defaults


def timed_read(log: Path, channels: ChannelParams, repeat: int) -> tuple[float, int]:
    best, kept = float("inf"), 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        raw = read_log(log, channels)
        best = min(best, time.perf_counter() - t0)
        kept = sum(len(ch) for ch in raw.channels.values())
    return best, kept


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0, help="length of the simulated walk")
    ap.add_argument("--repeat", type=int, default=3, help="reads per point; the best is kept")
    ap.add_argument("--formats", default=",".join(f for f, _ in FORMATS.values()),
                    help="comma-separated, of: " + ", ".join(f for f, _ in FORMATS.values()))  # fmt: skip
    args = ap.parse_args()
    chosen = set(args.formats.split(","))
    steps = max(2, round(args.minutes * 60 / STEP_S))
    sim = simulate(GaitSpec(steps=steps, stand_start=2.0))
    with tempfile.TemporaryDirectory(prefix="vsfs-bench-window-") as tmp:
        for label, (fmt, name) in FORMATS.items():
            if fmt not in chosen:
                continue
            log = write_simulation(sim, Path(tmp) / name, fmt)[0]
            size = sum(p.stat().st_size for p in log.rglob("*")) if log.is_dir() else log.stat().st_size
            whole_s, whole_n = timed_read(log, ChannelParams(), args.repeat)
            span = whole_n and _span_s(log)
            print(f"\n{label}: {span:.0f} s, {whole_n} messages mapped, {size / 2**20:.0f} MiB")
            print(f"{'window':>8} {'read s':>8} {'/ whole':>8} {'messages':>10}")
            for share in SHARES:
                if share == 1.0:
                    got_s, kept = whole_s, whole_n
                else:
                    start = span * (0.5 - share / 2)
                    channels = ChannelParams(start=f"{start:.3f}", end=f"{start + span * share:.3f}")
                    got_s, kept = timed_read(log, channels, args.repeat)
                print(f"{share:>7.0%} {got_s:>8.3f} {got_s / whole_s:>8.3f} {kept:>10}")


def _span_s(log: Path) -> float:
    from contextlib import closing

    from vsfs_cli.readers import open_log

    with closing(open_log(log, ChannelParams())) as opened:
        topics = [t for t in opened.topics() if t.count]
    return (max(t.end_ns for t in topics) - min(t.start_ns for t in topics)) / 1e9


if __name__ == "__main__":
    main()
