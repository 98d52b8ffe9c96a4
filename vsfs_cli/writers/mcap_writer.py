"""`<stem>.slip.mcap`: the estimates as ROS 2 messages (ros2 profile, ros2msg schemas, CDR).

Each series is one message per grid step, stamped with the input's time base. The messages are built
as numpy arrays (`cdr.py`) and written a chunk at a time: a chunk interleaves all series row by row, so
messages are in log-time order and a reader streams them without sorting. Foxglove, PlotJuggler,
Rerun, rosbags' AnyReader and mcap-ros2-support read the result.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.opcode import Opcode
from numpy.typing import NDArray

from vsfs_cli.errors import InputError
from vsfs_cli.model.signals import Analysis
from vsfs_cli.writers import cdr
from vsfs_cli.writers.base import OutputJob, atomic_target
from vsfs_cli.writers.mcap_file import ChunkMessageIndex, McapFile

FRAME = "world"
CHUNK_BYTES = 4 << 20  # uncompressed chunk size to aim for
COMPRESSIONS = ("zstd", "lz4", "none")

CONTACT_TYPE = "vsfs_msgs/msg/Contact"
CONTACT_MSG = """\
# Foot contact and support phase at one grid step, as vsfs detected them.
uint8 DOUBLE=0
uint8 LEFT=1
uint8 RIGHT=2
uint8 FLIGHT=3
std_msgs/Header header
bool left
bool right
uint8 phase
bool slip_left
bool slip_right
float64 alpha
"""
EVENT_TYPE = "vsfs_msgs/msg/SlipEvent"
EVENT_MSG = """\
# One slip on a leg in contact for at least the minimum duration (paper detector: |F_slip| above the
# threshold; fused: the slip score). header.stamp is the start; end is the last grid step inside it.
# distance, peak_speed, direction: of the contact point (NaN without kinematics); direction in the
# heading frame, deg (0 forward, 90 left); phase: support phase at the start.
std_msgs/Header header
string leg
builtin_interfaces/Time start
builtin_interfaces/Time end
float64 duration
float64 peak_force
float64 distance
float64 peak_speed
float64 direction
string phase
"""
FOOT_SLIP_TYPE = "vsfs_msgs/msg/FootSlip"
FOOT_SLIP_MSG = """\
# One foot at one grid step: its contact point's world velocity (m/s; NaN without kinematics), the
# traction ratio |F_t|/F_n (NaN out of contact), the slip score in [0, 1] and the event flag.
std_msgs/Header header
geometry_msgs/Vector3 velocity
float64 speed
float64 traction
float64 score
bool slipping
"""
STEP_TYPE = "vsfs_msgs/msg/Step"
STEP_MSG = """\
# One stance of one leg (a row of <stem>.steps.csv); header.stamp is its start.
std_msgs/Header header
string leg
uint32 step
builtin_interfaces/Time start
builtin_interfaces/Time end
float64 mean_fz
float64 peak_traction
bool slipped
float64 distance
float64 peak_speed
float64 peak_slip_force
float64 mu_kinetic
"""
WRENCH = "geometry_msgs/msg/WrenchStamped"
POINT = "geometry_msgs/msg/PointStamped"
IMU = "sensor_msgs/msg/Imu"
FLOAT64 = "std_msgs/msg/Float64"
MAGNITUDE_TOPIC = "/vsfs/slip_magnitude/{leg}"
SCORE_TOPIC = "/vsfs/slip_score/{leg}"
SPEED_TOPIC = "/vsfs/slip_speed/{leg}"
THRESHOLD_TOPIC = "/vsfs/slip_threshold"
THRESHOLD_PERIOD_NS = 100_000_000  # 10 Hz: enough for a constant line, few messages

_MSG_HEADER = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log time, publish time
_OP_MESSAGE = Opcode.MESSAGE


def typestore() -> Any:
    """rosbags' Humble typestore with the two vsfs message types registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = get_types_from_msg(CONTACT_MSG, CONTACT_TYPE)
    types.update(get_types_from_msg(EVENT_MSG, EVENT_TYPE))
    types.update(get_types_from_msg(FOOT_SLIP_MSG, FOOT_SLIP_TYPE))
    types.update(get_types_from_msg(STEP_MSG, STEP_TYPE))
    store.register(types)
    return store


