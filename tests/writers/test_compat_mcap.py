"""Contract test of writers/compat_mcap.py: the private state of mcap's Writer that BulkWriter updates
is still there, of the types it expects, and a file written through it reads back complete."""

from __future__ import annotations

import io

import pytest
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.records import Statistics

from vsfs_cli.writers.compat_mcap import PRIVATE_NAMES, writer_state
from vsfs_cli.writers.mcap_writer import BulkWriter


def test_the_private_writer_state_is_there() -> None:
    from mcap.writer import Writer

    stream = io.BytesIO()
    writer = Writer(stream)
    assert all(hasattr(writer, name) for name in PRIVATE_NAMES)
    state = writer_state(writer)
    assert isinstance(state.statistics, Statistics)
    assert isinstance(state.record_builder, RecordBuilder)
    assert state.stream is stream
    assert state.chunk_indices == []
    writer.start(profile="ros2", library="contract")
    state.flush()  # the Writer's own flush: the header reaches the stream
    assert stream.getvalue().startswith(b"\x89MCAP0\r\n")


def test_a_missing_name_fails_loudly() -> None:
    class NotAWriter:
        pass

    with pytest.raises(RuntimeError, match=r"mcap\.writer\.Writer lacks"):
        writer_state(NotAWriter())  # type: ignore[arg-type]


def test_bulk_chunks_are_accounted_for() -> None:
    stream = io.BytesIO()
    w = BulkWriter(stream, "zstd")
    w.start()
    cid = w.channel("/x", "std_msgs/msg/Empty", b"", {})
    w.write_messages((cid, i, 1_000 + i, 1_000 + i, b"\x00\x01\x00\x00") for i in range(10))
    w.finish()
    stream.seek(0)
    reader = make_reader(stream)
    summary = reader.get_summary()
    assert summary is not None
    assert summary.statistics is not None
    assert summary.statistics.message_count == 10
    assert summary.statistics.channel_message_counts == {cid: 10}
    assert len(summary.chunk_indexes) == 1
    assert [m.log_time for _, _, m in reader.iter_messages()] == [1_000 + i for i in range(10)]


def test_data_crcs_are_refused() -> None:
    with pytest.raises(ValueError, match="enable_data_crcs is not supported"):
        BulkWriter(io.BytesIO(), "zstd", enable_data_crcs=True)
