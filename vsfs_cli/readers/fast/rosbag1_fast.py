"""The ROS 1 bag reader's fast path: walk the chunks with numpy, decode them with `fastcdr` in batches.

rosbags' `Reader.messages` parses every message record header in Python (≈25k msg/s here, 44 s for a
5-minute 1 kHz bag). The bag's own index says where each message is: after every chunk record come its
index data records, one per connection, with (secs, nsecs, offset) of every message in the
uncompressed chunk. At `offset` the message data record is: u32 header length, header, u32 data length,
data. So per chunk and connection a few numpy gathers find every payload, and `fastcdr.decode_batch`
(ros1 encoding) decodes them where they lie.

A topic is taken here only if its definition has the standard layout (`mcap_fast.standard_layout`) and
every batch decodes; otherwise it comes back None and the generic path (rosbags, message by message)
reads it. Message order is rosbags': by log time, ties by connection (in the bag's order), chunk
position, offset.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import ReaderError

from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers.compat_rosbags import IndexingReader, stream
from vsfs_cli.readers.fast import fastcdr
from vsfs_cli.readers.fast.mcap_fast import Decoded, role_fields, standard_layout
from vsfs_cli.readers.joint_states import JointCollector
from vsfs_cli.readers.messages import normalize_msgtype
from vsfs_cli.readers.transforms import TfCollector

_OP_INDEX_DATA = 0x04


class Declined(Exception):
    """The bag's layout is not what this walker expects: use the generic reader."""


def _fields(header: bytes) -> dict[bytes, bytes]:
    out, at = {}, 0
    while at + 4 <= len(header):
        (n,) = struct.unpack_from("<I", header, at)
        name, _, value = header[at + 4 : at + 4 + n].partition(b"=")
        out[name] = value
        at += 4 + n
    return out


_INDEX_DT = np.dtype([("secs", "<u4"), ("nsecs", "<u4"), ("offset", "<u4")])


def _index_record(f: Any) -> tuple[int, np.ndarray]:
    """The index data record at f's position: (conn id, (secs, nsecs, offset) rows)."""
    (hlen,) = struct.unpack("<I", f.read(4))
    head = _fields(f.read(hlen))
    (dlen,) = struct.unpack("<I", f.read(4))
    if head.get(b"op") != bytes([_OP_INDEX_DATA]) or head.get(b"ver") != struct.pack("<I", 1):
        raise ReaderError("not a version 1 index data record")
    (conn,) = struct.unpack("<I", head[b"conn"])
    data = f.read(dlen)
    if len(data) != dlen or dlen % 12:
        raise ReaderError("index data record cut short")
    return conn, np.frombuffer(data, dtype=_INDEX_DT)


class IndexReader(IndexingReader):
    """rosbags' rosbag1 Reader that keeps each chunk's index as numpy rows (`index_rows`: chunk pos ->
    conn id -> rows) instead of one IndexData object per message (1.4 s for 1M messages). Its own
    `indexes` stay empty, so it cannot iterate messages: the generic path opens a plain Reader."""

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        self.index_rows: dict[int, dict[int, np.ndarray]] = {}

    def on_index_data(self, pos: int, stream: Any) -> None:
        conn, rows = _index_record(stream)
        self.index_rows.setdefault(pos, {})[conn] = rows


def conn_times(reader: IndexReader, conn: int) -> np.ndarray:
    """Every log time (ns) of one connection, from the index."""
    parts = [r[conn] for r in reader.index_rows.values() if conn in r]
    if not parts:
        return np.empty(0, np.int64)
    rows = np.concatenate(parts)
    return rows["secs"].astype(np.int64) * 1_000_000_000 + rows["nsecs"].astype(np.int64)


