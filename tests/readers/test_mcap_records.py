"""The record walker finds exactly the messages mcap's own reader finds, chunked or not, indexed or not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from vsfs_cli.errors import InputError
from vsfs_cli.readers.fast.mcap_records import Inventory, iter_chunks


def write_file(
    path: Path,
    *,
    compression: CompressionType,
    chunked: bool,
    index: IndexType,
    chunk_size: int = 4000,
    n: int = 3000,
) -> None:
    rng = np.random.default_rng(0)
    with path.open("wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=compression, index_types=index, use_chunking=chunked)
        w.start("ros2", "test")
        sid = w.register_schema("pkg/msg/T", "ros2msg", b"float64 x")
        cids = [w.register_channel(f"/t{i}", "cdr", sid) for i in range(3)]
        w.add_metadata("vsfs", {"mass": "30"})
        for k in range(n):
            cid = cids[int(rng.integers(0, 3))]
            size = int(rng.integers(0, 60))
            # non-monotonic log times on purpose: output must stay in file order
            w.add_message(
                cid, log_time=int(rng.integers(1, 10**12)), data=rng.bytes(size), publish_time=k, sequence=k
            )
        w.finish()


def expected(path: Path, topics: set[str]) -> dict[str, tuple[list[int], list[bytes]]]:
    out: dict[str, tuple[list[int], list[bytes]]] = {}
    with path.open("rb") as f:
        for _, ch, m in make_reader(f).iter_messages(log_time_order=False):
            if ch.topic in topics:
                times, datas = out.setdefault(ch.topic, ([], []))
                times.append(m.log_time)
                datas.append(m.data)
    return out


def got(path: Path, topics: set[str]) -> tuple[dict[str, tuple[list[int], list[bytes]]], Inventory]:
    inv = Inventory()
    out: dict[str, tuple[list[int], list[bytes]]] = {}
    for chunk in iter_chunks(path, lambda ch: ch.topic in topics, inv):
        for cid, (log_ns, offs, lens) in chunk.channels.items():
            times, datas = out.setdefault(inv.channels[cid].topic, ([], []))
            times += log_ns.tolist()
            datas += [chunk.data[o : o + n] for o, n in zip(offs.tolist(), lens.tolist(), strict=True)]
    return out, inv


CASES = [
    (CompressionType.ZSTD, True, IndexType.ALL),
    (CompressionType.LZ4, True, IndexType.ALL),
    (CompressionType.NONE, True, IndexType.ALL),
    (CompressionType.ZSTD, True, IndexType.NONE),  # chunks without message indexes: full walk
    (CompressionType.ZSTD, False, IndexType.ALL),  # unchunked
]


@pytest.fixture(params=[0, 1, 16 << 20], ids=["no-read-ahead", "one-chunk-ahead", "default-read-ahead"])
def read_ahead(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> int:
    """READ_AHEAD_BYTES: 0 decompresses in the calling thread, others in the worker."""
    monkeypatch.setattr("vsfs_cli.readers.fast.mcap_records.READ_AHEAD_BYTES", request.param)
    return int(request.param)


@pytest.mark.parametrize(("compression", "chunked", "index"), CASES)
def test_same_messages_as_mcap_reader(
    tmp_path: Path, compression: CompressionType, chunked: bool, index: IndexType, read_ahead: int
) -> None:
    path = tmp_path / "t.mcap"
    write_file(path, compression=compression, chunked=chunked, index=index)
    topics = {"/t0", "/t2"}
    out, inv = got(path, topics)
    assert out == expected(path, topics)
    assert {c.topic for c in inv.channels.values()} == {"/t0", "/t1", "/t2"}
    assert inv.metadata[0].metadata == {"mass": "30"}


def test_truncated_file_keeps_complete_chunks(tmp_path: Path, read_ahead: int) -> None:
    path = tmp_path / "t.mcap"
    write_file(path, compression=CompressionType.ZSTD, chunked=True, index=IndexType.ALL)
    full = expected(path, {"/t0"})["/t0"][0]
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    out, _ = got(cut, {"/t0"})
    assert 0 < len(out["/t0"][0]) < len(full)
    assert out["/t0"][0] == full[: len(out["/t0"][0])]


def test_damaged_index_falls_back_to_walk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A message index pointing at the wrong byte is detected; the chunk is walked instead."""
    from vsfs_cli.readers.fast import mcap_records

    path = tmp_path / "t.mcap"
    write_file(path, compression=CompressionType.ZSTD, chunked=True, index=IndexType.ALL)
    real = mcap_records._Reader.chunk_messages

    def corrupt(self, data, index):
        index = [(cid, offs + 1) for cid, offs in index]
        return real(self, data, index)

    monkeypatch.setattr(mcap_records._Reader, "chunk_messages", corrupt)
    out, _ = got(path, {"/t0", "/t1"})
    assert out == expected(path, {"/t0", "/t1"})


