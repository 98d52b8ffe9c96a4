"""MCAP message records without a Python object per message: the fast path under the MCAP reader.

The mcap package's reader builds a `Message` object per record (≈116k msg/s here). This module walks
the file's top-level records itself (a Python loop over chunks and indexes: hundreds per file), lets
zstandard / lz4 decompress each chunk as mcap does, and finds the message records inside a chunk with
numpy: the MessageIndex records that follow a chunk give every message's offset; they are checked
against the chunk (opcode, channel id, record bounds, no overlap) and the bytes they do not cover are
walked record by record, so a chunk without indexes, or with indexes for only some channels, is still
read completely. Anything inconsistent makes that chunk fall back to a full record-by-record walk.

Output per chunk: the decompressed chunk bytes and, per wanted channel id, the log times, payload
offsets and lengths into those bytes, in file order: exactly what `fastcdr.decode_batch` takes.
Memory stays bounded: one chunk is handed out at a time, and a worker thread decompresses at most
READ_AHEAD_BYTES of the next ones meanwhile.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel as McapChannel
from mcap.records import Metadata, Schema
from numpy.typing import NDArray

from vsfs_cli.errors import InputError
from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers.metering import open_read
from vsfs_cli.readers.salvage import partial_decompress

MAGIC = b"\x89MCAP0\r\n"
# A cut chunk is decompressed to at most this (its claimed size cannot be checked against a whole
# compressed size, as complete chunks are in mcap_reader.check_chunk_sizes): mcap_reader.MAX_CHUNK_BYTES
MAX_CUT_CHUNK_BYTES = 1 << 30
READ_AHEAD_BYTES = 16 << 20  # uncompressed chunk bytes decompressed ahead of the decoder; 0: no thread
_OPLEN = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression string length
_MSG_HEAD = 31  # opcode 1 + length 8 + channel 2 + sequence 4 + log_time 8 + publish_time 8
_MSG_MIN = 22  # a message record's content without data
_HEAD = np.dtype(
    {"names": ["op", "length", "channel", "log_time"], "formats": ["u1", "<u8", "<u2", "<u8"],
     "offsets": [0, 1, 9, 15], "itemsize": _MSG_HEAD}
)  # fmt: skip

I64 = NDArray[np.int64]


@dataclass(frozen=True)
class ChunkMessages:
    """The messages of wanted channels in one chunk (or in the unchunked top level).

    data: the bytes the offsets point into; per channel id: (log_ns, offsets, lengths), int64 (n,) each.
    """

    data: bytes
    channels: dict[int, tuple[I64, I64, I64]]


@dataclass
class Inventory:
    """Schemas, channels and metadata records seen so far (they precede their messages in MCAP)."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, McapChannel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    # How the walk ended: "" at the data end record; else what cut it short ("cut inside a chunk" ...)
    cut: str = ""
    good_end: int = 0  # file offset where the last record handed out (or registered) ends


Want = Callable[[McapChannel], bool]


class _Decompress:
    """Chunk bodies -> bytes. One zstd context for all chunks of a file (zstandard.decompress builds
    one per call: ~0.3 ms, a third of decompressing a 1 MB chunk). Not shared between threads."""

    def __init__(self) -> None:
        self._zstd: Any = None

    def __call__(self, compression: str, data: memoryview, size: int) -> bytes:
        if compression == "zstd":
            if self._zstd is None:
                import zstandard

                self._zstd = zstandard.ZstdDecompressor()
            return self._zstd.decompress(data, max_output_size=size)  # type: ignore[no-any-return]
        return _decompress(compression, data, size)


def _decompress(compression: str, data: memoryview, size: int) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)  # type: ignore[no-any-return]
    if compression == "":
        return bytes(data)
    raise InputError(f"chunk compression {compression!r} is not supported (zstd, lz4 or none)")