def _u32(buf: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The little-endian u32 at each of `pos` (all <= len(buf) - 4): one gather from a view with a
    u32 starting at every byte."""
    at = np.ndarray((len(buf) - 3,), dtype="<u4", buffer=buf, strides=(1,))
    u32: np.ndarray = at[pos].astype(np.int64)
    return u32


GROUP_BYTES = 4 << 20  # chunk bytes decoded together: few numpy calls, and they stay in the CPU caches


_Piece = tuple[
    np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]
]  # time ns, chunk pos, offset, fields
_First = tuple[int, int, int, bytes]  # a connection's first message: time, chunk pos, offset, payload


def read_fast(
    reader: IndexReader,
    topics: Sequence[str],
    window: LogWindow | None = None,
    tf: TfCollector | None = None,
    raw: dict[str, tuple[list[int], list[bytes]]] | None = None,
    joints: Mapping[str, JointCollector] | None = None,
) -> dict[str, tuple[Decoded, bytes] | None]:
    """Decode `topics` of an opened rosbags rosbag1 Reader. topic -> (Decoded, the first message's
    payload, for its frame_id), or None where the generic decoder must be used. Declined if the
    chunks are not laid out as the index says.

    The chunks holding wanted messages are read in position order, in groups of about GROUP_BYTES
    joined into one buffer, and each connection's messages of a group are decoded in one batch.
    window: chunks whose time range (the bag's chunk info) misses it are not read (the caller cuts
    the messages of the chunks that straddle its ends).
    tf: the collector of the TF topics registered with it (standard definitions: the caller checks),
    fed in the same walk, each group's other connections first (they tell it their frames); TF is
    read whole, so with it every chunk is read.
    raw: topic -> ([], []) for topics whose payloads are only gathered in the same walk (log times,
    payloads, in rosbags' message order), e.g. /robot_description.
    joints: topic -> the collector of a /joint_states topic, fed each group's messages in the same
    walk (keyed into rosbags' message order where the walk's differs), so no payload is kept."""
    conns, out = _standard_connections(reader, topics)
    tf_conns = {c.id: c for c in reader.connections if tf is not None and c.topic in tf.topics}
    raw_conns = {c.id: c for c in reader.connections if raw and c.topic in raw}
    joint_conns = {c.id: c for c in reader.connections if joints and c.topic in joints}
    pieces, first, failed = _decode_chunks(reader, conns, window if tf is None else None, tf, tf_conns,
                                           raw_conns, raw, joint_conns, joints)  # fmt: skip
    for topic in topics:
        if topic in out:
            continue
        cids = [c for c in conns if conns[c].topic == topic]
        if any(c in failed for c in cids) or not any(pieces[c] for c in cids):
            out[topic] = None
            continue
        out[topic] = _merged(cids, pieces, first, normalize_msgtype(conns[cids[0]].msgtype))
        for c in cids:  # merged: its pieces go now, not when every topic is (the bag's peak held both)
            pieces[c] = []
    return out


def _standard_connections(
    reader: IndexReader, topics: Sequence[str]
) -> tuple[dict[int, Any], dict[str, tuple[Decoded, bytes] | None]]:
    """The connections of the topics whose definitions have the standard layout (one type per topic),
    and None for every other topic."""
    conns: dict[int, Any] = {}
    out: dict[str, tuple[Decoded, bytes] | None] = {}
    for topic in topics:
        mine = [c for c in reader.connections if c.topic == topic]
        ok = (
            bool(mine)
            and all(standard_layout(c.msgtype, "ros1msg", c.msgdef.data.encode()) for c in mine)
            and len({normalize_msgtype(c.msgtype) for c in mine}) == 1
        )
        if ok:
            conns.update({c.id: c for c in mine})
        else:
            out[topic] = None
    return conns, out


def _decode_chunks(
    reader: IndexReader,
    conns: dict[int, Any],
    window: LogWindow | None = None,
    tf: TfCollector | None = None,
    tf_conns: dict[int, Any] | None = None,
    raw_conns: dict[int, Any] | None = None,
    raw: dict[str, tuple[list[int], list[bytes]]] | None = None,
    joint_conns: dict[int, Any] | None = None,
    joints: Mapping[str, JointCollector] | None = None,
) -> tuple[dict[int, list[_Piece]], dict[int, _First], set[int]]:
    """Every wanted connection's messages decoded group by group: per connection its pieces, its first
    message, and the connections some batch of which did not decode (their pieces are dropped)."""
    inside = None
    if window is not None:
        inside = {c.pos for c in reader.chunk_infos if window.overlaps(c.start_time, c.end_time)}
    tf_conns, raw_conns, joint_conns = tf_conns or {}, raw_conns or {}, joint_conns or {}
    positions = sorted(
        pos
        for pos, rows in reader.index_rows.items()
        if any(c in conns or c in tf_conns or c in raw_conns or c in joint_conns for c in rows)
        and (inside is None or pos in inside)
    )
    raw_entries = {cid: _entries(reader, positions, cid) for cid in raw_conns}
    raw_seq = _generic_order(raw_entries, raw_conns, positions)
    joint_entries = {cid: _entries(reader, positions, cid) for cid in joint_conns}
    joint_seq = _generic_order(joint_entries, joint_conns, positions)
    for topic, collector in (joints or {}).items():  # sizes its columns once
        collector.expect(sum(len(joint_entries[c][2]) for c in joint_conns if joint_conns[c].topic == topic))
    gathered: dict[int, tuple[list[np.ndarray], list[bytes]]] = {cid: ([], []) for cid in raw_conns}
    entries = {cid: _entries(reader, positions, cid) for cid in conns}
    tf_entries = {cid: _entries(reader, positions, cid) for cid in tf_conns}
    tf_seq = _generic_order(tf_entries, tf_conns, positions)
    if tf is not None:  # sizes its columns once
        for topic in {c.topic for c in tf_conns.values()}:
            tf.expect(topic, sum(len(tf_entries[c][2]) for c in tf_conns if tf_conns[c].topic == topic))
    pieces: dict[int, list[_Piece]] = {c: [] for c in conns}
    first: dict[int, _First] = {}
    failed: set[int] = set()
    for lo, hi, buf, base, end in _groups(reader, positions):
        for cid, (chunk_no, offs, t) in entries.items():
            if cid in failed:
                continue
            a, b = np.searchsorted(chunk_no, [lo, hi])
            if a == b:
                continue
            msgtype = normalize_msgtype(conns[cid].msgtype)
            got = _decode_group(buf, base, end, chunk_no[a:b] - lo, offs[a:b], msgtype)
            if got is None:
                failed.add(cid)
                pieces[cid] = []
                continue
            decoded, start, dlen = got
            pos = np.asarray(positions, dtype=np.int64)[chunk_no[a:b]]
            pieces[cid].append((t[a:b], pos, offs[a:b], decoded))
            k = int(np.argmin(t[a:b]))  # first minimum: the earliest (chunk, offset) among equal times
            cand = (int(t[a + k]), int(pos[k]), int(offs[a + k]))
            if cid not in first or cand < first[cid][:3]:
                first[cid] = (*cand, bytes(buf[int(start[k]) : int(start[k] + dlen[k])]))
            if tf is not None:
                tf.want([fastcdr.header_frame_id(first[cid][3], "ros1") or ""], source=conns[cid].topic)
        for cid, (chunk_no, offs, t) in tf_entries.items() if tf is not None else ():
            a, b = np.searchsorted(chunk_no, [lo, hi])
            if a < b:
                start, dlen = _records(buf, base, end, chunk_no[a:b] - lo, offs[a:b])
                key = tf_seq[cid]
                tf.add(tf_conns[cid].topic, buf, start, dlen, t[a:b], None if key is None else key[a:b])  # type: ignore[union-attr]
        for cid, (chunk_no, offs, t) in joint_entries.items():
            a, b = np.searchsorted(chunk_no, [lo, hi])
            if a < b:
                start, dlen = _records(buf, base, end, chunk_no[a:b] - lo, offs[a:b])
                key = joint_seq[cid]
                (joints or {})[joint_conns[cid].topic].add(
                    buf, start, dlen, t[a:b], None if key is None else key[a:b]
                )
        for cid, (chunk_no, offs, t) in raw_entries.items():
            a, b = np.searchsorted(chunk_no, [lo, hi])
            if a < b:
                start, dlen = _records(buf, base, end, chunk_no[a:b] - lo, offs[a:b])
                gathered[cid][0].append(t[a:b])
                data = buf.tobytes() if not isinstance(buf, bytes) else buf
                gathered[cid][1].extend(
                    data[s : s + n] for s, n in zip(start.tolist(), dlen.tolist(), strict=True)
                )
    for topic, (out_times, out_payloads) in (raw or {}).items():
        cids = [c for c in raw_conns if raw_conns[c].topic == topic]
        times = np.concatenate([t for c in cids for t in gathered[c][0]] or [np.empty(0, np.int64)])
        payloads = [p for c in cids for p in gathered[c][1]]
        keys = [raw_seq[c] for c in cids]
        if any(k is not None for k in keys):  # into rosbags' order (by time, then connection, position)
            seq = np.concatenate([np.arange(len(gathered[c][1])) if k is None else k
                                  for k, c in zip(keys, cids, strict=True)])  # fmt: skip
            order = np.argsort(seq, kind="stable")
            times, payloads = times[order], [payloads[i] for i in order.tolist()]
        out_times.extend(times.tolist())
        out_payloads.extend(payloads)
    return pieces, first, failed


def _generic_order(
    entries: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]], conns: dict[int, Any], positions: list[int]
) -> dict[int, np.ndarray | None]:
    """Per connection, each message's place in its topic as rosbags orders them (by log time, ties by
    connection in the bag's order, then chunk position and offset); None where that is the walk's
    order (one connection, time-ordered in the file)."""
    out: dict[int, np.ndarray | None] = {}
    pos = np.asarray(positions, dtype=np.int64)
    for topic in {c.topic for c in conns.values()}:
        cids = [c for c in conns if conns[c].topic == topic]
        t = np.concatenate([entries[c][2] for c in cids])
        at = np.concatenate([pos[entries[c][0]] if len(pos) else entries[c][0] for c in cids])
        offs = np.concatenate([entries[c][1] for c in cids])
        rank = np.concatenate([np.full(len(entries[c][2]), k) for k, c in enumerate(cids)])
        seq = np.empty(len(t), dtype=np.int64)
        seq[np.lexsort((offs, at, rank, t))] = np.arange(len(t))
        for c, part in zip(
            cids, np.split(seq, np.cumsum([len(entries[c][2]) for c in cids])[:-1]), strict=True
        ):
            out[c] = part
        if len(cids) == 1 and not bool(np.any(np.diff(seq) < 0)):
            out[cids[0]] = None
    return out


def _merged(
    cids: list[int], pieces: dict[int, list[_Piece]], first: dict[int, _First], msgtype: str
) -> tuple[Decoded, bytes]:
    """One topic's connections merged in rosbags' message order, and the first message's payload."""
    parts = [p for c in cids for p in pieces[c]]
    log_ns = np.concatenate([p[0] for p in parts])
    pos = np.concatenate([p[1] for p in parts])
    offs = np.concatenate([p[2] for p in parts])
    # rosbags merges the connections' indexes by time only: ties go to the earlier connection
    rank = np.concatenate([np.full(len(p[0]), k) for k, c in enumerate(cids) for p in pieces[c]])
    order = _order((offs, pos, rank, log_ns))
    # field by field, each piece's column let go once joined: one field's copy at a time, not the topic's
    merged = {k: np.concatenate([p[3].pop(k) for p in parts]) for k in list(parts[0][3])}
    if order is not None:
        log_ns, merged = log_ns[order], {k: v[order] for k, v in merged.items()}
    header_ns = merged.pop("header_ns").astype(np.int64)
    payload = min((first[c][0], k, *first[c][1:]) for k, c in enumerate(cids) if c in first)[-1]
    return (header_ns, log_ns, role_fields(msgtype, merged)), payload


def _entries(
    reader: IndexReader, positions: list[int], cid: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One connection's messages from the index: (chunk number in `positions`, offset in the chunk,
    log time ns), ordered by chunk then offset."""
    parts = [(k, reader.index_rows[p][cid]) for k, p in enumerate(positions) if cid in reader.index_rows[p]]
    if not parts:
        return np.empty(0, np.int64), np.empty(0, np.int64), np.empty(0, np.int64)
    rows = np.concatenate([r for _, r in parts])
    chunk_no = np.concatenate([np.full(len(r), k, dtype=np.int64) for k, r in parts])
    offs = rows["offset"].astype(np.int64)
    t = rows["secs"].astype(np.int64) * 1_000_000_000 + rows["nsecs"].astype(np.int64)
    order = _order((offs, chunk_no))
    return (chunk_no, offs, t) if order is None else (chunk_no[order], offs[order], t[order])


def _order(keys: tuple[np.ndarray, ...]) -> np.ndarray | None:
    """np.lexsort(keys) (last key primary), or None if the rows are in that order already (the
    usual case: the index lists a chunk's messages by offset, a bag is written in time order)."""
    if len(keys[0]) < 2:
        return None
    ahead = np.zeros(len(keys[0]) - 1, dtype=bool)  # decided: the next row is greater
    for key in reversed(keys):
        d = np.diff(key)
        if bool(np.any(d[~ahead] < 0)):
            return np.lexsort(keys)
        ahead |= d > 0
    return None


def _groups(
    reader: IndexReader, positions: list[int]
) -> Iterator[tuple[int, int, np.ndarray, np.ndarray, np.ndarray]]:
    """The chunks at `positions` decompressed, in runs [lo, hi) of about GROUP_BYTES joined into one
    buffer: (lo, hi, buffer, start and end of each chunk in it)."""
    f = stream(reader)
    assert f is not None
    datas: list[bytes] = []
    lo, size = 0, 0
    for k, pos in enumerate(positions):
        chunk = reader.chunks[pos]
        f.seek(chunk.datapos)
        datas.append(chunk.decompressor(f.read(chunk.datasize)))
        size += len(datas[-1])
        if size >= GROUP_BYTES or k == len(positions) - 1:
            lens = np.fromiter(map(len, datas), dtype=np.int64, count=len(datas))
            end = np.cumsum(lens)
            buf = np.frombuffer(datas[0] if len(datas) == 1 else b"".join(datas), dtype=np.uint8)
            yield lo, k + 1, buf, end - lens, end
            datas, lo, size = [], k + 1, 0


def _records(
    buf: np.ndarray, base: np.ndarray, end: np.ndarray, chunk: np.ndarray, offs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The data (start, length) of the message data records at (chunk, offset). Declined if a record
    reaches past its chunk."""
    at, limit = base[chunk] + offs, end[chunk]
    if bool(np.any(at + 8 > limit)):
        raise Declined("index offset beyond the chunk")
    hlen = _u32(buf, at)
    if bool(np.any(at + 8 + hlen > limit)):
        raise Declined("record header beyond the chunk")
    dlen = _u32(buf, at + 4 + hlen)
    start = at + 8 + hlen
    if bool(np.any(start + dlen > limit)):
        raise Declined("record data beyond the chunk")
    return start, dlen


def _decode_group(
    buf: np.ndarray, base: np.ndarray, end: np.ndarray, chunk: np.ndarray, offs: np.ndarray, msgtype: str
) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray] | None:
    """Decode the message data records at (chunk, offset): (fields, data start, data length), None if
    fastcdr declines them. Declined if a record reaches past its chunk (`_records`)."""
    start, dlen = _records(buf, base, end, chunk, offs)
    decoded = fastcdr.decode_batch(msgtype, (buf, start, dlen), "ros1")
    return None if decoded is None else (decoded, start, dlen)
