"""vsfs analyze vs the peer script vs the file-read floor, side by side (issue 6).

    python benchmarks/bench_analyze.py                 # 5-minute logs: MCAP, ROS 1 bag, ROS 2 sqlite3 bag
    python benchmarks/bench_analyze.py --hour          # also the 1-hour MCAP: time and peak RSS
    python benchmarks/bench_analyze.py --no-peer       # skip (b), which takes about a minute
    python benchmarks/bench_analyze.py --fused-only    # only the fused detector vs paper on the TF log
    python benchmarks/bench_analyze.py --robot-only    # only (e): the robot-layout logs (--hour: the hour)

(a) `vsfs analyze LOG --format csv` in a fresh process (what a user waits for, imports included);
(b) the peer script (benchmarks/peer_script.py): mcap-ros2-support + pandas + filterpy;
(c) the floor (benchmarks/floors.py): read and decompress every chunk / fetch every row, parse nothing.
(d) the fused detector's cost: the 5-minute log with base -> foot TF at 500 Hz (and a gyro), analysed
    with `--detector paper` and `--detector fused`, interleaved; the ratio fused / paper.
(e) the robot-layout logs (benchmarks/robot_logs.py: /tf at 500 Hz with 11 or 30 transforms a message,
    a turned and offset IMU, F/T frames on /tf_static): the 5-minute MCAP (11 and 30), its ROS 1 bag and
    ROS 2 sqlite3 bag (11), fused and paper on the MCAP (11); with --hour the 1-hour MCAP. Beside them
    the same walk as /joint_states + /robot_description without the joints' TF (issue 23): its
    5-minute MCAP (fused and paper), ROS 1 bag and ROS 2 sqlite3 bag, with --hour its 1-hour MCAP.
Times are the best of --repeat runs with a warm page cache; peak RSS from /usr/bin/time -v.
Logs are generated with the project's simulator and cached in --work.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import floors  # noqa: E402

TOPICS = {"imu": "/imu/data", "left": "/left_foot/wrench", "right": "/right_foot/wrench", "zmp": "/zmp"}


def best(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


# --- logs ---------------------------------------------------------------------------------------


def steps_for(minutes: float) -> int:
    from vsfs_cli.sim.gait import GaitSpec

    spec = GaitSpec()
    per_step = spec.single_support + spec.double_support
    fixed = spec.stand_start + spec.double_support + spec.stand_end
    return max(1, round((minutes * 60 - fixed) / per_step))


def make_mcap(work: Path, minutes: float) -> Path:
    from vsfs_cli.sim.gait import GaitSpec
    from vsfs_cli.sim.lipm import simulate
    from vsfs_cli.sim.logfiles import write_simulation

    path = work / f"walk{minutes:g}min" / "walk.mcap"
    if path.exists():
        return path
    t = time.perf_counter()
    sim = simulate(GaitSpec(steps=steps_for(minutes), seed=6))
    write_simulation(sim, path)
    print(f"  simulated {path} in {time.perf_counter() - t:.1f} s", flush=True)
    return path


def make_tf_mcap(work: Path, minutes: float, tf_rate: float = 500.0) -> Path:
    """The 5-minute walk with the encoders' TF (world -> base_link -> soles) at tf_rate and a gyro."""
    from vsfs_cli.sim.gait import GaitSpec
    from vsfs_cli.sim.lipm import simulate
    from vsfs_cli.sim.logfiles import write_simulation

    path = work / f"walk{minutes:g}min_tf{tf_rate:g}" / "walk_tf.mcap"
    if path.exists():
        return path
    t = time.perf_counter()
    spec = GaitSpec(steps=steps_for(minutes), seed=6, publish_tf=True, tf_rate=tf_rate, tf_base=True)
    write_simulation(simulate(spec), path)
    print(f"  simulated {path} in {time.perf_counter() - t:.1f} s", flush=True)
    return path