class _Reader:
    def __init__(
        self,
        f: IO[bytes],
        want: Want,
        inventory: Inventory,
        path: str,
        salvage: bool,
        window: LogWindow | None = None,
        channels: Mapping[int, McapChannel] | None = None,
    ) -> None:
        self.f, self.want, self.inv, self.path = f, want, inventory, path
        # chunks wholly outside the window are skipped by the times in their header; only when every
        # channel is known beforehand, as writers often put the Channel records inside the chunks
        self.window = window if channels is not None else None
        self.salvage = salvage  # stop at a damaged record (noted in inv.cut) instead of raising
        self.wanted: dict[int, bool] = {cid: bool(want(ch)) for cid, ch in (channels or {}).items()}
        self._decompress = _Decompress()  # used by one thread at a time: the read-ahead worker

    # --- schema/channel records --------------------------------------------------------------------

    def _meta_record(self, op: int, content: bytes | memoryview) -> None:
        stream = ReadDataStream(io.BytesIO(bytes(content)))
        if op == Opcode.SCHEMA:
            schema = Schema.read(stream)
            self.inv.schemas[schema.id] = schema
        elif op == Opcode.CHANNEL:
            channel = McapChannel.read(stream)
            self.inv.channels[channel.id] = channel
            self.wanted[channel.id] = bool(self.want(channel))
        elif op == Opcode.METADATA:
            self.inv.metadata.append(Metadata.read(stream))

    def _is_wanted(self, cid: int) -> bool:
        return self.wanted.get(cid, False)

    # --- record walks --------------------------------------------------------------------------

    def walk(self, data: bytes, start: int, stop: int) -> list[int] | None:
        """Record-by-record walk of data[start:stop]: the positions of message records. Schema and
        channel records are registered on the way. None if records do not tile the range exactly."""
        positions: list[int] = []
        append = positions.append
        unpack = _OPLEN.unpack_from
        pos = start
        while pos < stop:
            if pos + 9 > stop:
                return None
            op, length = unpack(data, pos)
            end = pos + 9 + length
            if end > stop:
                return None
            if op == Opcode.MESSAGE:
                if length < _MSG_MIN:
                    return None
                append(pos)
            elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
                self._meta_record(op, memoryview(data)[pos + 9 : end])
            pos = end
        return positions

    def chunk_messages(self, data: bytes, index: list[tuple[int, I64]]) -> ChunkMessages:
        """Message positions from the chunk's message indexes, verified; the rest walked."""
        arr = np.frombuffer(data, dtype=np.uint8)
        got = self._indexed_positions(data, arr, index)
        if isinstance(got, ChunkMessages):
            return got
        if got is None:
            found = self.walk(data, 0, len(data))
            if found is None:
                raise InputError(f"{self.path}: a chunk's records are damaged (lengths do not add up)")
            got = np.asarray(found, dtype=np.int64)
        return self._select(data, arr, got)

    def _indexed_positions(
        self, data: bytes, arr: NDArray[np.uint8], index: list[tuple[int, I64]]
    ) -> ChunkMessages | I64 | None:
        """The chunk's messages straight from its message indexes (verified); or the sorted positions
        of all its messages if the index leaves bytes to walk or is not in file order; or None to
        walk the whole chunk."""
        size = len(data)
        if not index or size < _MSG_HEAD:
            return None
        offs = np.concatenate([o for _, o in index])  # channel after channel, as indexed
        if len(offs) == 0:
            return None
        if offs.min() < 0 or offs.max() > size - _MSG_HEAD:
            return None
        head = _heads(arr, offs)
        cids = np.repeat(np.array([c for c, _ in index], dtype=np.int64), [len(o) for _, o in index])
        if not np.all(head["op"] == Opcode.MESSAGE) or not np.array_equal(head["channel"], cids):
            return None
        lengths = head["length"]
        if np.any(lengths < _MSG_MIN) or np.any(lengths > size):
            return None
        order = np.argsort(offs, kind="stable")
        starts = offs[order]
        ends = starts + 9 + lengths[order].astype(np.int64)
        if ends[-1] > size or np.any(ends[:-1] > starts[1:]):
            return None
        # Bytes the index does not cover: schema/channel records, or messages of unindexed channels.
        gap_starts = np.concatenate([[0], ends])
        gap_stops = np.concatenate([starts, [size]])
        gaps = np.flatnonzero(gap_starts < gap_stops)
        extra: list[int] = []
        for g in gaps.tolist():
            found = self.walk(data, int(gap_starts[g]), int(gap_stops[g]))
            if found is None:
                return None
            extra += found
        if extra:
            return np.sort(np.concatenate([starts, np.asarray(extra, dtype=np.int64)])).astype(np.int64)
        by_channel = self._by_channel(data, index, offs, head)
        return by_channel if by_channel is not None else starts.astype(np.int64)

    def _by_channel(
        self, data: bytes, index: list[tuple[int, I64]], offs: I64, head: NDArray[np.void]
    ) -> ChunkMessages | None:
        """Per wanted channel, its part of the verified index as it is (no sort, no masks), or None
        if a channel is indexed twice or out of file order."""
        bounds = np.cumsum([0] + [len(o) for _, o in index]).tolist()
        ranges = {cid: (bounds[k], bounds[k + 1]) for k, (cid, _) in enumerate(index)}
        if len(ranges) < len(index):
            return None
        log_all = head["log_time"].astype(np.int64)
        len_all = head["length"].astype(np.int64) - _MSG_MIN
        out: dict[int, tuple[I64, I64, I64]] = {}
        for cid in sorted(ranges):
            if not self._is_wanted(cid):
                continue
            s, e = ranges[cid]
            p = offs[s:e]
            if np.any(p[1:] <= p[:-1]):
                return None
            out[cid] = (log_all[s:e], p + _MSG_HEAD, len_all[s:e])
        return ChunkMessages(data, out)

    def _select(self, data: bytes, arr: NDArray[np.uint8], pos: I64) -> ChunkMessages:
        """Per wanted channel id: (log_ns, payload offsets, payload lengths) of the records at pos."""
        out: dict[int, tuple[I64, I64, I64]] = {}
        if len(pos) == 0:
            return ChunkMessages(data, out)
        size = len(data)
        u64 = np.ndarray((size - 7,), dtype="<u8", buffer=arr, strides=(1,))
        u16 = np.ndarray((size - 1,), dtype="<u2", buffer=arr, strides=(1,))
        cids = u16[pos + 9].astype(np.int64)
        uniq = np.unique(cids).tolist()
        single = len(uniq) == 1
        for cid in uniq:
            if not self._is_wanted(cid):
                continue
            p = pos if single else pos[cids == cid]
            log_ns = u64[p + 15].astype(np.int64)
            lengths = u64[p + 1].astype(np.int64) - _MSG_MIN
            out[cid] = (log_ns, p + _MSG_HEAD, lengths)
        return ChunkMessages(data, out)

    # --- top level -----------------------------------------------------------------------------

    def records(self) -> Iterator[ChunkMessages]:
        # zstd/lz4 and crc32 release the GIL: one worker decompresses the next chunks while this
        # thread decodes the current one (READ_AHEAD_BYTES bounds what it holds).
        pool = ThreadPoolExecutor(max_workers=1) if READ_AHEAD_BYTES > 0 else None
        try:
            yield from self._records(pool)
        except Exception as err:
            if not self.salvage:
                raise
            why = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__
            self.inv.cut = f"damaged after byte {self.inv.good_end} ({why})"
        finally:
            if pool is not None:
                pool.shutdown(wait=True, cancel_futures=True)

    def _records(self, pool: ThreadPoolExecutor | None) -> Iterator[ChunkMessages]:
        f = self.f
        if f.read(8) != MAGIC:
            raise InputError(f"{self.path}: not an MCAP file (bad magic); check the file or its suffix")
        ahead = _Ahead(self._chunk_data, pool)  # chunks read, in file order, with their message indexes
        indexing = False  # the last record was a chunk or one of its message indexes
        skipping = False  # the last record was a chunk outside the window, or one of its indexes
        loose: list[tuple[int, bytes]] = []  # unchunked message records, batched
        at = len(MAGIC)  # file offset of the record being read
        while True:
            head = f.read(9)
            if len(head) < 9:
                # truncated: keep what was read (a file cut exactly between records has no data end)
                self.inv.cut = "cut inside a record" if head else "ends without its data end record"
                break
            op, length = _OPLEN.unpack(head)
            end = at + 9 + length
            if op == Opcode.MESSAGE_INDEX and skipping:
                f.seek(end)  # the index of a chunk that was skipped
                at = end
                continue
            skipping = False
            if op == Opcode.MESSAGE_INDEX and indexing:
                content = f.read(length)
                if len(content) < length:
                    self.inv.cut = "cut inside a message index"
                    break
                cid, nbytes = struct.unpack_from("<HI", content, 0)
                entries = np.frombuffer(content, dtype="<u8", count=nbytes // 8, offset=6)
                ahead.index(cid, entries[1::2].astype(np.int64), end)
                at = end
                continue
            indexing = False
            if op != Opcode.CHUNK:
                # everything else is handled in file order after the chunks before it (a channel
                # record decides which channels later chunks are decoded for)
                yield from self._ready(ahead, 0)
            if op in (Opcode.DATA_END, Opcode.FOOTER):
                break
            if op == Opcode.CHUNK and self.window is not None and length >= _CHUNK_HEAD.size:
                times = f.read(16)  # the chunk's first and last message log time
                if len(times) == 16 and not self.window.overlaps(*struct.unpack("<QQ", times)):
                    f.seek(end)  # wholly outside the window: neither read nor decompressed
                    skipping, at = True, end
                    continue
                content = times + f.read(length - len(times))
            else:
                content = f.read(length)
            if len(content) < length:
                yield from self._ready(ahead, 0)
                if loose:
                    yield self._loose(loose, at)
                    loose = []
                self.inv.cut = "cut inside a chunk" if op == Opcode.CHUNK else "cut inside a record"
                if op == Opcode.CHUNK:
                    part = self._cut_chunk(content, at + 9)
                    if part is not None:
                        yield part
                break
            if op == Opcode.CHUNK:
                yield from self._ready(ahead, READ_AHEAD_BYTES)
                ahead.add(content, end)
                indexing = True
            elif op == Opcode.MESSAGE:
                loose.append((op, head + content))
                if len(loose) >= 65536:
                    yield self._loose(loose, end)
                    loose = []
            elif op in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA):
                if loose:
                    yield self._loose(loose, at)
                    loose = []
                self._meta_record(op, content)
                self.inv.good_end = end
            at = end
        yield from self._ready(ahead, 0)
        if loose:
            yield self._loose(loose, at)

    def _cut_chunk(self, content: bytes, at: int) -> ChunkMessages | None:
        """The complete records at the start of the chunk the end of the file cut: `content` is what
        the file holds of it, from file offset `at`. They cannot be checked against the chunk's crc
        (it covers the whole chunk); their lengths must tile the recovered bytes."""
        if len(content) < _CHUNK_HEAD.size:
            return None
        usize, clen = _CHUNK_HEAD.unpack_from(content, 0)[2], _CHUNK_HEAD.unpack_from(content, 0)[4]
        body_at = _CHUNK_HEAD.size + clen + 8  # compression string, then the records' byte length
        if len(content) <= body_at:
            return None
        compression = bytes(content[_CHUNK_HEAD.size : _CHUNK_HEAD.size + clen]).decode("utf-8", "replace")
        part = partial_decompress(compression, memoryview(content)[body_at:], min(usize, MAX_CUT_CHUNK_BYTES))
        data = part.data
        stop = _complete_prefix(data)
        positions = self.walk(data, 0, stop) if stop else None
        if not positions:
            return None
        self.inv.good_end = at + body_at + part.bytes_for(stop)
        return self._select(data, np.frombuffer(data, dtype=np.uint8), np.asarray(positions, dtype=np.int64))

    def _ready(self, ahead: _Ahead, keep_bytes: int) -> Iterator[ChunkMessages]:
        """The oldest chunks, decoded, until at most keep_bytes (uncompressed) stay ahead."""
        while ahead.pending and ahead.size > keep_bytes:
            data, index, end = ahead.pop()
            messages = self.chunk_messages(data, index)
            self.inv.good_end = end
            yield messages

    def _chunk_data(self, content: bytes) -> bytes:
        _, _, usize, crc, clen = _CHUNK_HEAD.unpack_from(content, 0)
        view = memoryview(content)
        compression = bytes(view[32 : 32 + clen]).decode()
        (rlen,) = struct.unpack_from("<Q", content, 32 + clen)
        body = view[40 + clen : 40 + clen + rlen]
        try:
            data = self._decompress(compression, body, usize)
        except InputError:
            raise
        except Exception as err:
            raise InputError(
                f"{self.path}: a chunk cannot be decompressed ({type(err).__name__}: {err});"
                " the file is damaged (try `mcap recover` on a copy)"
            ) from err
        if len(data) != usize:
            raise InputError(f"{self.path}: a chunk decompressed to {len(data)} bytes, expected {usize}")
        actual = zlib.crc32(data) if crc else 0  # 0: the writer computed none
        if actual != crc:
            raise InputError(
                f"{self.path}: a chunk fails its crc validation (expected {crc}, calculated {actual});"
                " the file is damaged (try `mcap recover` on a copy)"
            )
        return data

    def _loose(self, loose: list[tuple[int, bytes]], end: int) -> ChunkMessages:
        """Unchunked message records (ending at file offset `end`) as one ChunkMessages."""
        self.inv.good_end = end
        data = b"".join(r for _, r in loose)
        pos = np.cumsum([0] + [len(r) for _, r in loose[:-1]]).astype(np.int64)
        return self._select(data, np.frombuffer(data, dtype=np.uint8), pos)


