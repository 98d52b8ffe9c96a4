"""The ROS 1 bag reader's fast path: walk the chunks with numpy, decode them with `fastcdr` in batches.

rosbags' `Reader.messages` parses every message record header in Python (≈25k msg/s here, 44 s for a
5-minute 1 kHz bag). The bag's own index says where each message is: after every chunk record come its
index data records, one per connection, with (secs, nsecs, offset) of every message in the
uncompressed chunk. At `offset` the message data record is: u32 header length, header, u32 data length,
data. So per chunk and connection a few numpy gathers find every payload, and `fastcdr.decode_batch`
(ros1 encoding) decodes them where they lie.

A topic is taken here only if its definition has the standard layout (`mcap_fast.standard_layout`) and
every batch decodes; otherwise it comes back None and the generic path (rosbags, message by message)
reads it. Message order is rosbags': by log time, ties by chunk position then offset.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import Reader, ReaderError

from vsfs_cli.readers import fastcdr
from vsfs_cli.readers.mcap_fast import Decoded, role_fields, standard_layout
from vsfs_cli.readers.messages import normalize_msgtype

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


class IndexReader(Reader):  # type: ignore[misc]
    """rosbags' rosbag1 Reader that keeps each chunk's index as numpy rows (`index_rows`: chunk pos ->
    conn id -> rows) instead of one IndexData object per message (1.4 s for 1M messages). Its own
    `indexes` stay empty, so it cannot iterate messages: the generic path opens a plain Reader."""

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        self.index_rows: dict[int, dict[int, np.ndarray]] = {}

    def read_index_data(self, pos: int, indexes: object) -> None:
        conn, rows = _index_record(self.bio)
        self.index_rows.setdefault(pos, {})[conn] = rows


def conn_times(reader: IndexReader, conn: int) -> np.ndarray:
    """Every log time (ns) of one connection, from the index."""
    parts = [r[conn] for r in reader.index_rows.values() if conn in r]
    if not parts:
        return np.empty(0, np.int64)
    rows = np.concatenate(parts)
    return rows["secs"].astype(np.int64) * 1_000_000_000 + rows["nsecs"].astype(np.int64)


def _u32(buf: np.ndarray, pos: np.ndarray) -> np.ndarray:
    b = buf[pos[:, None] + np.arange(4)].astype(np.int64)
    return b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16) | (b[:, 3] << 24)


def read_fast(reader: IndexReader, topics: Sequence[str]) -> dict[str, tuple[Decoded, bytes] | None]:
    """Decode `topics` of an opened rosbags rosbag1 Reader. topic -> (Decoded, the first message's
    payload, for its frame_id), or None where the generic decoder must be used. Declined if the
    chunks are not laid out as the index says."""
    conns: dict[int, Any] = {}
    out: dict[str, tuple[Decoded, bytes] | None] = {}
    for topic in topics:
        mine = [c for c in reader.connections if c.topic == topic]
        ok = bool(mine) and all(
            standard_layout(c.msgtype, "ros1msg", c.msgdef.data.encode()) for c in mine
        ) and len({normalize_msgtype(c.msgtype) for c in mine}) == 1
        if ok:
            conns.update({c.id: c for c in mine})
        else:
            out[topic] = None
    # per connection: pieces of (time ns, chunk pos, offset, decoded fields, first payload)
    pieces: dict[int, list[tuple[np.ndarray, int, np.ndarray, dict[str, np.ndarray]]]]
    pieces = {c: [] for c in conns}
    first: dict[int, tuple[int, int, int, bytes]] = {}  # conn -> (time, chunk pos, offset, payload)
    failed: set[int] = set()
    f = reader.bio
    for info in sorted(reader.chunk_infos, key=lambda i: i.pos):
        if not any(c in conns and c not in failed for c in info.connection_counts):
            continue
        chunk = reader.chunks[info.pos]
        f.seek(chunk.datapos)
        data = chunk.decompressor(f.read(chunk.datasize))
        index = reader.index_rows.get(info.pos, {})
        buf = np.frombuffer(data, dtype=np.uint8)
        for cid, rows in index.items():
            if cid not in conns or cid in failed or len(rows) == 0:
                continue
            offs = np.sort(rows["offset"].astype(np.int64))  # (chunk pos, offset) order
            order = np.argsort(rows["offset"], kind="stable")
            rows = rows[order]
            if int(offs.max()) + 8 > len(buf):
                raise Declined("index offset beyond the chunk")
            hlen = _u32(buf, offs)
            if int((offs + 8 + hlen).max()) > len(buf):
                raise Declined("record header beyond the chunk")
            dlen = _u32(buf, offs + 4 + hlen)
            start = offs + 8 + hlen
            if int((start + dlen).max()) > len(buf):
                raise Declined("record data beyond the chunk")
            msgtype = normalize_msgtype(conns[cid].msgtype)
            decoded = fastcdr.decode_batch(msgtype, (buf, start, dlen), "ros1")
            if decoded is None:
                failed.add(cid)
                pieces[cid] = []
                continue
            t = rows["secs"].astype(np.int64) * 1_000_000_000 + rows["nsecs"].astype(np.int64)
            pieces[cid].append((t, info.pos, offs, decoded))
            k = int(np.argmin(t))  # first minimum: the earliest offset among equal times
            cand = (int(t[k]), info.pos, int(offs[k]))
            if cid not in first or cand < first[cid][:3]:
                first[cid] = (*cand, bytes(data[int(start[k]) : int(start[k] + dlen[k])]))
    for topic in topics:
        if topic in out:
            continue
        cids = [c for c in conns if conns[c].topic == topic]
        if any(c in failed for c in cids):
            out[topic] = None
            continue
        parts = [p for c in cids for p in pieces[c]]
        if not parts:
            out[topic] = None
            continue
        log_ns = np.concatenate([p[0] for p in parts])
        pos = np.concatenate([np.full(len(p[0]), p[1], dtype=np.int64) for p in parts])
        offs = np.concatenate([p[2] for p in parts])
        order = np.lexsort((offs, pos, log_ns))
        merged = {k: np.concatenate([p[3][k] for p in parts])[order] for k in parts[0][3]}
        header_ns = merged.pop("header_ns").astype(np.int64)
        msgtype = normalize_msgtype(conns[cids[0]].msgtype)
        payload = min(first[c] for c in cids if c in first)[3]
        out[topic] = ((header_ns, log_ns[order], role_fields(msgtype, merged)), payload)
    return out