def bench_detectors(work: Path, minutes: float, repeat: int) -> dict[str, object]:
    """(d): vsfs analyze --format csv with --detector paper and fused on the TF log, interleaved runs."""
    log = make_tf_mcap(work, minutes)
    out = work / "out_detector"
    times: dict[str, list[float]] = {"paper": [], "fused": []}
    for _ in range(repeat):
        for det in ("paper", "fused"):
            args = ["analyze", str(log), "--out", str(out), "--format", "csv", "--detector", det]
            times[det].append(run_vsfs(args, out)[0])
    best_of = {k: min(v) for k, v in times.items()}
    return {
        "log": str(log),
        "messages": _count(log),
        "paper_s": best_of["paper"],
        "fused_s": best_of["fused"],
        "fused_over_paper": best_of["fused"] / best_of["paper"],
        "runs": times,
    }


def bench_robot(work: Path, repeat: int, hour: bool) -> dict[str, object]:
    """(e): vsfs analyze --format csv (fused; paper on the 11-transform MCAP) on the robot-layout logs,
    with the floor of each, time and peak RSS."""
    from robot_logs import robot_hour, robot_logs

    out = work / "out_robot"
    res: dict[str, object] = {}
    cases: list[tuple[str, Path, Callable[[Path], int], tuple[str, ...]]] = []
    for n in (11, 30):
        mcap, bag1, bag2 = robot_logs(work, n)
        cases.append((f"mcap_tf{n}", mcap, floors.floor_mcap, ("fused", "paper") if n == 11 else ("fused",)))
        if n == 11:
            cases += [("bag_tf11", bag1, floors.floor_rosbag1, ("fused",)),
                      ("ros2_tf11", bag2, floors.floor_rosbag2_sqlite, ("fused",))]  # fmt: skip
    mcap, bag1, bag2 = robot_logs(work, 11, "joints")  # kinematics from /joint_states + the URDF
    cases += [("mcap_joints", mcap, floors.floor_mcap, ("fused", "paper")),
              ("bag_joints", bag1, floors.floor_rosbag1, ("fused",)),
              ("ros2_joints", bag2, floors.floor_rosbag2_sqlite, ("fused",))]  # fmt: skip
    if hour:
        cases.append(("mcap_tf11_hour", robot_hour(work), floors.floor_mcap, ("fused",)))
        cases.append(("mcap_joints_hour", robot_hour(work, "joints"), floors.floor_mcap, ("fused",)))
    for name, log, floor, detectors in cases:
        runs = 1 if name.endswith("hour") else repeat
        floor(log)  # warm the page cache
        row: dict[str, object] = {"log": str(log), "floor_s": best(lambda: floor(log), runs)}  # noqa: B023
        if log.suffix == ".mcap":
            row["messages"] = _count(log)
        for det in detectors:
            args = ["analyze", str(log), "--out", str(out), "--format", "csv", "--detector", det]
            try:
                timed = [run_vsfs(args, out) for _ in range(runs)]
                row[f"{det}_s"], row[f"{det}_rss_mib"] = min(t[0] for t in timed), max(t[1] for t in timed)
            except RuntimeError as err:
                row[f"{det}_s"] = f"failed: {str(err).splitlines()[-1][:200]}"
        if isinstance(row.get("fused_s"), float):
            row["a_over_c"] = row["fused_s"] / row["floor_s"]  # type: ignore[operator]
        if isinstance(row.get("paper_s"), float) and isinstance(row.get("fused_s"), float):
            row["fused_over_paper"] = row["fused_s"] / row["paper_s"]  # type: ignore[operator]
        res[name] = row
        print(f"(e) {name}: {_fmt({k: v for k, v in row.items() if k != 'log'})}", flush=True)
    return res


def _mcap_messages(path: Path):
    """(topic, msgtype, log_ns, cdr payload) in file order, through the fast record walker."""
    from vsfs_cli.readers.fast.mcap_records import Inventory, iter_chunks

    inv = Inventory()
    for chunk in iter_chunks(path, lambda ch: True, inv):
        for cid, (log_ns, offs, lens) in chunk.channels.items():
            ch = inv.channels[cid]
            msgtype = inv.schemas[ch.schema_id].name
            data = chunk.data
            for t, o, n in zip(log_ns.tolist(), offs.tolist(), lens.tolist(), strict=True):
                yield ch.topic, msgtype, t, data[o : o + n]