class _Ahead:
    """Chunks read from the file but not yet handed out: decompressed by `pool` (if any) meanwhile."""

    def __init__(self, decompress: Callable[[bytes], bytes], pool: ThreadPoolExecutor | None) -> None:
        self.decompress, self.pool = decompress, pool
        # per chunk: its bytes (or the job making them), its message indexes, claimed size, file end
        self.pending: deque[tuple[Future[bytes] | bytes, list[tuple[int, I64]], int, list[int]]] = deque()
        self.size = 0  # uncompressed bytes pending, as the chunk headers claim

    def add(self, content: bytes, end: int) -> None:
        claimed = _CHUNK_HEAD.unpack_from(content, 0)[2] if len(content) >= _CHUNK_HEAD.size else 0
        job = self.pool.submit(self.decompress, content) if self.pool else self.decompress(content)
        self.pending.append((job, [], claimed, [end]))
        self.size += max(claimed, 1)

    def index(self, cid: int, offsets: I64, end: int) -> None:
        self.pending[-1][1].append((cid, offsets))
        self.pending[-1][3][0] = end

    def pop(self) -> tuple[bytes, list[tuple[int, I64]], int]:
        job, index, claimed, end = self.pending.popleft()
        self.size -= max(claimed, 1)
        return (job.result() if isinstance(job, Future) else job), index, end[0]


