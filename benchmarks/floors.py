"""The floor (c) of the benchmark: read and decompress every chunk (or fetch every row) of a log,
parsing no message. Nothing an analysis of the file could skip; the fastest any reader can be.
"""

from __future__ import annotations

import sqlite3
import struct
from pathlib import Path

_OPLEN = struct.Struct("<BQ")


def floor_mcap(path: Path) -> int:
    """Every top-level record read; every chunk decompressed. Returns the uncompressed chunk bytes."""
    import lz4.frame
    import zstandard

    total = 0
    with path.open("rb", buffering=1 << 20) as f:
        f.read(8)
        while True:
            head = f.read(9)
            if len(head) < 9:
                break
            op, length = _OPLEN.unpack(head)
            if op == 0x0F:  # DataEnd
                break
            content = f.read(length)
            if op != 0x06:  # Chunk
                continue
            usize = struct.unpack_from("<Q", content, 16)[0]
            (clen,) = struct.unpack_from("<I", content, 28)
            compression = content[32 : 32 + clen]
            (rlen,) = struct.unpack_from("<Q", content, 32 + clen)
            body = memoryview(content)[40 + clen : 40 + clen + rlen]
            if compression == b"zstd":
                total += len(zstandard.decompress(body, max_output_size=usize))
            elif compression == b"lz4":
                total += len(lz4.frame.decompress(body))
            else:
                total += len(body)
    return total


def _ros1_header(buf: bytes) -> dict[str, bytes]:
    fields, pos = {}, 0
    while pos < len(buf):
        (n,) = struct.unpack_from("<I", buf, pos)
        key, _, value = buf[pos + 4 : pos + 4 + n].partition(b"=")
        fields[key.decode()] = value
        pos += 4 + n
    return fields


def floor_rosbag1(path: Path) -> int:
    """Every record of a ROS 1 bag read; chunks (op 0x05) decompressed if bz2/lz4. Returns chunk bytes."""
    import bz2

    import lz4.frame

    total = 0
    with path.open("rb", buffering=1 << 20) as f:
        f.readline()  # "#ROSBAG V2.0\n"
        while True:
            raw = f.read(4)
            if len(raw) < 4:
                break
            (hlen,) = struct.unpack("<I", raw)
            header = _ros1_header(f.read(hlen))
            (dlen,) = struct.unpack("<I", f.read(4))
            data = f.read(dlen)
            if header.get("op") != b"\x05":
                continue
            compression = header.get("compression", b"none")
            if compression == b"bz2":
                data = bz2.decompress(data)
            elif compression == b"lz4":
                data = lz4.frame.decompress(data)
            total += len(data)
    return total


def floor_rosbag2_sqlite(bag_dir: Path, binding: str = "apsw") -> int:
    """Every row of every .db3 of a ROS 2 bag fetched (topic, timestamp, data). Returns data bytes.

    binding "apsw" (default): the faster of the two sqlite bindings here, which vsfs's reader uses;
    "sqlite3": Python's module, ~2x slower (the floor of the previous rounds)."""
    total = 0
    for db in sorted(bag_dir.glob("*.db3")):
        if binding == "apsw":
            import apsw

            flags = apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI
            con = apsw.Connection(f"file:{db}?immutable=1", flags=flags)
        else:
            con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            for _, _, data in con.execute("SELECT topic_id, timestamp, data FROM messages"):
                total += len(data)
        finally:
            con.close()
    return total
