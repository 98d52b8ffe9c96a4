"""The robot-layout benchmark logs (issue 20): the physics walk as a real robot publishes it.

    python benchmarks/robot_logs.py --work /tmp/vsfs_bench            # the 5-minute logs (11 and 30)
    python benchmarks/robot_logs.py --work /tmp/vsfs_bench --hour     # and the 1-hour MCAP
    python benchmarks/robot_logs.py --work /tmp/vsfs_bench --joints   # and the joint_states + URDF logs
                                                      # (with --hour: their 1-hour MCAP too)

`vsfs simulate --engine physics --tf-layout robot` layout: IMU (turned, offset) and two ankle F/T
sensors at 1 kHz, /joint_states and /tf at 500 Hz (odom -> base_link and every moving joint: 11 or 30
transforms a message), /tf_static with the IMU, hip, sole and F/T frames; no /zmp (the analysis builds
the CoP from TF and the wrenches).

A physics scenario is at most 20 s, so a long log repeats one simulated walk (BLOCK: 19.3 s, a
mu = 0.05 patch under the sixth footstep) in time: every copy shifts every stamp (log, publish and
header times) by the block's span, and odom -> base_link by the block's displacement, so the robot
walks on. /tf_static is written once. The copies are patched CDR bytes (numpy), streamed to mcap's
Writer: making the hour needs one block in memory, not the hour.

    robot_logs(work, transforms)  -> the 5-minute MCAP, its ROS 1 bag and ROS 2 sqlite3 bag
    robot_hour(work)              -> the 1-hour MCAP (11 transforms a message)
    robot_hour(work, "joints")    -> the 1-hour joint_states + URDF MCAP (the same walk, the same tiling)
"""

from __future__ import annotations

import argparse
import math
import struct
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from vsfs_cli.sim.physics import PatchSpec, Scenario  # noqa: E402

TF_RATE = 500.0
FIVE_MINUTES_S = 300.0
HOUR_S = 3600.0
_STAMPED = ("sensor_msgs/msg/Imu", "geometry_msgs/msg/WrenchStamped", "sensor_msgs/msg/JointState",
            "geometry_msgs/msg/PointStamped")  # fmt: skip
TF_TYPE = "tf2_msgs/msg/TFMessage"


def block_scenario() -> Scenario:
    return Scenario(name="bench_robot", description="17 steps, a mu 0.05 patch under the 6th footstep",
                    steps=17, patches=(PatchSpec(mu=0.05, stance=6),), publish_zmp=False, seed=6)  # fmt: skip


def _tag(transforms: int, layout: str) -> str:
    return f"tf{transforms}" if layout == "robot" else layout


def make_block(work: Path, transforms: int, layout: str = "robot") -> Path:
    """The simulated walk once, as an MCAP through `vsfs simulate`'s writer (with its truth files).
    layout "joints": /joint_states and /robot_description instead of the joints' TF (issue 23)."""
    from vsfs_cli.sim.physics import simulate_physics, write_physics

    path = work / f"robot_block_{_tag(transforms, layout)}" / "block.mcap"
    if path.exists():
        return path
    t = time.perf_counter()
    sim = simulate_physics(block_scenario(), layout, transforms, TF_RATE)
    if sim.record.fell:
        raise RuntimeError("the benchmark block's robot fell")
    write_physics(sim, path)
    print(f"  simulated {path} ({len(sim.record) / 1000:.1f} s, {len(sim.events)} slips) in "
          f"{time.perf_counter() - t:.1f} s", flush=True)  # fmt: skip
    return path


# --- tiling ---------------------------------------------------------------------------------------


