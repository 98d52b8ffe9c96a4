"""ROS 1 bags without a usable index: a recorder killed before it closed the bag (index position 0),
or a bag cut short (the index it points to is gone). The records are walked from the start instead.

Format 2.0: the magic line, then records `u32 header length, header (u32-length-prefixed name=value
fields, op among them), u32 data length, data`. Chunks (op 5) hold connection (op 7) and message data
(op 2) records, compressed as a whole (none, bz2 or lz4 frames); index data (op 4) follows each
chunk; the index section (connections, chunk infos) comes last. A chunk the end of the file cuts is
decompressed as far as its compression allows and its complete records are kept. The input is only
read: nothing is written into it (`rosbag reindex` would).
"""

from __future__ import annotations

import bz2
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vsfs_cli.errors import InputError
from vsfs_cli.model.signals import Salvage
from vsfs_cli.readers.metering import open_read
from vsfs_cli.readers.salvage import Tally, partial_decompress

MAGIC = b"#ROSBAG V2.0\n"
_OP_MESSAGE, _OP_BAG_HEADER, _OP_INDEX, _OP_CHUNK, _OP_CHUNK_INFO, _OP_CONNECTION = 2, 3, 4, 5, 6, 7
MAX_CHUNK_BYTES = 1 << 30  # a chunk claiming more uncompressed is damaged (recorders write ~1 MB)


@dataclass(frozen=True)
class Connection:
    """A connection record: its topic, type and message definition (ros1msg text)."""

    id: int
    topic: str
    msgtype: str
    msgdef: str


@dataclass
class ScannedBag:
    """What the walk found: connections in the order met, per connection the log times and payloads
    of its messages in file order, and the account of the salvage."""

    connections: dict[int, Connection] = field(default_factory=dict)
    times: dict[int, list[int]] = field(default_factory=dict)
    payloads: dict[int, list[bytes]] = field(default_factory=dict)
    salvage: Salvage | None = None


def _fields(header: bytes | memoryview) -> dict[bytes, bytes]:
    out, at = {}, 0
    while at + 4 <= len(header):
        (n,) = struct.unpack_from("<I", header, at)
        name, _, value = bytes(header[at + 4 : at + 4 + n]).partition(b"=")
        out[name] = value
        at += 4 + n
    return out


def _records(
    data: bytes | memoryview, start: int = 0
) -> tuple[list[tuple[dict[bytes, bytes], int, int]], int]:
    """The complete records of data[start:]: (header fields, data start, data end) each, and where the
    last one ends."""
    out = []
    at, size = start, len(data)
    while at + 4 <= size:
        (hlen,) = struct.unpack_from("<I", data, at)
        if at + 8 + hlen > size:
            break
        (dlen,) = struct.unpack_from("<I", data, at + 4 + hlen)
        end = at + 8 + hlen + dlen
        if end > size:
            break
        out.append((_fields(data[at + 4 : at + 4 + hlen]), at + 8 + hlen, end))
        at = end
    return out, at


def _u32(value: bytes) -> int:
    return int(struct.unpack("<I", value[:4])[0]) if len(value) >= 4 else -1