@dataclass(frozen=True)
class Series:
    """One topic of fixed-layout stamped messages: row k is logged at log_ns[k], stamped stamp_ns[k].

    values: body field (see cdr.*_BODY) -> (n,) or (n, count) array, a constant, or a cdr.Planar
    (a Vector3 laid out block by block); absent fields stay zero.
    """

    topic: str
    msgtype: str
    log_ns: NDArray[np.int64]
    stamp_ns: NDArray[np.int64]
    frame_id: str | None  # None: a message type without a header (std_msgs/msg/Float64)
    body: cdr.Body
    values: dict[str, Any]
    metadata: tuple[tuple[str, str], ...] = ()

    def __len__(self) -> int:
        return len(self.log_ns)


def stamp_offset(stamp_ns: NDArray[np.int64]) -> int:
    """Shift that keeps every MCAP time positive: tools read a zero log time as 'unset'."""
    return 0 if len(stamp_ns) == 0 or int(stamp_ns.min()) > 0 else 1 - int(stamp_ns.min())


ROS_TIME_END_NS = 2**31 * 1_000_000_000  # builtin_interfaces/Time's int32 seconds end here (2038-01-19)


def check_ros_time(*stamps: NDArray[np.int64]) -> None:
    """InputError when a stamp (the MCAP's, after `stamp_offset`) is past what a ROS 2 Time holds: the
    messages' int32 seconds would wrap (the bulk layout) or fail (rosbags' serializer)."""
    last = max((int(s.max()) for s in stamps if len(s)), default=0)
    if last >= ROS_TIME_END_NS:
        raise InputError(
            f"the log's stamps reach {last / 1e9:.0f} s after 1970, past the 2^31 s (2038-01-19) a ROS 2 "
            "Time (builtin_interfaces/Time) holds: the MCAP output cannot stamp them; write --format csv,rrd "
            "or fix the log's clock"
        )