def _tf_fields(payload: bytes) -> tuple[list[int], int | None]:
    """Offsets in a CDR (little-endian) TFMessage of every header stamp's sec, and of odom -> *'s
    translation x (None if it has none)."""
    (n,) = struct.unpack_from("<I", payload, 4)
    pos, stamps, odom = 8, [], None

    def string(at: int) -> tuple[str, int]:
        (length,) = struct.unpack_from("<I", payload, at)
        return payload[at + 4 : at + 4 + length - 1].decode(), at + 4 + length

    for _ in range(n):
        pos += -(pos - 4) % 4
        stamps.append(pos)
        parent, pos = string(pos + 8)
        pos += -(pos - 4) % 4
        _, pos = string(pos)
        pos += -(pos - 4) % 8
        if parent == "odom":
            odom = pos
        pos += 56
    if pos != len(payload):
        raise ValueError("not a little-endian CDR TFMessage")
    return stamps, odom


class _Block:
    """The block's messages in file order, concatenated, with where their stamps and odom sit."""

    def __init__(self, path: Path) -> None:
        from mcap.reader import make_reader

        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            assert summary is not None
            self.schemas = summary.schemas
            self.channels = summary.channels
            self.metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            f.seek(0)
            rows = [
                (ch.id, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages(log_time_order=False)
            ]
        self.channel = np.array([r[0] for r in rows])
        self.log_ns = np.array([r[1] for r in rows], dtype=np.int64)
        lens = np.array([len(r[2]) for r in rows], dtype=np.int64)
        self.offs = np.concatenate([[0], np.cumsum(lens)[:-1]])
        self.ends = self.offs + lens
        self.buf = np.frombuffer(b"".join(r[2] for r in rows), dtype=np.uint8)
        static = {
            cid for cid, ch in self.channels.items() if ch.topic in ("/tf_static", "/robot_description")
        }
        self.static = np.isin(self.channel, list(static))
        stamps, odom = [], []
        for i, (cid, _, data) in enumerate(rows):
            name = self.schemas[self.channels[cid].schema_id].name
            if name == TF_TYPE:
                at, x = _tf_fields(data)
                stamps += [self.offs[i] + a for a in at]
                if x is not None:
                    odom.append(self.offs[i] + x)
            elif name in _STAMPED:
                stamps.append(self.offs[i] + 4)
            elif name == "std_msgs/msg/String":
                pass  # /robot_description: no stamp, written once
            else:
                raise ValueError(f"cannot tile {name}")
        self.stamp_at = np.array(stamps, dtype=np.int64)
        sec = self._read(self.stamp_at, "<i4").astype(np.int64)
        self.stamp_ns = sec * 1_000_000_000 + self._read(self.stamp_at + 4, "<u4")
        self.odom_at = np.array(odom, dtype=np.int64)
        self.odom_xy = np.column_stack([self._read(self.odom_at, "<f8"), self._read(self.odom_at + 8, "<f8")])
        # copies follow one another: the next starts 1 ms after this one's last log time
        self.span_ns = int(math.ceil((self.log_ns.max() - self.log_ns.min()) / 1e6) + 1) * 1_000_000
        self.walked = self.odom_xy[-1] - self.odom_xy[0] if len(self.odom_xy) else np.zeros(2)

    def _read(self, at: np.ndarray, dtype: str) -> np.ndarray:
        size = np.dtype(dtype).itemsize
        return self.buf[at[:, None] + np.arange(size)].copy().view(dtype).ravel()

    def copy_bytes(self, k: int) -> bytes:
        """The block's payloads with every stamp shifted by k spans and odom by k displacements."""
        b = self.buf.copy()
        ns = self.stamp_ns + k * self.span_ns
        odom = self.odom_xy + k * self.walked
        for at, values in (
            (self.stamp_at, (ns // 1_000_000_000).astype("<i4")),
            (self.stamp_at + 4, (ns % 1_000_000_000).astype("<u4")),
            (self.odom_at, odom[:, 0].astype("<f8")),
            (self.odom_at + 8, odom[:, 1].astype("<f8")),
        ):
            size = values.dtype.itemsize
            b[at[:, None] + np.arange(size)] = values.view(np.uint8).reshape(-1, size)
        return b.tobytes()


def tile_mcap(block: Path, out: Path, seconds: float) -> Path:
    """`out`: the block repeated until it lasts `seconds` (whole copies, at least one), atomically."""
    from mcap.writer import CompressionType, Writer

    from vsfs_cli.writers.atomic import atomic_path

    if out.exists():
        return out
    t = time.perf_counter()
    blk = _Block(block)
    copies = max(1, round(seconds * 1e9 / blk.span_ns))
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp, tmp.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="vsfs benchmarks/robot_logs.py")
        schema_ids = {
            sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in blk.schemas.items()
        }
        ids = {cid: writer.register_channel(ch.topic, ch.message_encoding, schema_ids[ch.schema_id])
               for cid, ch in blk.channels.items()}  # fmt: skip
        channel = [ids[c] for c in blk.channel.tolist()]
        seq = dict.fromkeys(ids.values(), 0)
        offs, ends = blk.offs.tolist(), blk.ends.tolist()
        for k in range(copies):
            data = blk.copy_bytes(k)
            shift = k * blk.span_ns
            for i, log_ns in enumerate(blk.log_ns.tolist()):
                if k and blk.static[i]:
                    continue  # /tf_static, /robot_description: latched, once
                cid = channel[i]
                t_ns = log_ns + shift
                writer.add_message(cid, log_time=t_ns, data=data[offs[i] : ends[i]], publish_time=t_ns,
                                   sequence=seq[cid])  # fmt: skip
                seq[cid] += 1
        meta = blk.metadata
        writer.add_metadata("vsfs", meta.get("vsfs", {}))
        writer.add_metadata(
            "vsfs_simulation", meta.get("vsfs_simulation", {}) | {"tiled": f"{copies} copies of {block.name}"}
        )
        writer.finish()
    for extra in ("vsfs.toml",):
        src, dst = block.parent / extra, out.parent / extra
        if src.exists() and not dst.exists():
            dst.write_text(src.read_text())
    print(f"  tiled {out}: {copies} x {blk.span_ns / 1e9:.3f} s, {out.stat().st_size / 2**20:.0f} MiB, in "
          f"{time.perf_counter() - t:.1f} s", flush=True)  # fmt: skip
    return out


# --- the logs -------------------------------------------------------------------------------------


def robot_mcap(
    work: Path, transforms: int = 11, seconds: float = FIVE_MINUTES_S, layout: str = "robot"
) -> Path:
    name = "5min" if seconds == FIVE_MINUTES_S else f"{seconds / 60:g}min"
    out = work / f"robot_{name}_{_tag(transforms, layout)}" / "walk.mcap"
    return tile_mcap(make_block(work, transforms, layout), out, seconds)


def robot_logs(work: Path, transforms: int = 11, layout: str = "robot") -> tuple[Path, Path, Path]:
    """The 5-minute robot-layout MCAP, its ROS 1 bag (uncompressed chunks) and ROS 2 sqlite3 bag."""
    from bench_analyze import make_bags

    mcap = robot_mcap(work, transforms, layout=layout)
    bag1, _, bag2 = make_bags(mcap, lz4=False)
    return mcap, bag1, bag2


def robot_hour(work: Path, layout: str = "robot") -> Path:
    """robot_60min_tf11/walk.mcap, or robot_60min_joints/walk.mcap (layout "joints")."""
    return robot_mcap(work, 11, HOUR_S, layout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, default=Path("/tmp/vsfs_bench"))
    ap.add_argument("--hour", action="store_true", help="also the 1-hour MCAP")
    ap.add_argument("--transforms", type=int, nargs="*", default=[11, 30])
    joints = (
        "also the 5-minute logs with /joint_states + /robot_description instead of the joints' TF"
        " (with --hour: and their 1-hour MCAP)"
    )
    ap.add_argument("--joints", action="store_true", help=joints)
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    for n in args.transforms:
        print(*robot_logs(args.work, n), sep="\n", flush=True)
    if args.joints:
        print(*robot_logs(args.work, 11, "joints"), sep="\n", flush=True)
    if args.hour:
        print(robot_hour(args.work), flush=True)
    if args.hour and args.joints:
        print(robot_hour(args.work, "joints"), flush=True)


if __name__ == "__main__":
    main()