def _cdr_to_ros1(payload: bytes, nbody: int, seq: int) -> bytes:
    """Fixed-layout stamped message, CDR LE -> ROS 1 (seq, stamp, frame_id without NUL, packed body)."""
    sec, nsec, slen = struct.unpack_from("<iII", payload, 4)
    frame = payload[16 : 16 + slen - 1]
    return struct.pack("<IiII", seq, sec, nsec, slen - 1) + frame + payload[len(payload) - 8 * nbody :]


NBODY = {
    "sensor_msgs/msg/Imu": 37,
    "geometry_msgs/msg/WrenchStamped": 6,
    "geometry_msgs/msg/PointStamped": 3,
}


def make_bags(mcap: Path, lz4: bool = True) -> tuple[Path, Path, Path]:
    """The same messages as a ROS 1 bag (uncompressed chunks, as `rosbag record` writes by default),
    a ROS 1 bag with lz4 chunks (`rosbag record --lz4`; not written if not lz4) and a ROS 2 sqlite3
    bag, with rosbags' writers."""
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    bag1, bag2 = mcap.with_suffix(".bag"), mcap.parent / "walk_ros2"
    bag_lz4 = mcap.with_name("walk_lz4.bag")
    for bag, compress in ((bag1, False), (bag_lz4, True))[: 2 if lz4 else 1]:
        _write_ros1(mcap, bag, compress)
    if not bag2.exists():
        t = time.perf_counter()
        store = get_typestore(Stores.ROS2_HUMBLE)
        tmp = bag2.with_name("walk_ros2.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        with Writer2(tmp, version=8) as w:
            conns = {}
            for topic, msgtype, t_ns, payload in _mcap_messages(mcap):
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, msgtype, typestore=store)
                w.write(conns[topic], t_ns, payload)
        tmp.rename(bag2)
        for f in bag2.glob("walk_ros2.tmp*"):  # rosbags names the db after the directory
            f.rename(bag2 / f.name.replace("walk_ros2.tmp", "walk_ros2"))
        meta = bag2 / "metadata.yaml"
        meta.write_text(meta.read_text().replace("walk_ros2.tmp", "walk_ros2"))
        print(f"  wrote {bag2} in {time.perf_counter() - t:.1f} s", flush=True)
    return bag1, bag_lz4, bag2


def _write_ros1(mcap: Path, bag: Path, lz4: bool) -> None:
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.typesys import Stores, get_typestore

    if bag.exists():
        return
    t = time.perf_counter()
    from vsfs_cli.sim.bags import _ros1_store  # Noetic's types with tf2_msgs/TFMessage

    store = _ros1_store()
    cdr = get_typestore(Stores.ROS2_HUMBLE)  # messages of other layouts (TF, joint states): rosbags converts
    tmp = bag.with_suffix(".tmp.bag")
    tmp.unlink(missing_ok=True)
    w = Writer1(tmp)
    if lz4:
        w.set_compression(Writer1.CompressionFormat.LZ4)
    with w:
        conns: dict[str, object] = {}
        seqs: dict[str, int] = {}
        for topic, msgtype, t_ns, payload in _mcap_messages(mcap):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=store)
                seqs[topic] = 0
            if msgtype in NBODY:
                data = _cdr_to_ros1(payload, NBODY[msgtype], seqs[topic])
            else:
                data = bytes(cdr.cdr_to_ros1(bytes(payload), msgtype))
            w.write(conns[topic], t_ns, data)
            seqs[topic] += 1
    tmp.rename(bag)
    print(f"  wrote {bag} in {time.perf_counter() - t:.1f} s", flush=True)


# --- (a): vsfs analyze in a fresh process --------------------------------------------------------