def _heads(arr: NDArray[np.uint8], offs: I64) -> NDArray[np.void]:
    """The heads (_HEAD fields) of the message records at offs, each offs <= len(arr) - _MSG_HEAD.
    One gather of whole heads: numpy reads unaligned u16/u64 one by one (~30 ns each)."""
    void = np.dtype((np.void, _MSG_HEAD))
    rows = np.ndarray((len(arr) - _MSG_HEAD + 1,), dtype=void, buffer=arr, strides=(1,))
    return rows[offs].view(_HEAD)


def iter_chunks(
    path: str | Path,
    want: Want,
    inventory: Inventory | None = None,
    salvage: bool = False,
    window: LogWindow | None = None,
    channels: Mapping[int, McapChannel] | None = None,
) -> Iterator[ChunkMessages]:
    """Per chunk, the messages of the channels `want` accepts (decided at each Channel record).

    inventory, if given, is filled with the schemas, channels and metadata met on the way, and with
    how the walk ended (`cut`, `good_end`). A file that ends early yields what was complete,
    including the complete records of a chunk it cuts (as far as its compression allows); a damaged
    chunk raises InputError, or with `salvage` ends the walk (noted in `cut`). With `window` and
    `channels` (every channel of the file, from its summary or a scan), a chunk whose message time
    range (its header) misses the window is skipped with a seek, unread; unchunked messages and the
    messages of straddling chunks are yielded all the same (the caller cuts them).
    """
    inv = inventory if inventory is not None else Inventory()
    with open_read(path, buffering=1 << 20) as f:
        yield from _Reader(f, want, inv, str(path), salvage, window, channels).records()


def _complete_prefix(data: bytes) -> int:
    """The end of the last whole record at the start of data (records tiled by their lengths)."""
    pos, size = 0, len(data)
    while pos + 9 <= size:
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if pos + 9 + length > size:
            break
        pos += 9 + length
    return pos
