"""The MCAP reader's fast path: `mcap_records` finds the payloads, `fastcdr` decodes them in batches.

A topic is read here only if every one of its channels is CDR with a ros2msg/ros2idl schema whose
field layout is the standard one (checked by parsing the schema, not trusting its name), and every
batch of it decodes through the fixed-layout path. Otherwise the topic comes back as None and the
caller reads it with the generic decoder, so the result never depends on which path ran: the fields
are built exactly as `messages.extract` builds them (tested side by side).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
from mcap.records import Channel as McapChannel
from mcap.records import Schema

from vsfs_cli.model.signals import F64, I64
from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers.fast import fastcdr
from vsfs_cli.readers.fast.mcap_records import ChunkMessages, iter_chunks
from vsfs_cli.readers.joint_states import JointCollector
from vsfs_cli.readers.messages import (
    EXTRACTORS,
    IMU,
    POINT,
    VECTOR,
    WRENCH,
    normalize_msgtype,
    orientation_fields,
)
from vsfs_cli.readers.transforms import TfCollector

Decoded = tuple[I64, I64, dict[str, F64]]  # header_ns (0 where unset), log_ns, fields


_HEADER = ("int32", "uint32", "string")  # header.stamp.sec, header.stamp.nanosec, header.frame_id
# Each type flattened to its primitive fields in wire order: what fastcdr's layouts assume.
FLAT_LAYOUTS: dict[str, tuple[str, ...]] = {
    IMU: (
        *_HEADER,
        *("float64",) * 4,
        "float64[9]",
        *("float64",) * 3,
        "float64[9]",
        *("float64",) * 3,
        "float64[9]",
    ),
    WRENCH: (*_HEADER, *("float64",) * 6),
    POINT: (*_HEADER, *("float64",) * 3),
    VECTOR: (*_HEADER, *("float64",) * 3),
}


class NotFastDecodable(Exception):
    """The fast path cannot take this read (a type it has no layout for); the generic decoder must.
    The one condition `McapLog` falls back on: anything else is an error of the file."""


# ROS 1 definitions leave `time` to rosbags' builtin Time (uint32 secs, uint32 nsecs on the wire).
_ROS1_BUILTINS = {"builtin_interfaces/msg/Time": ("uint32", "uint32")}
_ROS1_HEADER = ("uint32", "uint32", "uint32", "string")  # seq, stamp.secs, stamp.nsecs, frame_id


def flatten(
    types: Mapping[str, object], name: str, builtins: Mapping[str, tuple[str, ...]] | None = None
) -> tuple[str, ...] | None:
    """rosbags field definitions -> primitive types in wire order ("float64[9]" for arrays); None for
    anything with sequences or unknown nested types (`builtins`: types the definitions leave out)."""
    out: list[str] = []
    entry = types.get(name)
    if entry is None:
        return builtins.get(name) if builtins else None
    for _, (node, desc) in entry[1]:  # type: ignore[index]
        kind = node.name
        if kind == "BASE":
            out.append(desc[0] if desc[0] != "string" or desc[1] == 0 else "bounded string")
        elif kind == "NAME":
            sub = flatten(types, desc, builtins)
            if sub is None:
                return None
            out += sub
        elif kind == "ARRAY" and desc[0][0].name == "BASE":
            out.append(f"{desc[0][1][0]}[{desc[1]}]")
        else:
            return None
    return tuple(out)


@lru_cache(maxsize=64)
def standard_layout(schema_name: str, schema_encoding: str, schema_data: bytes) -> bool:
    """True if the schema's wire layout for `schema_name` is the one fastcdr decodes (checked by
    parsing the schema text, not trusting its name)."""
    msgtype = normalize_msgtype(schema_name)
    if msgtype not in FLAT_LAYOUTS or msgtype not in EXTRACTORS:
        return False
    if schema_encoding not in ("ros2msg", "ros2idl", "ros1msg"):
        return False
    types = fastcdr.schema_types(schema_encoding, schema_data, msgtype)
    if types is None:
        return False
    if schema_encoding == "ros1msg":
        want = _ROS1_HEADER + FLAT_LAYOUTS[msgtype][len(_HEADER) :]
        return flatten(types, msgtype, _ROS1_BUILTINS) == want
    return flatten(types, msgtype) == FLAT_LAYOUTS[msgtype]


_SCHEMA_FOR = {"cdr": ("ros2msg", "ros2idl"), "ros1": ("ros1msg",)}


def decode_payloads(
    message_encoding: str, schema_name: str, schema_encoding: str, schema_data: bytes, payloads: object
) -> tuple[I64, dict[str, F64]] | None:
    """One channel's payloads (a sequence of bytes, or (buffer, offsets, lengths)) -> (header_ns,
    fields at the default paths) as `messages.extract` gives them, or None where the generic decoder
    must run (not cdr/ros1, a non-standard schema, a batch outside the fixed layout)."""
    if schema_encoding not in _SCHEMA_FOR.get(message_encoding, ()):
        return None
    if not standard_layout(schema_name, schema_encoding, bytes(schema_data)):
        return None
    msgtype = normalize_msgtype(schema_name)
    decoded = fastcdr.decode_batch(msgtype, payloads, message_encoding)  # type: ignore[arg-type]
    if decoded is None:
        return None
    header_ns = decoded.pop("header_ns").astype(np.int64)
    return header_ns, role_fields(msgtype, decoded)


def role_fields(msgtype: str, decoded: Mapping[str, np.ndarray]) -> dict[str, F64]:
    """fastcdr's output -> the fields `messages.extract` gives for the same messages."""
    if msgtype == IMU:
        fields = {k: decoded[k] for k in ("ax", "ay", "az", "wx", "wy", "wz")}
        quat = [decoded[k] for k in ("qw", "qx", "qy", "qz")]
        fields.update(orientation_fields(quat, decoded["orientation_cov0"]))
        return fields
    if msgtype == WRENCH:
        return {k: decoded[k] for k in ("fx", "fy", "fz", "tx", "ty", "tz")}
    if msgtype in (POINT, VECTOR):
        return {"x": decoded["x"], "y": decoded["y"]}
    raise NotFastDecodable(f"no fast layout for {msgtype}")