def series(job: OutputJob, offset: int = 0) -> list[Series]:
    """The per-step topics (README, Outputs)."""
    analysis = job.analysis
    e = analysis.estimate
    stamp = e.stamp_ns + offset
    sig = job.signals
    fz: dict[str, Any] = {"left": 0.0, "right": 0.0}
    if sig is not None and len(sig) == len(stamp) and np.array_equal(sig.stamp_ns, e.stamp_ns):
        fz = {"left": sig.left_force[:, 2], "right": sig.right_force[:, 2]}
    com_z = job.robot.com_height if job.robot else 0.0
    newton = (("unit", "N"), ("frame", FRAME))

    def w(topic: str, force: cdr.Planar, note: str) -> Series:
        return Series(
            topic,
            WRENCH,
            stamp,
            stamp,
            FRAME,
            cdr.WRENCH_BODY,
            {"force": force},
            (*newton, ("content", note)),
        )

    out = []
    for leg, slip, est, meas in (
        ("left", e.slip_left, e.est_left, e.meas_left),
        ("right", e.slip_right, e.est_right, e.meas_right),
    ):
        out.append(w(f"/vsfs/slip/{leg}", cdr.Planar(slip), "slip force F_slip (x, y)"))
        out.append(w(f"/vsfs/estimated/{leg}", cdr.Planar(est), "estimated applied force F_hat (x, y)"))
        out.append(w(f"/vsfs/measured/{leg}", cdr.Planar(meas, fz[leg]), "measured ground reaction force"))
    pos = (("unit", "m"), ("frame", FRAME))
    out.append(
        Series(
            "/vsfs/com",
            POINT,
            stamp,
            stamp,
            FRAME,
            cdr.POINT_BODY,
            {"point": cdr.Planar(e.com, com_z)},
            (*pos, ("content", "corrected CoM c_hat; z is the model's CoM height")),
        )
    )
    out.append(
        Series(
            "/vsfs/zmp",
            POINT,
            stamp,
            stamp,
            FRAME,
            cdr.POINT_BODY,
            {"point": cdr.Planar(e.zmp)},
            (*pos, ("content", "measured ZMP")),
        )
    )
    out.append(w("/vsfs/external_force", cdr.Planar(e.ext_force), "external force estimate m*dc_ddot"))
    out += magnitude_series(analysis, stamp)
    contact = {
        "left": e.contact[:, 0],
        "right": e.contact[:, 1],
        "phase": e.phase,
        "slip_left": e.slipping[:, 0],
        "slip_right": e.slipping[:, 1],
        "alpha": e.alpha,
    }
    out.append(
        Series(
            "/vsfs/contact",
            CONTACT_TYPE,
            stamp,
            stamp,
            FRAME,
            cdr.CONTACT_BODY,
            contact,
            (("content", "contact per foot, support phase 0 double 1 left 2 right 3 flight"),),
        )
    )
    nan2 = np.full((len(stamp), 2), np.nan)
    for j, leg in enumerate(("left", "right")):
        vel = getattr(e, f"vel_{leg}")
        vel = nan2 if vel is None else vel
        traction = nan2[:, 0] if e.traction is None else e.traction[:, j]
        score = nan2[:, 0] if e.score is None else e.score[:, j]
        values = {"velocity": cdr.Planar(vel), "speed": np.hypot(vel[:, 0], vel[:, 1]), "traction": traction,
                  "score": score, "slipping": e.slipping[:, j]}  # fmt: skip
        out.append(
            Series(f"/vsfs/foot/{leg}", FOOT_SLIP_TYPE, stamp, stamp, FRAME, cdr.FOOT_SLIP_BODY, values,
                   (("content", "contact-point velocity, traction ratio, slip score"),
                    ("detector", analysis.detector), ("evidence", ",".join(analysis.evidence))))
        )  # fmt: skip
    return out


def magnitude_series(analysis: Analysis, stamp: NDArray[np.int64]) -> list[Series]:
    """Per leg, scalars on std_msgs/msg/Float64 (a viewer plots `.data` as is, no transform):
    |F_slip| (N) on MAGNITUDE_TOPIC, and where the detector made them, the slip score (0-1) on
    SCORE_TOPIC and the contact point's horizontal speed (m/s) on SPEED_TOPIC."""
    e = analysis.estimate
    out = []

    def scalar(topic: str, values: NDArray[np.float64], unit: str, note: str) -> Series:
        meta = (("unit", unit), ("content", note))
        return Series(topic, FLOAT64, stamp, stamp, None, cdr.FLOAT64_BODY, {"data": values}, meta)

    for i, leg in enumerate(("left", "right")):
        slip = np.asarray(e.leg(leg).slip, dtype=np.float64)
        out.append(scalar(MAGNITUDE_TOPIC.format(leg=leg), np.hypot(slip[:, 0], slip[:, 1]), "N",
                          "|F_slip|, horizontal slip force magnitude"))  # fmt: skip
        if e.score is not None:  # the fused detector's; the paper's has none
            out.append(scalar(SCORE_TOPIC.format(leg=leg), np.asarray(e.score[:, i], dtype=np.float64), "1",
                              "slip score in [0, 1]"))  # fmt: skip
        vel = e.vel_left if leg == "left" else e.vel_right
        if vel is not None:
            vel = np.asarray(vel, dtype=np.float64)
            out.append(scalar(SPEED_TOPIC.format(leg=leg), np.hypot(vel[:, 0], vel[:, 1]), "m/s",
                              "horizontal speed of the contact point"))  # fmt: skip
    return out


