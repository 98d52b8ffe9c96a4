"""Recovery of recordings cut off mid-write: the share of messages recovered against the cut position.

One simulated walk per format (the one tests/readers/test_salvage.py cuts), cut at every `--step` %
of its length (a ROS 2 bag: its .db3 cut and its metadata.yaml deleted), read with vsfs' readers.
Printed per format: cut %, messages recovered % (of the uncut log's), bytes read % (of the bytes
present). Run: python benchmarks/bench_salvage.py [--step 1]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers import inspect
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

SPEC = GaitSpec(stand_start=0.6, seed=16, slips=(InjectedSlip("left", 3.0, 0.2, 40.0, 0.0),))
FORMATS = {"mcap (zstd)": ("mcap", "walk.mcap"), "ROS 1 bag (lz4)": ("bag", "walk.bag"),
           "ROS 1 bag (bz2)": ("bag-bz2", "walk_bz2.bag"),
           "ROS 1 bag (none)": ("bag-plain", "walk_plain.bag"),
           "ROS 2 sqlite3, no metadata.yaml": ("rosbag2-sqlite3", "walk_ros2"),
           "ROS 2 mcap, no metadata.yaml": ("rosbag2-mcap", "walk_ros2mcap")}  # fmt: skip


def cut(log: Path, fraction: float, dest: Path) -> Path:
    if dest.exists():
        shutil.rmtree(dest) if dest.is_dir() else dest.unlink()
    if log.is_dir():
        shutil.copytree(log, dest)
        (dest / "metadata.yaml").unlink()
        target = next(p for p in dest.iterdir() if p.suffix in (".db3", ".mcap"))
    else:
        shutil.copyfile(log, dest)
        target = dest
    data = target.read_bytes()
    target.write_bytes(data[: int(len(data) * fraction)])
    return dest


def messages(log: Path) -> tuple[int, float]:
    """Messages readable, and bytes read as a share of bytes present (1.0 for an intact log)."""
    try:
        found = inspect(log, ChannelParams())
    except InputError:
        return 0, 0.0
    s = found.salvage
    n = sum(t.count for t in found.topics)
    return n, (s.bytes_read / s.bytes_present if s and s.bytes_present else 1.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--step", type=int, default=1, help="cut every STEP %% of the length")
    args = ap.parse_args()
    sim = simulate(SPEC)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for label, (fmt, name) in FORMATS.items():
            log = root / name
            write_simulation(sim, log, fmt)
            total, _ = messages(log)
            rows = []
            for pct in range(args.step, 100, args.step):
                n, read = messages(cut(log, pct / 100, root / f"cut_{name}"))
                rows.append((pct, 100 * n / total, 100 * read))
            shortfall = [pct - rec for pct, rec, _ in rows]
            print(f"## {label}: {total} messages uncut")
            print("cut %  recovered %  bytes read %")
            for pct, rec, read in rows:
                print(f"{pct:5d}  {rec:11.1f}  {read:12.1f}")
            mean = sum(rec for _, rec, _ in rows) / len(rows)
            print(f"mean recovered {mean:.1f} % over cuts at {args.step}..{rows[-1][0]} % "
                  f"(the cut position's mean: {sum(p for p, _, _ in rows) / len(rows):.1f} %); "
                  f"worst shortfall {max(shortfall):.1f} points\n")  # fmt: skip


if __name__ == "__main__":
    main()