def run_vsfs(args: list[str], out: Path | None = None) -> tuple[float, float, str]:
    """(wall s, peak RSS MiB, stderr) of `python -m vsfs_cli ARGS` under /usr/bin/time -v."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = ["/usr/bin/time", "-v", sys.executable, "-m", "vsfs_cli", *args]
    if out is not None:
        shutil.rmtree(out, ignore_errors=True)
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    wall = time.perf_counter() - t
    match = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    rss = int(match.group(1)) / 1024 if match else float("nan")
    err = proc.stderr.split("\tCommand being timed")[0]
    err = "\n".join(line for line in err.splitlines() if not line.startswith("Command exited")).strip()
    if proc.returncode != 0:
        raise RuntimeError(f"vsfs {' '.join(args)} exited {proc.returncode}: {err[-400:]}")
    return wall, rss, err


def analyze(log: Path, out: Path, formats: str, repeat: int) -> tuple[float, float]:
    runs = [
        run_vsfs(["analyze", str(log), "--out", str(out), "--format", formats], out) for _ in range(repeat)
    ]
    return min(r[0] for r in runs), max(r[1] for r in runs)


# --- estimator core --------------------------------------------------------------------------------


def bench_kalman(n: int = 2_000_000) -> dict[str, float] | str:
    """Samples/s per axis of the core's Kalman filter, and its largest relative deviation from a plain
    time-varying Kalman filter stepped per sample (numpy, float64) on the first 20k samples."""
    try:
        from vsfs_cli.core import kalman
    except ImportError as err:
        return f"core not available ({err})"
    from kalman_check import compare

    return compare(kalman, n)


# --- main ----------------------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, default=Path("/tmp/vsfs_bench"))
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--hour", action="store_true", help="also the 60-minute MCAP (time, peak RSS)")
    ap.add_argument("--json", type=Path, help="write all figures to this file")
    ap.add_argument("--fused-only", action="store_true", help="only (d): fused vs paper on the TF log")
    ap.add_argument("--robot-only", action="store_true", help="only (e): the robot-layout logs")
    ap.add_argument("--no-robot", action="store_true", help="skip (e)")
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    if args.robot_only:
        text = json.dumps(bench_robot(args.work, args.repeat, args.hour), indent=2, default=float)
        if args.json:
            args.json.write_text(text + "\n")
        print(text)
        return
    if args.fused_only:
        d = bench_detectors(args.work, args.minutes, args.repeat)
        print(f"(d) TF log, --detector paper {d['paper_s']:.2f} s, fused {d['fused_s']:.2f} s: "
              f"fused / paper = {d['fused_over_paper']:.3f} (goal <= 1.25)", flush=True)  # fmt: skip
        text = json.dumps(d, indent=2, default=float)
        if args.json:
            args.json.write_text(text + "\n")
        print(text)
        return
    res: dict[str, object] = {
        "machine": f"{platform.node()} {platform.machine()} {os.cpu_count()} cores, "
        f"{platform.platform()}, Python {platform.python_version()}",
        "cpu": _cpu_name(),
    }
    print("logs:", flush=True)
    mcap = make_mcap(args.work, args.minutes)
    bag1, bag_lz4, bag2 = make_bags(mcap)
    res["messages"] = _count(mcap)
    res["sizes_mb"] = {
        "mcap": mcap.stat().st_size / 2**20,
        "bag": bag1.stat().st_size / 2**20,
        "bag_lz4": bag_lz4.stat().st_size / 2**20,
        "ros2": sum(f.stat().st_size for f in bag2.iterdir()) / 2**20,
    }
    out = args.work / "out"

    # warm the page cache, then floors
    for fn, p in ((floors.floor_mcap, mcap), (floors.floor_rosbag1, bag1), (floors.floor_rosbag1, bag_lz4),
                  (floors.floor_rosbag2_sqlite, bag2)):  # fmt: skip
        fn(p)
    floor = {
        "mcap": best(lambda: floors.floor_mcap(mcap), args.repeat),
        "bag": best(lambda: floors.floor_rosbag1(bag1), args.repeat),
        "bag_lz4": best(lambda: floors.floor_rosbag1(bag_lz4), args.repeat),
        "ros2": best(lambda: floors.floor_rosbag2_sqlite(bag2), args.repeat),
    }
    res["floor_s"] = floor
    print(f"(c) floor: {_fmt(floor)}", flush=True)

    res["reader_mcap"] = bench_reader(mcap, args.repeat)
    print(f"    fast MCAP read+decode of the 4 channels: {res['reader_mcap']}", flush=True)

    a: dict[str, object] = {}
    rss: dict[str, object] = {}
    for name, log in (("mcap", mcap), ("bag", bag1), ("bag_lz4", bag_lz4), ("ros2", bag2)):
        try:
            a[name], rss[name] = analyze(log, out, "csv", args.repeat)
        except RuntimeError as err:
            a[name] = rss[name] = f"failed: {str(err).splitlines()[-1][:200]}"
    res["analyze_csv_s"], res["analyze_csv_rss_mib"] = a, rss
    print(f"(a) vsfs analyze --format csv: {_fmt(a)}  peak RSS MiB: {_fmt(rss)}", flush=True)
    res["a_over_c"] = {k: a[k] / floor[k] for k in a if isinstance(a[k], float)}
    print(f"    a/c: {_fmt(res['a_over_c'])}  (goal <= 3)", flush=True)

    for fmt, extra in (("mcap", "csv,mcap"), ("rrd", "csv,rrd")):
        try:
            t, r = analyze(mcap, out, extra, args.repeat)
            res[f"analyze_{fmt}_added_s"] = t - a["mcap"]  # type: ignore[operator]
            print(f"    --format {extra}: {t:.2f} s (+{t - a['mcap']:.2f} s), RSS {r:.0f} MiB", flush=True)
        except (RuntimeError, TypeError) as err:
            res[f"analyze_{fmt}_added_s"] = f"failed: {str(err).splitlines()[-1][:200]}"
            print(f"    --format {extra}: {res[f'analyze_{fmt}_added_s']}", flush=True)

    helps = [run_vsfs(["--help"])[0] for _ in range(5)]
    res["help_s"] = min(helps)
    print(f"    vsfs --help: {min(helps):.3f} s (goal <= 0.5)", flush=True)

    res["kalman"] = bench_kalman()
    print(f"    kalman core: {res['kalman']}", flush=True)

    d = bench_detectors(args.work, args.minutes, args.repeat)
    res["detectors_tf500"] = d
    print(f"(d) TF log, --detector paper {d['paper_s']:.2f} s, fused {d['fused_s']:.2f} s: "
          f"fused / paper = {d['fused_over_paper']:.3f} (goal <= 1.25)", flush=True)  # fmt: skip

    if not args.no_peer:
        import peer_script

        t = time.perf_counter()
        peer_script.run(mcap, TOPICS, z_c=0.8)
        b = time.perf_counter() - t
        res["peer_s"] = b
        if isinstance(a["mcap"], float):
            res["b_over_a"] = b / a["mcap"]
        print(
            f"(b) peer script: {b:.1f} s; b/a = {res.get('b_over_a', float('nan')):.1f} (goal >= 30)",
            flush=True,
        )

    if args.hour:
        hour = make_mcap(args.work, 60.0)
        res["hour_messages"] = _count(hour)
        res["hour_floor_s"] = best(lambda: floors.floor_mcap(hour), 1)
        t, r = analyze(hour, out, "csv", 1)
        res["hour_analyze_s"], res["hour_peak_rss_mib"] = t, r
        print(
            f"    1 h: {res['hour_messages']} msgs, floor {res['hour_floor_s']:.2f} s, analyze {t:.1f} s, "
            f"peak RSS {r:.0f} MiB (goal <= 2560)",
            flush=True,
        )

    if not args.no_robot:
        res["robot_layout"] = bench_robot(args.work, args.repeat, args.hour)

    text = json.dumps(res, indent=2, default=float)
    if args.json:
        args.json.write_text(text + "\n")
    print(text)


def bench_reader(mcap: Path, repeat: int) -> dict[str, float]:
    """The fast MCAP path alone: walk + decode of the four channels, in this process."""
    from vsfs_cli.readers.fast.fastcdr import decode_batch
    from vsfs_cli.readers.fast.mcap_records import Inventory, iter_chunks

    count = 0

    def run() -> None:
        nonlocal count
        inv = Inventory()
        count = 0
        for chunk in iter_chunks(mcap, lambda ch: ch.topic in TOPICS.values(), inv):
            for cid, (_, offs, lens) in chunk.channels.items():
                ch = inv.channels[cid]
                decoded = decode_batch(inv.schemas[ch.schema_id].name, (chunk.data, offs, lens))
                assert decoded is not None
                count += len(offs)

    t = best(run, repeat)
    return {"s": t, "msgs": count, "msg_per_s": count / t}


def _count(mcap: Path) -> int:
    from vsfs_cli.readers.fast.mcap_records import iter_chunks

    return sum(len(v[0]) for c in iter_chunks(mcap, lambda ch: True) for v in c.channels.values())


def _fmt(d: dict[str, object]) -> str:
    return ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}" for k, v in d.items())


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