def threshold_messages(analysis: Analysis, threshold: float, offset: int = 0) -> list[tuple[int, bytes]]:
    """The slip threshold (N) as std_msgs/msg/Float64 every THRESHOLD_PERIOD_NS and at the last row,
    so a plot of |F_slip| can draw it as a line beside the data."""
    stamp = analysis.estimate.stamp_ns
    if len(stamp) == 0:
        return []
    first, last = int(stamp[0]) + offset, int(stamp[-1]) + offset
    times = [*range(first, last, THRESHOLD_PERIOD_NS), last]
    data = bytes(cdr.CDR_LE) + struct.pack("<d", float(threshold))
    return [(t, data) for t in times]


def _ros_time(store: Any) -> Callable[[int], Any]:
    """ns since the epoch -> the store's builtin_interfaces/msg/Time (the events' and steps' stamps)."""
    Time = store.types["builtin_interfaces/msg/Time"]

    def t(ns: int) -> Any:
        sec, nsec = divmod(ns, 1_000_000_000)
        return Time(sec=sec, nanosec=nsec)

    return t


def event_messages(analysis: Analysis, store: Any, offset: int = 0) -> list[tuple[int, bytes]]:
    """(log time, CDR) per slip event, stamped at its start, serialized by rosbags (few messages)."""
    t = _ros_time(store)
    Header = store.types["std_msgs/msg/Header"]
    Event = store.types[EVENT_TYPE]

    out = []
    for ev in sorted(analysis.events, key=lambda ev: (ev.start_ns, ev.leg)):
        start, end = ev.start_ns + offset, ev.end_ns + offset
        msg = Event(
            header=Header(stamp=t(start), frame_id=FRAME),
            leg=ev.leg,
            start=t(start),
            end=t(end),
            duration=ev.duration_s,
            peak_force=float(ev.peak_n),
            distance=float(ev.distance_m),
            peak_speed=float(ev.peak_speed_mps),
            direction=float(ev.direction_deg),
            phase=ev.phase,
        )
        out.append((start, bytes(store.serialize_cdr(msg, EVENT_TYPE))))
    return out


def step_messages(analysis: Analysis, store: Any, offset: int = 0) -> list[tuple[int, bytes]]:
    """(log time, CDR) per stance (the step table), stamped at its start."""
    t = _ros_time(store)
    Header = store.types["std_msgs/msg/Header"]
    Step = store.types[STEP_TYPE]

    out = []
    for s in analysis.steps:
        start = s.start_ns + offset
        msg = Step(header=Header(stamp=t(start), frame_id=FRAME), leg=s.leg, step=s.step, start=t(start),
                   end=t(s.end_ns + offset), mean_fz=s.mean_fz_n, peak_traction=s.peak_traction,
                   slipped=s.slipped, distance=s.distance_m, peak_speed=s.peak_speed_mps,
                   peak_slip_force=s.peak_slip_n, mu_kinetic=s.mu_kinetic)  # fmt: skip
        out.append((start, bytes(store.serialize_cdr(msg, STEP_TYPE))))
    out.sort(key=lambda m: m[0])
    return out


def raw_series(job: OutputJob, offset: int) -> list[Series]:
    """The decoded input channels of a non-MCAP log as ROS 2 messages (`--mcap-include-input`)."""
    if job.raw is None:
        return []
    out = []
    for role, ch in job.raw.channels.items():
        f, n = ch.fields, len(ch)

        def col(name: str, f: dict[str, Any] = f, n: int = n) -> Any:
            return f.get(name, np.zeros(n))

        stamp = np.asarray(ch.header_ns, dtype=np.int64) + offset
        log = np.asarray(ch.log_ns, dtype=np.int64) + offset
        topic = ch.topic if ch.topic.startswith("/") else f"/input/{role}"
        meta = (("source", ch.topic), ("role", role))
        if role == "imu":
            unset = np.zeros((n, 9))
            unset[:, 0] = -1.0  # REP 145: covariance[0] = -1 means "no such estimate"
            values = {
                "angular_velocity_covariance": unset,
                "linear_acceleration": np.column_stack([col("ax"), col("ay"), col("az")]),
            }
            if all(k in f for k in ("qw", "qx", "qy", "qz")):
                values["orientation"] = np.column_stack([f["qx"], f["qy"], f["qz"], f["qw"]])
            else:
                values |= {
                    "orientation": np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
                    "orientation_covariance": unset,
                }
            out.append(Series(topic, IMU, log, stamp, "imu", cdr.IMU_BODY, values, meta))
        elif role in ("left", "right"):
            values = {
                "force": np.column_stack([col("fx"), col("fy"), col("fz")]),
                "torque": np.column_stack([col("tx"), col("ty"), col("tz")]),
            }
            out.append(Series(topic, WRENCH, log, stamp, FRAME, cdr.WRENCH_BODY, values, meta))
        else:
            values = {"point": np.column_stack([col("x"), col("y"), np.zeros(n)])}
            out.append(Series(topic, POINT, log, stamp, FRAME, cdr.POINT_BODY, values, meta))
    return out


