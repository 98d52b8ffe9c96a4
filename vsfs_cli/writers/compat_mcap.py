"""The one place vsfs touches private state of mcap's `Writer` (mcap pinned <2 in pyproject).

`mcap_writer.BulkWriter` writes chunks it built in bulk, so it must account for them the way the Writer
does for its own: statistics, the chunk index, the record builder and the stream, and the Writer's
private flush. mcap's public Writer only takes messages one by one (a Python call and a record per
message: 3M for a 5-minute log), and building the whole file from the public record classes means
re-implementing the summary section the Writer already gets right; until that is done, the private
names are reached only through `WriterState`, and tests/writers/test_compat_mcap.py fails loudly when
mcap renames or retypes any of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, BinaryIO

from mcap.data_stream import RecordBuilder
from mcap.records import ChunkIndex, Statistics
from mcap.writer import Writer

# The Writer's name-mangled attributes used here.
PRIVATE_NAMES = (
    "_Writer__statistics",
    "_Writer__record_builder",
    "_Writer__stream",
    "_Writer__flush",
    "_Writer__chunk_indices",
)


@dataclass(frozen=True)
class WriterState:
    """The private state of one mcap Writer that bulk-written chunks must update."""

    statistics: Statistics
    record_builder: RecordBuilder
    stream: BinaryIO
    flush: Callable[[], None]  # the builder's bytes to the stream (and into the data CRC, if enabled)
    chunk_indices: list[ChunkIndex]


def writer_state(writer: Writer) -> WriterState:
    """`writer`'s private state; a RuntimeError naming what is missing if mcap changed its Writer."""
    missing = [name for name in PRIVATE_NAMES if not hasattr(writer, name)]
    if missing:
        raise RuntimeError(f"mcap.writer.Writer lacks {missing}; pin mcap to a version vsfs supports")
    state: Any = writer
    return WriterState(
        statistics=state._Writer__statistics,
        record_builder=state._Writer__record_builder,
        stream=state._Writer__stream,
        flush=state._Writer__flush,
        chunk_indices=state._Writer__chunk_indices,
    )