FastTopic = tuple[Decoded, bytes]  # a topic's messages, and the payload of its first one (frame_id)


class _Column:
    """One channel's decoded messages, written straight into arrays sized from the summary's count
    (grown if that count is short): no per-chunk pieces and no concatenation, so the read's output is
    in memory once. Also keeps the payload of the channel's first message at its minimum log time."""

    def __init__(self, msgtype: str, capacity: int) -> None:
        self.msgtype, self.n = msgtype, 0
        names = ("log_ns", "header_ns", *fastcdr.field_names(msgtype))
        size = max(capacity, 1)
        self.arrays = {k: np.empty(size, np.int64 if k.endswith("_ns") else np.float64) for k in names}
        self.first: tuple[int, int, int, bytes] | None = None  # log_ns, chunk number, offset, payload

    def add(self, chunk: int, data: bytes, log_ns: I64, offs: I64, lens: I64) -> bool:
        """Decode one chunk's messages of this channel; False if fastcdr declines them."""
        n, start = len(log_ns), self.n
        if n == 0:
            return True
        self._reserve(start + n)
        view = {k: a[start : start + n] for k, a in self.arrays.items()}
        if fastcdr.decode_batch(self.msgtype, (data, offs, lens), out=view) is None:
            return False
        view["log_ns"][:] = log_ns
        self.n += n
        # The generic reader takes the topic's first message (file order) at its minimum log time.
        i = int(np.argmin(log_ns))
        key = (int(log_ns[i]), chunk, int(offs[i]))
        if self.first is None or key < self.first[:3]:
            self.first = (*key, data[offs[i] : offs[i] + lens[i]])
        return True

    def _reserve(self, size: int) -> None:
        cap = len(self.arrays["log_ns"])
        if size > cap:  # the summary's count was short (a damaged or odd file): grow geometrically
            cap = max(size, 2 * cap)
            self.arrays = {k: _resized(a, self.n, cap) for k, a in self.arrays.items()}

    def result(self) -> dict[str, np.ndarray]:
        n = self.n
        return {k: a if len(a) == n else a[:n].copy() for k, a in self.arrays.items()}


def _resized(a: np.ndarray, n: int, cap: int) -> np.ndarray:
    out = np.empty(cap, a.dtype)
    out[:n] = a[:n]
    return out