SUFFIX = ".slip.mcap"
OUTPUTS = (SUFFIX,)


def write(job: OutputJob) -> list[Path]:
    """`<stem>.slip.mcap` in the output directory, written atomically."""
    if job.compression not in COMPRESSIONS:
        raise ValueError(
            f"unknown MCAP compression {job.compression!r}; use one of {', '.join(COMPRESSIONS)}"
        )
    analysis = job.analysis
    path = job.path(SUFFIX)
    store = typestore()
    offset = stamp_offset(analysis.estimate.stamp_ns)
    rows = series(job, offset)
    mcap_input = job.include_input and job.log_path is not None and job.log_path.suffix.lower() == ".mcap"
    raw = raw_series(job, offset) if job.include_input and not mcap_input else []
    check_ros_time(*(s.stamp_ns for s in (*rows, *raw)))  # the events and steps lie within the rows'
    events = event_messages(analysis, store, offset)
    with atomic_target(path) as tmp, open(tmp, "wb") as f:
        w = BulkWriter(f, job.compression)
        w.start()
        meta = {
            "stamp_offset_ns": str(offset),
            "timeline": job.timeline,
            "events": str(len(analysis.events)),
            "detector": analysis.detector,
            "evidence": ",".join(analysis.evidence),
            "slip_threshold_n": str(job.threshold()),
        }
        if job.robot is not None:
            meta |= {"mass_kg": str(job.robot.mass), "com_height_m": str(job.robot.com_height)}
        w.add_metadata("vsfs", meta)
        ids = [w.channel(s.topic, s.msgtype, _msgdef(store, s.msgtype), dict(s.metadata)) for s in rows]
        w.write_rows(ids, rows)
        ev_id = w.channel(
            "/vsfs/events",
            EVENT_TYPE,
            _msgdef(store, EVENT_TYPE),
            {"content": "one message per slip event, stamped at its start"},
        )
        w.write_messages((ev_id, i, t, t, data) for i, (t, data) in enumerate(events))
        th_id = w.channel(
            THRESHOLD_TOPIC,
            FLOAT64,
            _msgdef(store, FLOAT64),
            {"unit": "N", "content": "the slip threshold, for plots of |F_slip|"},
        )
        level = threshold_messages(analysis, job.threshold(), offset)
        w.write_messages((th_id, i, t, t, data) for i, (t, data) in enumerate(level))
        step_id = w.channel(
            "/vsfs/steps", STEP_TYPE, _msgdef(store, STEP_TYPE), {"content": "one message per stance"}
        )
        steps = step_messages(analysis, store, offset)
        w.write_messages((step_id, i, t, t, data) for i, (t, data) in enumerate(steps))
        for s in raw:
            w.write_rows([w.channel(s.topic, s.msgtype, _msgdef(store, s.msgtype), dict(s.metadata))], [s])
        if mcap_input:
            assert job.log_path is not None
            _copy_mcap(w, job.log_path)
        w.finish()
    return [path]


def _fields(dtype: np.dtype[Any]) -> Mapping[str, tuple[Any, ...]]:
    """name -> (dtype, offset[, title]) of a structured dtype."""
    fields = dtype.fields
    assert fields is not None, "a structured dtype"
    return fields


def _msgdef(store: Any, msgtype: str) -> bytes:
    text: str = store.generate_msgdef(msgtype, ros_version=2)[0]
    return text.encode()


