"""An MCAP file written from mcap's public record classes (`mcap.records`, `mcap.data_stream`), for
writers that build their chunks in bulk (mcap_writer.BulkWriter).

mcap's own Writer takes messages one by one (a Python call and a record per message: 3M for a
5-minute log) and keeps the state a chunk must be accounted in (statistics, chunk index, stream,
data CRC) private. Here that state is ours: the data section (header, schemas, channels, metadata,
chunks each followed by its message indexes), then the same summary section as mcap's Writer writes
(schemas, channels, statistics, chunk, attachment and metadata indexes, summary offsets, footer with
the summary CRC). Every byte of the data section goes through `_write`, so its CRC in DataEnd is right
when asked for.
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from typing import BinaryIO

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from numpy.typing import NDArray

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel id, bytes of entries

# channel id -> (log times, offsets of the message records in the uncompressed chunk)
ChunkMessageIndex = dict[int, tuple[NDArray[np.int64], NDArray[np.uint64]]]


def message_index(channel_id: int, times: NDArray[np.int64], offsets: NDArray[np.uint64]) -> bytes:
    """One MessageIndex record, packed with numpy: the bytes `mcap.records.MessageIndex.write` gives
    (tests/writers/test_mcap_file.py compares them), without a Python call per message."""
    entries = np.empty((len(times), 2), dtype="<u8")
    entries[:, 0], entries[:, 1] = times, offsets
    head = _MESSAGE_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + entries.nbytes, channel_id, entries.nbytes)
    return head + entries.tobytes()


class McapFile:
    """One MCAP file on `stream`: `start`, then schemas, channels, metadata and chunks in any order
    (a channel before the chunks holding its messages), then `finish`. Ids count from 1, as mcap's
    Writer counts them. `data_crc`: write the data section's CRC-32 into DataEnd (else 0, "not
    computed", as mcap's Writer does by default)."""

    def __init__(self, stream: BinaryIO, data_crc: bool = False) -> None:
        self._stream = stream
        self._data_crc: int | None = 0 if data_crc else None
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self.statistics = Statistics(
            attachment_count=0,
            channel_count=0,
            channel_message_counts=defaultdict(int),
            chunk_count=0,
            message_count=0,
            metadata_count=0,
            message_start_time=0,
            message_end_time=0,
            schema_count=0,
        )

    def _write(self, data: bytes | memoryview) -> None:
        if self._data_crc is not None:
            self._data_crc = zlib.crc32(data, self._data_crc)
        self._stream.write(data)

    def _record(self, record: McapRecord) -> int:
        """Write one record to the data section; its offset in the file."""
        builder = RecordBuilder()
        record.write(builder)
        offset = self._stream.tell()
        self._write(builder.end())
        return offset

    def start(self, profile: str = "ros2", library: str = "vsfs") -> None:
        self._write(MAGIC)
        self._record(Header(profile=profile, library=library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self.statistics.schema_count += 1
        self._record(schema)
        return schema.id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=metadata,
        )
        self._channels.append(channel)
        self.statistics.channel_count += 1
        self._record(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        builder = RecordBuilder()
        Metadata(name=name, metadata=data).write(builder)
        record = builder.end()
        self._metadata_indexes.append(
            MetadataIndex(offset=self._stream.tell(), length=len(record), name=name)
        )
        self.statistics.metadata_count += 1
        self._write(record)

    def add_chunk(
        self,
        records: bytes | memoryview,
        compressed: bytes,
        compression: str,
        start: int,
        end: int,
        index: ChunkMessageIndex,
    ) -> None:
        """One chunk: `records` (message records, uncompressed) stored as `compressed` ("" for none:
        then `compressed` is `records`), its message indexes after it, and its entry in the chunk
        index and the statistics. `start`/`end`: the least and greatest log time in it."""
        stats = self.statistics
        stats.message_start_time = start if stats.message_count == 0 else min(stats.message_start_time, start)
        stats.message_end_time = max(stats.message_end_time, end)
        stats.chunk_count += 1
        chunk_start = self._record(
            Chunk(
                compression=compression,
                data=compressed,
                message_start_time=start,
                message_end_time=end,
                uncompressed_crc=zlib.crc32(records),
                uncompressed_size=len(records),
            )
        )
        index_start = self._stream.tell()
        offsets, blobs, length = {}, [], 0
        for cid, (times, offs) in index.items():
            stats.channel_message_counts[cid] += len(times)
            stats.message_count += len(times)
            blob = message_index(cid, times, offs)
            offsets[cid] = index_start + length
            blobs.append(blob)
            length += len(blob)
        self._write(b"".join(blobs))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=start,
                message_end_time=end,
                chunk_start_offset=chunk_start,
                chunk_length=index_start - chunk_start,
                message_index_offsets=offsets,
                message_index_length=length,
                compression=compression,
                compressed_size=len(compressed),
                uncompressed_size=len(records),
            )
        )

    def finish(self) -> None:
        """DataEnd, the summary section and the footer; the stream is left open."""
        self._record(DataEnd(data_section_crc=self._data_crc or 0))
        summary_start = self._stream.tell()
        builder = RecordBuilder()
        groups: list[SummaryOffset] = []
        for opcode, records in (
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [self.statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, []),  # an empty group, as mcap's Writer writes it
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        ):
            group_start = builder.count
            for record in records:
                record.write(builder)
            groups.append(SummaryOffset(opcode, summary_start + group_start, builder.count - group_start))
        summary_offset_start = summary_start + builder.count
        for group in groups:
            group.write(builder)
        summary = builder.end()
        # the summary CRC covers the summary section and the footer up to the CRC itself
        head = struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start)
        self._stream.write(summary)
        footer = RecordBuilder()
        Footer(
            summary_start=summary_start,
            summary_offset_start=summary_offset_start,
            summary_crc=zlib.crc32(head, zlib.crc32(summary)),
        ).write(footer)
        self._stream.write(footer.end())
        self._stream.write(MAGIC)