def read_fast(
    path: Path,
    topics: Sequence[str],
    channels: Mapping[int, McapChannel],
    schemas: Mapping[int, Schema],
    counts: Mapping[int, int] | None = None,
    salvage: bool = False,
    window: LogWindow | None = None,
    tf: TfCollector | None = None,
    tf_topics: Sequence[str] = (),
    joints: Mapping[str, JointCollector] | None = None,
) -> dict[str, FastTopic | None]:
    """Decode `topics` (channels, schemas and message counts from the summary). topic -> FastTopic, or
    None where the generic decoder must be used. Messages in file order, channels of one topic in
    `channels` order. The first payload is that of the first message in file order at the topic's
    minimum log time: the one `McapLog` used to fetch through mcap's iter_messages.
    salvage: a damaged chunk ends the read instead of raising (see `mcap_records.iter_chunks`).
    window: chunks whose messages all lie outside it are skipped unread (the caller cuts the rest).
    tf: the collector of `tf_topics` (registered with it; their channels CDR or ROS 1 with the
    standard TFMessage schema), fed in the same walk, after each chunk's other channels, which tell
    it their frames first.
    joints: topic -> the collector of a /joint_states topic, fed each chunk's messages in the same walk
    (in file order: as mcap's iter_messages gives them), so no payload is kept."""
    by_topic: dict[str, list[int]] = {t: [] for t in topics}
    for cid, ch in channels.items():
        if ch.topic in by_topic:
            by_topic[ch.topic].append(cid)
    msgtypes: dict[int, str] = {}
    fallback: set[str] = set()
    for topic, cids in by_topic.items():
        for cid in cids:
            ch = channels[cid]
            schema = schemas.get(ch.schema_id)
            if (
                schema is None
                or ch.message_encoding != "cdr"
                or not standard_layout(schema.name, schema.encoding, bytes(schema.data))
            ):
                fallback.add(topic)
            else:
                msgtypes[cid] = normalize_msgtype(schema.name)
    wanted = {cid for topic, cids in by_topic.items() if topic not in fallback for cid in cids}
    # TF: channels of one topic one after the other, each in file order (as the generic path has it)
    tf_rank = {cid: k for k, cid in enumerate(c for c, ch in channels.items() if ch.topic in tf_topics)}
    tf_seen = dict.fromkeys(tf_rank, 0)
    gather = {cid: joints[ch.topic] for cid, ch in channels.items() if joints and ch.topic in joints}
    # A damaged summary's count must not allocate without bound: at most one message per 16 bytes
    # of file up front (messages beyond that, e.g. extremely well compressed ones, grow the arrays).
    most = Path(path).stat().st_size // 16
    columns = {cid: _Column(msgtypes[cid], min((counts or {}).get(cid, 0), most)) for cid in wanted}
    failed: set[int] = set()
    for k, chunk in enumerate(
        iter_chunks(
            path,
            lambda ch: ch.id in wanted or ch.id in tf_rank or ch.id in gather,
            salvage=salvage,
            window=window,
            channels=channels,
        )
    ):
        buf = None
        for cid, (log_ns, offs, lens) in chunk.channels.items():
            if cid in gather:
                buf = np.frombuffer(chunk.data, dtype=np.uint8) if buf is None else buf
                gather[cid].add(buf, offs, lens, log_ns)
            if cid in failed or cid not in wanted:
                continue
            if not columns[cid].add(k, chunk.data, log_ns, offs, lens):
                failed.add(cid)
                columns[cid] = _Column(msgtypes[cid], 0)  # free its arrays
            elif tf is not None and (first := columns[cid].first) is not None:
                tf.want([fastcdr.header_frame_id(first[3]) or ""], source=channels[cid].topic)
        if tf is not None:
            _add_tf(tf, chunk, channels, tf_rank, tf_seen)
    out: dict[str, FastTopic | None] = {}
    for topic, cids in by_topic.items():
        if topic in fallback or any(c in failed for c in cids) or not cids:
            out[topic] = None
        else:
            out[topic] = _merged(msgtypes[cids[0]], [columns[c] for c in cids])
    return out


def _add_tf(
    tf: TfCollector,
    chunk: ChunkMessages,
    channels: Mapping[int, McapChannel],
    rank: dict[int, int],
    seen: dict[int, int],
) -> None:
    """One chunk's TF messages into the collector, keyed (channel rank, message number) so that the
    table comes out in the generic path's order."""
    buf = None
    for cid, (log_ns, offs, lens) in chunk.channels.items():
        if cid not in rank or not len(log_ns):
            continue
        if buf is None:
            buf = np.frombuffer(chunk.data, dtype=np.uint8)
        topic = channels[cid].topic
        one = sum(channels[c].topic == topic for c in rank) == 1  # then file order is the order
        seq = None if one else (rank[cid] << 40) + seen[cid] + np.arange(len(log_ns), dtype=np.int64)
        seen[cid] += len(log_ns)
        tf.add(topic, buf, offs, lens, log_ns, seq)


def _merged(msgtype: str, columns: list[_Column]) -> FastTopic:
    """The channels of one topic, one after the other (as the generic path merges them)."""
    filled = [c for c in columns if c.n]
    if not filled:
        return (np.empty(0, np.int64), np.empty(0, np.int64), {}), b""
    parts = [c.result() for c in filled]
    merged = parts[0] if len(parts) == 1 else {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    first = min(c.first for c in filled if c.first is not None)
    log_ns, header_ns = merged.pop("log_ns"), merged.pop("header_ns")
    return (header_ns, log_ns, role_fields(msgtype, merged)), first[3]