def _copy_mcap(w: BulkWriter, src: Path) -> None:
    """Copy an MCAP input's schemas, channels, messages and metadata as they are."""
    from mcap.reader import make_reader

    with open(src, "rb") as f:
        reader = make_reader(f)
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}

        def messages() -> Iterator[tuple[int, int, int, int, bytes]]:
            for schema, channel, msg in reader.iter_messages(log_time_order=True):
                if channel.id not in channel_ids:
                    sid = 0
                    if schema is not None:
                        if schema.id not in schema_ids:
                            schema_ids[schema.id] = w.register_schema(
                                schema.name, schema.encoding, schema.data
                            )
                        sid = schema_ids[schema.id]
                    channel_ids[channel.id] = w.register_channel(
                        channel.topic, channel.message_encoding, sid, dict(channel.metadata)
                    )
                yield channel_ids[channel.id], msg.sequence, msg.log_time, msg.publish_time, msg.data

        w.write_messages(messages())
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, dict(meta.metadata))


class BulkWriter(McapFile):
    """An MCAP file whose messages go in chunks built in bulk (the file itself: mcap_file.py).

    Schemas and channels go to the data section unchunked; messages only ever go in chunks written
    here, each followed by its message indexes and listed in the chunk index, so indexed and streaming
    readers both see everything. `enable_data_crcs`: the data section's CRC in DataEnd.
    """

    def __init__(self, stream: BinaryIO, compression: str = "zstd", enable_data_crcs: bool = False) -> None:
        super().__init__(stream, data_crc=enable_data_crcs)
        self.compression = "" if compression == "none" else compression
        self._schemas_by_type: dict[str, int] = {}
        self._compress: Callable[[bytes | memoryview], bytes]
        if self.compression == "zstd":
            import zstandard

            self._compress = zstandard.ZstdCompressor(level=1, threads=-1).compress
        elif self.compression == "lz4":
            import lz4.frame

            self._compress = lambda b: bytes(lz4.frame.compress(b))
        else:
            self._compress = bytes

    def channel(self, topic: str, msgtype: str, msgdef: bytes, metadata: dict[str, str]) -> int:
        if msgtype not in self._schemas_by_type:
            self._schemas_by_type[msgtype] = self.register_schema(msgtype, "ros2msg", msgdef)
        return self.register_channel(topic, "cdr", self._schemas_by_type[msgtype], metadata)

    def write_rows(self, channel_ids: list[int], rows: list[Series]) -> None:
        """Series of equal length interleaved row by row: row k holds message k of every series.

        One reusable buffer of `step` rows is laid out with a structured dtype covering all message
        records of a row; constant bytes (opcodes, lengths, encapsulation, frame ids) are set once,
        and each chunk only overwrites the stamps and values.
        """
        if not rows or len(rows[0]) == 0:
            return
        n = len(rows[0])
        layout, width, constant = _row_layout(channel_ids, rows)
        step = max(1, CHUNK_BYTES // width)
        buf = np.empty(min(step, n), dtype=layout)
        buf.view(np.uint8).reshape(len(buf), width)[:] = constant
        secs = {}
        for s in rows:
            key = id(s.stamp_ns)
            if key not in secs:
                secs[key] = np.divmod(s.stamp_ns, 1_000_000_000)
        for a in range(0, n, step):
            b = min(n, a + step)
            view = buf[: b - a]
            index = {}
            for i, (cid, s) in enumerate(zip(channel_ids, rows, strict=True)):
                sec, nsec = secs[id(s.stamp_ns)]
                view[f"{i}seq"] = np.arange(a, b, dtype=np.uint32)
                view[f"{i}log"] = s.log_ns[a:b]
                view[f"{i}pub"] = s.log_ns[a:b]
                if s.frame_id is not None:
                    view[f"{i}sec"] = sec[a:b]
                    view[f"{i}nanosec"] = nsec[a:b]
                for name, v in s.values.items():
                    if isinstance(v, cdr.Planar):
                        view[f"{i}{name}"] = v.rows(a, b)
                    else:
                        view[f"{i}{name}"] = v[a:b] if np.ndim(v) else v
                offset = _fields(layout)[f"{i}op"][1]
                index[cid] = (s.log_ns[a:b], np.arange(b - a, dtype=np.uint64) * width + offset)
            lo = min(int(s.log_ns[a:b].min()) for s in rows)
            hi = max(int(s.log_ns[a:b].max()) for s in rows)
            self.write_chunk(view.view(np.uint8).reshape(-1), lo, hi, index)

    def write_messages(self, msgs: Iterable[tuple[int, int, int, int, bytes]]) -> None:
        """Variable-size messages (channel, sequence, log, publish, data), packed into chunks."""
        parts: list[bytes] = []
        size = 0
        index: dict[int, tuple[list[int], list[int]]] = {}
        for cid, seq, log, pub, data in msgs:
            parts.append(_MSG_HEADER.pack(_OP_MESSAGE, 22 + len(data), cid, seq, log, pub))
            parts.append(data)
            times, offs = index.setdefault(cid, ([], []))
            times.append(log)
            offs.append(size)
            size += _MSG_HEADER.size + len(data)
            if size >= CHUNK_BYTES:
                self._flush_parts(parts, index)
                parts, size, index = [], 0, {}
        if parts:
            self._flush_parts(parts, index)

    def _flush_parts(self, parts: list[bytes], index: dict[int, tuple[list[int], list[int]]]) -> None:
        arrays = {
            c: (np.asarray(t, dtype=np.int64), np.asarray(o, dtype=np.uint64)) for c, (t, o) in index.items()
        }
        lo = min(int(t.min()) for t, _ in arrays.values())
        hi = max(int(t.max()) for t, _ in arrays.values())
        self.write_chunk(b"".join(parts), lo, hi, arrays)

    def write_chunk(self, records: Any, start: int, end: int, index: ChunkMessageIndex) -> None:
        """Compress one chunk of message records and write it with its message indexes."""
        data = memoryview(records).cast("B") if not isinstance(records, bytes) else records
        compressed = self._compress(data) if self.compression else bytes(data)
        self.add_chunk(data, compressed, self.compression, start, end, index)


def _row_layout(channel_ids: list[int], rows: list[Series]) -> tuple[np.dtype, int, NDArray[np.uint8]]:
    """Structured dtype of one row of message records (fields prefixed by series index), its width
    in bytes, and the row's constant bytes."""
    names: list[str] = []
    formats: list[Any] = []
    offsets: list[int] = []
    base = 0
    for i, s in enumerate(rows):
        msg = cdr.stamped_dtype(s.frame_id, s.body)
        header = (
            ("op", "u1", 0),
            ("len", "<u8", 1),
            ("ch", "<u2", 9),
            ("seq", "<u4", 11),
            ("log", "<u8", 15),
            ("pub", "<u8", 23),
        )
        for name, fmt, off in header:
            names.append(f"{i}{name}")
            formats.append(fmt)
            offsets.append(base + off)
        for name, (dt, off, *_title) in _fields(msg).items():
            names.append(f"{i}{name}")
            formats.append(dt)
            offsets.append(base + _MSG_HEADER.size + off)
        base += _MSG_HEADER.size + msg.itemsize
    layout = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": base})
    row = np.zeros(1, dtype=layout)
    for i, (cid, s) in enumerate(zip(channel_ids, rows, strict=True)):
        msg = cdr.stamped_dtype(s.frame_id, s.body)
        row[f"{i}op"] = _OP_MESSAGE
        row[f"{i}len"] = _MSG_HEADER.size - 9 + msg.itemsize
        row[f"{i}ch"] = cid
        row[f"{i}encap"] = cdr.CDR_LE
        if s.frame_id is not None:
            row[f"{i}frame_len"] = len(s.frame_id.encode()) + 1
            row[f"{i}frame_id"] = s.frame_id.encode()
    return layout, base, row.view(np.uint8)
