"""What the readers share when they salvage a recording cut off mid-write.

A recorder killed by a fall or a power cut leaves a file without its index (ROS 1), its summary (MCAP)
or its metadata.yaml (ROS 2), often cut inside a compressed chunk. The readers then walk the records
from the start; this module decompresses as much of a cut chunk as its compression allows and keeps
the account of what was recovered (`Tally` -> `signals.Salvage`).
"""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vsfs_cli.model.signals import I64, Salvage

STEP = 1 << 16  # compressed bytes fed at a time: the granularity of `Partial.bytes_for`


@dataclass(frozen=True)
class Partial:
    """The decompressible prefix of a cut compressed stream. fed[k]: compressed bytes read when
    out[k] bytes of output had come out (both increasing)."""

    data: bytes
    fed: I64
    out: I64

    def bytes_for(self, n: int) -> int:
        """Compressed bytes read by the time the first n output bytes had come out (an upper bound,
        within STEP, of the bytes they were decompressed from)."""
        if n <= 0:
            return 0
        k = int(np.searchsorted(self.out, n))
        return int(self.fed[min(k, len(self.fed) - 1)]) if len(self.fed) else 0


def partial_decompress(compression: str, body: bytes | memoryview, limit: int) -> Partial:
    """As much of the output of a cut `body` as can be decompressed, at most `limit` bytes (a cut
    chunk's claimed size is not checked like a whole chunk's: the limit bounds what a hostile one
    can make us allocate). compression: "" / "none", "zstd", "lz4" (frame) or "bz2"."""
    out = bytearray()
    fed: list[int] = []
    outs: list[int] = []
    body = memoryview(body)
    if compression in ("", "none"):
        n = min(len(body), limit)
        return Partial(bytes(body[:n]), np.array([n], np.int64), np.array([n], np.int64))
    try:
        if compression == "zstd":
            import zstandard

            src = io.BytesIO(body)
            reader = zstandard.ZstdDecompressor().stream_reader(src, read_size=STEP, read_across_frames=False)
            while len(out) < limit:
                piece = reader.read(min(STEP, limit - len(out)))
                if not piece:
                    break
                out += piece
                fed.append(src.tell())
                outs.append(len(out))
        else:
            decompressor = _stream_decompressor(compression)
            for at in range(0, len(body), STEP):
                out += decompressor(bytes(body[at : at + STEP]), limit - len(out))
                fed.append(min(at + STEP, len(body)))
                outs.append(len(out))
                if len(out) >= limit:
                    break
    except Exception:  # the cut itself: what came out before it is kept
        pass
    return Partial(bytes(out[:limit]), np.array(fed, np.int64), np.array(outs, np.int64))


def _stream_decompressor(compression: str) -> Callable[[bytes, int], bytes]:
    """(piece, most bytes wanted) -> output, for the formats whose decompressor takes a limit."""
    if compression == "lz4":
        import lz4.frame

        lz4_d = lz4.frame.LZ4FrameDecompressor()
        return lambda piece, most: bytes(lz4_d.decompress(piece, max_length=max(most, 0)))
    if compression == "bz2":
        import bz2

        bz2_d = bz2.BZ2Decompressor()
        return lambda piece, most: bz2_d.decompress(piece, max_length=max(most, 0))
    raise ValueError(f"compression {compression!r} is not supported")


@dataclass
class Tally:
    """The account of a salvage as the records are walked: messages kept, the last good log time,
    and the end of the last complete record (the byte where the readable part ends)."""

    bytes_present: int
    messages: int = 0
    last_good_ns: int = 0
    good_end: int = 0

    def count(self, log_ns: I64) -> None:
        if len(log_ns):
            self.messages += len(log_ns)
            self.last_good_ns = max(self.last_good_ns, int(log_ns.max()))

    def salvage(self, reason: str) -> Salvage:
        return Salvage(reason, min(self.good_end, self.bytes_present), self.bytes_present,
                       self.messages, self.last_good_ns)  # fmt: skip