@pytest.mark.parametrize("how", ["reversed", "split", "shuffled channels"])
def test_index_out_of_file_order_gives_the_same_messages(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, how: str
) -> None:
    """A valid index whose entries are not in file order, or that lists a channel twice, is still
    used (sorted) rather than taken as it is: messages stay in file order."""
    from vsfs_cli.readers.fast import mcap_records

    path = tmp_path / "t.mcap"
    write_file(path, compression=CompressionType.ZSTD, chunked=True, index=IndexType.ALL)
    real = mcap_records._Reader.chunk_messages
    walked = []
    real_walk = mcap_records._Reader.walk

    def reorder(self, data, index):
        if how == "reversed":
            index = [(cid, offs[::-1].copy()) for cid, offs in index]
        elif how == "split":
            index = [part for cid, offs in index for part in ((cid, offs[1::2]), (cid, offs[::2]))]
        else:
            index = index[::-1]
        return real(self, data, index)

    def walk(self, data, start, stop):
        walked.append((start, stop))
        return real_walk(self, data, start, stop)

    monkeypatch.setattr(mcap_records._Reader, "chunk_messages", reorder)
    monkeypatch.setattr(mcap_records._Reader, "walk", walk)
    out, _ = got(path, {"/t0", "/t1"})
    assert out == expected(path, {"/t0", "/t1"})
    assert len(out["/t0"][0]) > 100
    assert all(stop - start < 1000 for start, stop in walked)  # the gaps (channel records), no full walks


def test_not_mcap(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(b"hello world, not mcap")
    with pytest.raises(InputError, match="not an MCAP"):
        list(iter_chunks(path, lambda ch: True))


def test_damaged_chunk_is_input_error(tmp_path: Path, read_ahead: int) -> None:
    path = tmp_path / "t.mcap"
    write_file(path, compression=CompressionType.ZSTD, chunked=True, index=IndexType.ALL, chunk_size=10**6)
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 64] = b"\xff" * 64
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"crc validation|cannot be decompressed|damaged"):
        list(iter_chunks(path, lambda ch: True))


def chunk_sequence(path: Path) -> list[tuple[bytes, dict[int, list[list[int]]]]]:
    return [
        (c.data, {cid: [a.tolist() for a in arrays] for cid, arrays in c.channels.items()})
        for c in iter_chunks(path, lambda ch: ch.topic != "/t1")
    ]


@pytest.mark.parametrize(("compression", "chunked", "index"), CASES)
def test_read_ahead_hands_out_the_same_chunks_in_the_same_order(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    compression: CompressionType,
    chunked: bool,
    index: IndexType,
) -> None:
    from vsfs_cli.readers.fast import mcap_records

    path = tmp_path / "t.mcap"
    write_file(path, compression=compression, chunked=chunked, index=index, chunk_size=1000)
    sequences = []
    for budget in (0, 1, 5000, 16 << 20):
        monkeypatch.setattr(mcap_records, "READ_AHEAD_BYTES", budget)
        sequences.append(chunk_sequence(path))
    assert len(sequences[0]) > (20 if chunked else 0)
    assert all(s == sequences[0] for s in sequences[1:])


def test_read_ahead_is_bounded_and_stops_with_the_reader(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At most READ_AHEAD_BYTES (+ one chunk) are decompressed ahead; closing the reader ends its worker."""
    import threading

    from vsfs_cli.readers.fast import mcap_records

    path = tmp_path / "t.mcap"
    write_file(path, compression=CompressionType.ZSTD, chunked=True, index=IndexType.ALL, chunk_size=1000)
    monkeypatch.setattr(mcap_records, "READ_AHEAD_BYTES", 3000)
    most = []
    real = mcap_records._Ahead.add

    def add(self, content, end):
        real(self, content, end)
        most.append((len(self.pending), self.size))

    monkeypatch.setattr(mcap_records._Ahead, "add", add)
    before = threading.active_count()
    chunks = iter_chunks(path, lambda ch: True)
    next(chunks)
    assert threading.active_count() == before + 1
    chunks.close()
    assert threading.active_count() == before
    list(iter_chunks(path, lambda ch: True))
    assert len(most) > 20
    assert max(n for n, _ in most) <= 4  # chunks of ~1000 bytes uncompressed: 3 ahead, plus the new one
    assert max(size for _, size in most) <= 3000 + 2000