class _Walk:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.bag = ScannedBag()
        self.tally = Tally(path.stat().st_size)

    def connection(self, head: dict[bytes, bytes], data: bytes | memoryview) -> None:
        cid = _u32(head.get(b"conn", b""))
        if cid < 0 or cid in self.bag.connections:
            return
        info = _fields(data)
        self.bag.connections[cid] = Connection(
            cid,
            head.get(b"topic", info.get(b"topic", b"")).decode("utf-8", "replace"),
            info.get(b"type", b"").decode("utf-8", "replace"),
            info.get(b"message_definition", b"").decode("utf-8", "replace"),
        )
        self.bag.times.setdefault(cid, [])
        self.bag.payloads.setdefault(cid, [])

    def chunk_records(self, data: bytes | memoryview, stop: int | None = None) -> int:
        """Take the connections and messages of decompressed chunk bytes; returns the end of the
        last complete record. Raises ValueError for a record a chunk cannot hold."""
        records, end = _records(data if stop is None else memoryview(data)[:stop])
        times: list[int] = []
        for head, a, b in records:
            op = head.get(b"op", b"\xff")[0]
            if op == _OP_CONNECTION:
                self.connection(head, memoryview(data)[a:b])
            elif op == _OP_MESSAGE:
                cid, t = _u32(head.get(b"conn", b"")), head.get(b"time", b"")
                if cid not in self.bag.connections or len(t) != 8:
                    raise ValueError("a message record of an unknown connection or without a time")
                secs, nsecs = struct.unpack("<II", t)
                stamp = secs * 1_000_000_000 + nsecs
                self.bag.times[cid].append(stamp)
                self.bag.payloads[cid].append(bytes(data[a:b]))
                times.append(stamp)
            else:
                raise ValueError(f"a record with op {op} inside a chunk")
        self.tally.count(np.array(times, dtype=np.int64))
        return end

    def run(self) -> ScannedBag:
        with open_read(self.path) as f:
            if f.read(len(MAGIC)) != MAGIC:
                raise InputError(f"{self.path}: not a ROS 1 bag (no `#ROSBAG V2.0` line); check the file")
            raw = f.read()  # one read: the walk needs every byte once, in order
        self.tally.good_end = len(MAGIC)
        reason = self._walk(memoryview(raw), len(MAGIC))
        if self.tally.messages == 0:
            raise InputError(
                f"{self.path}: not a readable ROS 1 bag: no index and no complete message ({reason}); "
                "the bag was cut off before its first chunk was written"
            )
        self.bag.salvage = self.tally.salvage(reason)
        return self.bag

    def _walk(self, raw: memoryview, base: int) -> str:
        """Walk the top-level records of raw (file offset `base`): why the walk stopped."""
        records, end = _records(raw)
        for head, a, b in records:
            op = head.get(b"op", b"\xff")[0]
            try:
                if op == _OP_CHUNK:
                    data = _decompress(head, raw[a:b])
                    if self.chunk_records(data) != len(data):
                        return f"a damaged chunk at byte {base + a}"
                elif op == _OP_CONNECTION:
                    self.connection(head, raw[a:b])
                elif op not in (_OP_BAG_HEADER, _OP_INDEX, _OP_CHUNK_INFO):
                    return f"an unknown record (op {op}) at byte {base + a}"
            except (ValueError, OSError, EOFError, struct.error, RuntimeError) as err:
                return f"a damaged chunk at byte {base + a} ({type(err).__name__}: {err})"
            self.tally.good_end = base + b
        if end == len(raw):
            return "no index"  # every record complete: the recorder stopped before writing the index
        self._cut_chunk(raw, end, base)
        # the record that starts there is the cut one; its complete messages were read, so the
        # readable part (Tally.good_end) may end past this byte
        return f"cut inside the record that starts at byte {base + end}, its complete messages read"

    def _cut_chunk(self, raw: memoryview, at: int, base: int) -> None:
        """The complete records of a chunk the end of the file cuts (its record starts at `at`)."""
        if at + 4 > len(raw):
            return
        (hlen,) = struct.unpack_from("<I", raw, at)
        start = at + 8 + hlen
        if start > len(raw):
            return
        head = _fields(raw[at + 4 : at + 4 + hlen])
        if head.get(b"op", b"\xff")[0] != _OP_CHUNK:
            return
        compression = head.get(b"compression", b"none").decode("ascii", "replace")
        limit = min(max(_u32(head.get(b"size", b"")), 0), MAX_CHUNK_BYTES)
        part = partial_decompress(compression, raw[start:], limit)
        try:
            end = self.chunk_records(part.data)
        except ValueError:
            return
        if end:
            self.tally.good_end = base + start + part.bytes_for(end)


def _decompress(head: dict[bytes, bytes], body: memoryview) -> bytes:
    compression = head.get(b"compression", b"none")
    size = _u32(head.get(b"size", b""))
    if not 0 <= size <= MAX_CHUNK_BYTES:
        raise ValueError(f"a chunk claiming {size} bytes uncompressed")
    if compression == b"none":
        data = bytes(body)
    elif compression == b"bz2":
        data = bz2.decompress(body)
    elif compression == b"lz4":
        import lz4.frame

        data = lz4.frame.decompress(bytes(body))
    else:
        raise ValueError(f"chunk compression {compression!r} is not supported")
    if len(data) != size:
        raise ValueError(f"a chunk decompressed to {len(data)} bytes, its header says {size}")
    return data


def scan_bag(path: Path) -> ScannedBag:
    """Every connection and message of a bag as far as it is readable, and what was salvaged.
    InputError if it is not a bag or holds no complete message."""
    return _Walk(path).run()
