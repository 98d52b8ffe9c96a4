"""writers/mcap_file.py: an MCAP file from mcap's public record classes. Checked against mcap's own
Writer (byte for byte where both write the same records), mcap's readers (indexed, and streaming with
every CRC validated) and rosbags' AnyReader, and the CRCs against the file's bytes."""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.records import DataEnd, Footer, MessageIndex
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import Writer

from vsfs_cli.writers.mcap_file import MAGIC, McapFile, message_index
from vsfs_cli.writers.mcap_writer import BulkWriter

EMPTY_CDR = b"\x00\x01\x00\x00"  # std_msgs/msg/Empty: the encapsulation header, no fields


def _bulk_file(data_crc: bool) -> bytes:
    stream = io.BytesIO()
    w = BulkWriter(stream, "zstd", enable_data_crcs=data_crc)
    w.start()
    w.add_metadata("vsfs", {"k": "v"})
    a = w.channel("/a", "std_msgs/msg/Empty", b"", {})
    b = w.channel("/b", "std_msgs/msg/Empty", b"", {"x": "y"})
    w.write_messages((a if i % 3 else b, i, 1_000 + i, 1_000 + i, EMPTY_CDR) for i in range(30))
    w.finish()
    return stream.getvalue()


def _records(data: bytes, validate: bool) -> list[object]:
    return list(StreamReader(io.BytesIO(data), validate_crcs=validate).records)


def test_message_index_bytes_are_mcaps_own() -> None:
    times = np.array([5, 7, 9], dtype=np.int64)
    offsets = np.array([0, 40, 80], dtype=np.uint64)
    builder = RecordBuilder()
    MessageIndex(channel_id=3, records=list(zip(times.tolist(), offsets.tolist(), strict=True))).write(
        builder
    )
    assert message_index(3, times, offsets) == builder.end()


def test_without_messages_the_file_is_mcaps_writer_byte_for_byte() -> None:
    """Schemas, channels and metadata unchunked, then the summary: what mcap's Writer writes too."""
    ours, theirs = io.BytesIO(), io.BytesIO()
    f = McapFile(ours)
    f.start(profile="ros2", library="vsfs")
    w = Writer(theirs, use_chunking=False)
    w.start(profile="ros2", library="vsfs")
    for target in (f, w):
        sid = target.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        target.register_channel("/chatter", "cdr", sid, {"k": "v"})
        target.add_metadata("robot", {"mass": "60"})
        target.register_channel("/other", "cdr", sid, {})
    f.finish()
    w.finish()
    assert ours.getvalue() == theirs.getvalue()


def test_bulk_chunks_are_accounted_for_and_read_back() -> None:
    data = _bulk_file(data_crc=False)
    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert summary is not None
    assert summary.statistics is not None
    assert summary.statistics.message_count == 30
    assert summary.statistics.channel_message_counts == {1: 20, 2: 10}
    assert summary.statistics.message_start_time == 1_000
    assert summary.statistics.message_end_time == 1_029
    assert len(summary.chunk_indexes) == 1
    assert [m.log_time for _, _, m in reader.iter_messages()] == [1_000 + i for i in range(30)]
    assert {m.name: m.metadata for m in reader.iter_metadata()} == {"vsfs": {"k": "v"}}
    streamed = [r for r in _records(data, validate=True) if type(r).__name__ == "Message"]
    assert len(streamed) == 30


def test_the_data_crc_is_the_crc_of_the_data_section() -> None:
    data = _bulk_file(data_crc=True)
    records = _records(data, validate=True)  # raises CRCValidationError on a wrong DataEnd CRC
    [data_end] = [r for r in records if isinstance(r, DataEnd)]
    footer = next(r for r in records if isinstance(r, Footer))
    # DataEnd (opcode 0x0F, length 4) sits just before the summary section
    data_end_at = footer.summary_start - (1 + 8 + 4)
    assert data[data_end_at] == 0x0F
    assert data_end.data_section_crc == zlib.crc32(data[:data_end_at]) != 0
    without = _bulk_file(data_crc=False)
    assert without[:data_end_at] == data[:data_end_at]  # only the CRC differs


def test_a_changed_byte_in_the_data_section_fails_the_data_crc() -> None:
    data = bytearray(_bulk_file(data_crc=True))
    at = data.index(b"/b")  # inside a Channel record of the data section (the summary repeats it later)
    data[at + 1] = ord("c")
    with pytest.raises(CRCValidationError):
        _records(bytes(data), validate=True)


def test_the_summary_crc_covers_the_summary_and_the_footer() -> None:
    data = _bulk_file(data_crc=False)
    footer = next(r for r in _records(data, validate=False) if isinstance(r, Footer))
    footer_at = len(data) - len(MAGIC) - (1 + 8 + 8 + 8 + 4)
    assert data[footer_at] == 0x02
    head = struct.pack("<BQQQ", 0x02, 20, footer.summary_start, footer.summary_offset_start)
    assert data[footer_at : footer_at + len(head)] == head
    assert footer.summary_crc == zlib.crc32(data[footer.summary_start : footer_at + len(head)])


def test_rosbags_reads_a_bulk_file(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    path = tmp_path / "bulk.mcap"
    path.write_bytes(_bulk_file(data_crc=True))
    with AnyReader([path]) as reader:
        got = [(c.topic, t) for c, t, _ in reader.messages()]
    assert len(got) == 30
    assert got[:3] == [("/b", 1_000), ("/a", 1_001), ("/a", 1_002)]
