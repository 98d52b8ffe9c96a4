"""MCAP: ROS 2 profile (ros2msg/ros2idl, CDR), ROS 1 profile (ros1msg, ros1) and JSON channels.

The `mcap` package reads the records; decoding goes through `cdr.decoder_for`. `topics()` uses the
summary section (counts from the statistics, exact spans from the first and last chunk's message
index); a file without one (e.g. a recorder that crashed) is scanned instead, keeping every message
up to the point where the file ends.

`read()` with a summary tries the numpy fast path first (`mcap_fast`: own record walk + fixed-layout CDR
decode, ≈10 times the mcap package's per-message loop); topics it declines (other layouts, big-endian,
damage) are read here as before, so results are identical either way (tests/readers/test_mcap_fast.py).
"""

from __future__ import annotations

import io
import struct
from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel as McapChannel
from mcap.records import ChunkIndex, MessageIndex, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.summary import Summary
from numpy.typing import NDArray

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import I64, RawLog, Salvage, TopicInfo
from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers import metering
from vsfs_cli.readers.cdr import message_decoder
from vsfs_cli.readers.channels import TF_ROLES, RawTopic, TfRepass, build_rawlog
from vsfs_cli.readers.fast.mcap_fast import Decoded, FastTopic, NotFastDecodable, read_fast
from vsfs_cli.readers.fast.mcap_records import Inventory, iter_chunks
from vsfs_cli.readers.joint_states import JointCollector
from vsfs_cli.readers.messages import normalize_msgtype
from vsfs_cli.readers.metering import open_read
from vsfs_cli.readers.salvage import Tally
from vsfs_cli.readers.transforms import TfCollector, is_tf, standard_tf

# What a damaged or truncated file raises from inside the mcap package (zstd/lz4 raise their own
# error types, which we cannot name without importing them: they are caught as Exception there).
_READ_ERRORS = (McapError, struct.error, EOFError, OSError, ValueError, KeyError)
METADATA_NAME = "vsfs"  # keys of this metadata record go into RawLog.metadata unprefixed
COUNT_EVERY = 2000  # messages between two counts for the progress display

# A chunk may claim at most this many bytes uncompressed: the mcap package allocates what a chunk
# claims before decompressing it, so a damaged or hostile size field would exhaust memory. Recorders
# write chunks of a few MB; real sensor data compresses far less than 1000:1.
MAX_CHUNK_BYTES = 1 << 30
MAX_CHUNK_RATIO = 1000
_MIN_CHUNK_LIMIT = 64 << 20
_OP_FOOTER, _OP_CHUNK, _OP_MESSAGE_INDEX, _OP_DATA_END = 0x02, 0x06, 0x07, 0x0F
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel id, byte length of the entries
_MAGIC_SIZE = 8


@dataclass
class _Scan:
    """Everything a linear pass over a file without a usable summary found."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, McapChannel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=lambda: defaultdict(int))
    first: dict[int, int] = field(default_factory=dict)
    last: dict[int, int] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    warning: str = ""
    salvage: Salvage | None = None  # set when the file has no readable summary (cut off)


class McapLog:
    """An opened MCAP file (the `OpenLog` of this format)."""

    def __init__(self, path: Path, channels: ChannelParams | None = None, *, fast: bool = True) -> None:
        self.path = path
        self.fast = fast  # False: decode every topic with the generic decoder (tests compare both)
        self.channels = channels or ChannelParams()
        try:
            self._file: IO[bytes] = open_read(path)
        except OSError as err:
            raise InputError(f"{path}: cannot open: {err.strerror}") from err
        try:
            self._reader = SeekingReader(self._file, validate_crcs=True)
        except (McapError, struct.error) as err:
            self._file.close()
            why = str(err) or "empty or too short"
            raise InputError(f"{path}: not an MCAP file ({why}); check the file or its suffix") from err
        try:
            check_chunk_sizes(self._file, path)
        except BaseException:
            self._file.close()
            raise
        self._summary = self._read_summary()
        self._scan: _Scan | None = None

    def close(self) -> None:
        self._file.close()

    # --- summary or scan -------------------------------------------------------------------------

    def _read_summary(self) -> Summary | None:
        """The summary if it can serve both topics() and read(), else None (then we scan; without a
        readable footer the file was cut off, and the scan is a salvage)."""
        self._footerless = False
        self._partial_summary: Summary | None = None
        try:
            summary = self._reader.get_summary()
        except _READ_ERRORS:
            self._footerless = True
            return None  # no footer: truncated
        self._partial_summary = summary  # channels a file without messages lists only here
        if summary is None or summary.statistics is None or not summary.chunk_indexes:
            return None
        return summary

    def _scanned(self) -> _Scan:
        """One linear pass over every record (mcap_records, as far as the file goes): channels,
        counts, spans, metadata, and how far the readable part reaches."""
        if self._scan is not None:
            return self._scan
        scan, inv = _Scan(), Inventory()
        tally = Tally(self.path.stat().st_size)
        try:
            for chunk in iter_chunks(self.path, lambda ch: True, inv, salvage=True):
                for cid, (log_ns, _, _) in chunk.channels.items():
                    if len(log_ns):
                        scan.counts[cid] += len(log_ns)
                        scan.first[cid] = min(scan.first.get(cid, int(log_ns.min())), int(log_ns.min()))
                        scan.last[cid] = max(scan.last.get(cid, int(log_ns.max())), int(log_ns.max()))
                        tally.count(log_ns)
                tally.good_end = inv.good_end
        except InputError as err:  # not an MCAP at all (bad magic)
            raise InputError(
                f"{self.path}: cannot read MCAP records ({err}); the file is damaged or not MCAP"
            ) from err
        scan.schemas, scan.channels, scan.metadata = inv.schemas, inv.channels, inv.metadata
        if self._partial_summary is not None:
            for sid, schema in self._partial_summary.schemas.items():
                scan.schemas.setdefault(sid, schema)
            for cid, channel in self._partial_summary.channels.items():
                scan.channels.setdefault(cid, channel)
        tally.good_end = inv.good_end
        if self._footerless:
            reason = inv.cut or "summary section cut off"
            if tally.messages == 0:
                raise InputError(
                    f"{self.path}: cannot read MCAP records: the file has no summary and no complete "
                    f"message ({reason}); the file is damaged or was cut off before anything was written"
                )
            scan.salvage = tally.salvage(reason)
            scan.warning = (
                f"{self.path}: no summary section (the recording was cut off, e.g. by power loss, or "
                f"damaged): {scan.salvage.describe()}; analysing what was read"
            )
        self._scan = scan
        return scan

    def _scanned_payloads(self, topics: set[str]) -> dict[int, tuple[list[int], list[bytes]]]:
        """The log times and payloads of `topics`, walking the file as far as `_scanned` did."""
        kept: dict[int, tuple[list[int], list[bytes]]] = {}
        for chunk in iter_chunks(self.path, lambda ch: ch.topic in topics, salvage=True):
            for cid, (log_ns, offs, lens) in chunk.channels.items():
                times, datas = kept.setdefault(cid, ([], []))
                times += log_ns.tolist()
                datas += [chunk.data[o : o + n] for o, n in zip(offs.tolist(), lens.tolist(), strict=True)]
        return kept

    def salvage(self) -> Salvage | None:
        return self._scanned().salvage if self._summary is None else None

    def _message_index_span(self, chunks: list[ChunkIndex], cid: int) -> tuple[int, int] | None:
        """Exact first/last log time of a channel from the message index of its first and last chunk."""
        first = min(chunks, key=lambda c: c.message_start_time)
        last = max(chunks, key=lambda c: c.message_end_time)
        times = []
        for chunk in (first, last):
            offset = chunk.message_index_offsets[cid]
            stamps = self._index_log_times(offset)
            if stamps is None:
                self._file.seek(offset)
                record = next(StreamReader(self._file, skip_magic=True).records)
                if not isinstance(record, MessageIndex):
                    return None
                stamps = np.array([t for t, _ in record.records], dtype=np.uint64)
            if len(stamps) == 0:
                return None
            times.append((int(stamps.min()), int(stamps.max())))
        return times[0][0], times[1][1]

    def _index_log_times(self, offset: int) -> NDArray[np.uint64] | None:
        """The log times of the MessageIndex record at offset, read with numpy (mcap parses each entry
        in Python: ~30 ms for a 5-minute 1 kHz log); None unless the record is exactly a plain message
        index (then mcap reads it, with its errors)."""
        self._file.seek(offset)
        head = self._file.read(_INDEX_HEAD.size)
        if len(head) < _INDEX_HEAD.size:
            return None
        opcode, length, _channel, nbytes = _INDEX_HEAD.unpack(head)
        if opcode != _OP_MESSAGE_INDEX or nbytes % 16 or length != 6 + nbytes:
            return None
        entries = self._file.read(nbytes)
        if len(entries) < nbytes:
            return None
        return np.frombuffer(entries, dtype="<u8")[0::2]  # (log_time, offset) pairs

    # --- OpenLog ---------------------------------------------------------------------------------

    def topics(self) -> list[TopicInfo]:
        try:
            return self._topics()
        except _READ_ERRORS as err:
            raise InputError(f"{self.path}: cannot read the MCAP index ({err}); the file is damaged") from err

    def _topics(self) -> list[TopicInfo]:
        if self._summary is None:
            s = self._scanned()
            return _topic_infos(s.channels, s.schemas, s.counts, lambda c: (s.first[c], s.last[c]))
        summary = self._summary
        stats = summary.statistics
        assert stats is not None
        counts = stats.channel_message_counts
        by_channel: dict[int, list[ChunkIndex]] = defaultdict(list)
        for chunk in summary.chunk_indexes:
            for cid in chunk.message_index_offsets:
                by_channel[cid].append(chunk)

        def span(cid: int) -> tuple[int, int]:
            chunks = by_channel.get(cid)
            exact = self._message_index_span(chunks, cid) if chunks else None
            if exact is not None:
                return exact
            return stats.message_start_time, stats.message_end_time

        return _topic_infos(summary.channels, summary.schemas, counts, span)

    def read(self, mapping: Mapping[str, str], window: LogWindow | None = None) -> RawLog:
        try:
            return self._read(mapping, window, tf_fast=self.fast)
        except TfRepass:  # the fast TF read dropped an edge found needed later: TF the generic way
            return self._read(mapping, window, tf_fast=False)

    def _read(self, mapping: Mapping[str, str], window: LogWindow | None, tf_fast: bool) -> RawLog:
        wanted = set(mapping.values())
        # TF is read whole (a static transform may be published once, before the window)
        untimed = {t for r, t in mapping.items() if r in TF_ROLES}
        warnings: list[str] = []
        fast: dict[str, FastTopic | None] = {}
        # the numpy path takes the known types at their default paths, not custom paths
        # /robot_description: one message, fetched through the index rather than in the walk;
        # /joint_states is decoded in the walk, batch by batch (its payloads are not kept)
        kinematic = {"robot_description", "joint_states"}
        plain = {t for r, t in mapping.items()
                 if r not in TF_ROLES and r not in kinematic and not self.channels.paths_of(r)}  # fmt: skip
        gathered: dict[str, JointCollector] = {}
        salvage = None
        if self._summary is None:
            scan = self._scanned()
            schemas, channels, meta, salvage = scan.schemas, scan.channels, scan.metadata, scan.salvage
            if scan.warning:
                warnings.append(scan.warning)
            counts: Mapping[int, int] = scan.counts
        else:
            schemas, channels = self._summary.schemas, self._summary.channels
            assert self._summary.statistics is not None
            counts = self._summary.statistics.channel_message_counts  # sizes the output arrays
        tf = self._tf_collector(mapping, channels, schemas, plain) if tf_fast and self.fast else None
        if self.fast:
            gathered = self._joint_collectors(mapping, channels, counts)
        if tf is not None:  # sizes its columns once
            for topic in tf.topics:
                tf.expect(topic, sum(counts.get(cid, 0) for cid, ch in channels.items() if ch.topic == topic))
        # TF in the walk: every chunk is read (TF is whole), the other channels are cut later
        walk_window = window if tf is None else None
        fast = self._read_fast(sorted(plain), channels, schemas, counts, walk_window, tf, gathered)
        generic = {t for t in wanted if fast.get(t) is None and not (tf is not None and t in untimed)}
        generic -= set(gathered)
        if self._summary is None:
            kept = self._scanned_payloads(generic) if generic else {}
        else:
            kept = self._messages(generic - untimed, window) if generic - untimed else {}
            kept |= self._messages(generic & untimed) if generic & untimed else {}
            meta = self._metadata()
        by_topic: dict[str, list[int]] = defaultdict(list)
        for cid, ch in channels.items():
            by_topic[ch.topic].append(cid)
        raws: dict[str, RawTopic] = {}
        decoded: dict[str, Decoded] = {}
        for role, topic in mapping.items():
            got = fast.get(topic)
            if tf is not None and role in TF_ROLES:
                continue
            if got is not None:
                (header_ns, log_ns, fields), first = got
                if len(log_ns) == 0:
                    raise InputError(f"{self.path}: topic {topic!r} ({role}) has no messages")
                decoded[topic] = (header_ns, log_ns, fields)
                # one payload for the frame_id: the first message at the topic's first log time
                t0 = np.array([log_ns.min()], dtype=np.int64)
                raws[topic] = self._raw(topic, channels[by_topic[topic][0]], schemas, [first], t0)
                continue
            if topic in gathered:
                joints = gathered[topic]
                if not joints.count or joints.first is None:
                    raise InputError(f"{self.path}: topic {topic!r} ({role}) has no messages")
                raws[topic] = self._raw(topic, channels[by_topic[topic][0]], schemas, [joints.first],
                                        np.zeros(1, np.int64))  # fmt: skip
                continue
            else:
                times = [t for cid in by_topic.get(topic, []) for t in kept.get(cid, ([], []))[0]]
                payloads = [d for cid in by_topic.get(topic, []) for d in kept.get(cid, ([], []))[1]]
            if not payloads:
                raise InputError(f"{self.path}: topic {topic!r} ({role}) has no messages")
            log_times = np.array(times, dtype=np.int64)
            raws[topic] = self._raw(topic, channels[by_topic[topic][0]], schemas, payloads, log_times)
        # fast=False: the topics the numpy path can take went through mcap_fast already
        return build_rawlog(str(self.path), mapping, raws, self.channels, _flatten(meta), warnings, decoded,
                            fast=False, salvage=salvage, tf=tf, joints=gathered)  # fmt: skip

    @staticmethod
    def _joint_collectors(
        mapping: Mapping[str, str], channels: Mapping[int, McapChannel], counts: Mapping[int, int]
    ) -> dict[str, JointCollector]:
        """A collector for the /joint_states topic, decoded in the chunk walk (the first channel's
        encoding for all, as the generic path decodes them), sized from the summary's counts."""
        out = {}
        for role, topic in mapping.items():
            mine = [cid for cid, ch in channels.items() if ch.topic == topic]
            if role == "joint_states" and mine:
                expected = sum(counts.get(cid, 0) for cid in mine)
                out[topic] = JointCollector(topic, channels[mine[0]].message_encoding, expected)
        return out

    def _tf_collector(
        self,
        mapping: Mapping[str, str],
        channels: Mapping[int, McapChannel],
        schemas: Mapping[int, Schema],
        walked: set[str],
    ) -> TfCollector | None:
        """A collector for the TF topics if every channel of them is CDR or ROS 1 with the standard
        TFMessage schema (one encoding per topic); None: TF goes the generic way. `walked`: the
        other topics of the walk (their frames are awaited)."""
        tf_roles = {t: r for r, t in mapping.items() if r in TF_ROLES}
        if not tf_roles:
            return None
        tf = TfCollector.for_read(tf_roles, self.channels, walked)
        for topic, role in tf_roles.items():
            mine = [ch for ch in channels.values() if ch.topic == topic]
            found = [schemas.get(ch.schema_id) for ch in mine]
            if not mine or len({ch.message_encoding for ch in mine}) != 1:
                return None
            for ch, schema in zip(mine, found, strict=True):
                if (
                    schema is None
                    or not is_tf(schema.name)
                    or not standard_tf(ch.message_encoding, schema.encoding, bytes(schema.data))
                ):
                    return None
            ch, schema = mine[0], found[0]
            assert schema is not None
            decode = message_decoder(ch.message_encoding, schema.name, schema.encoding, schema.data)
            tf.topic(topic, ch.message_encoding, role == "tf_static", decode)
        return tf

    def _read_fast(
        self,
        topics: list[str],
        channels: Mapping[int, McapChannel],
        schemas: Mapping[int, Schema],
        counts: Mapping[int, int],
        window: LogWindow | None = None,
        tf: TfCollector | None = None,
        joints: dict[str, JointCollector] | None = None,
    ) -> dict[str, FastTopic | None]:
        """The numpy path (mcap_fast) for the topics it can take; None marks the ones it cannot.
        Only NotFastDecodable hands everything to the generic decoder; a damaged file is an InputError
        (without a summary the walk stops at the damage instead, as `_scanned` does)."""
        if not self.fast or not (topics or tf is not None or joints):
            return {}  # nothing to walk the file for (e.g. /robot_description alone)
        try:
            return read_fast(self.path, topics, channels, schemas, counts, salvage=self._summary is None,
                             window=window, tf=tf, tf_topics=tf.topics if tf is not None else (),
                             joints=joints)  # fmt: skip
        except NotFastDecodable:
            if tf is not None:
                raise TfRepass from None  # everything the generic way, TF too
            if joints:
                joints.clear()  # the joints too
            return {}
        except InputError:
            raise
        except (*_READ_ERRORS, IndexError, struct.error) as err:
            raise InputError(
                f"{self.path}: cannot read MCAP chunks ({type(err).__name__}: {err}); the file is damaged"
            ) from err

    def _messages(
        self, topics: set[str], window: LogWindow | None = None
    ) -> dict[int, tuple[list[int], list[bytes]]]:
        """Per channel id, the log times and payloads of `topics`, through mcap's reader and the index
        (which skips the chunks outside the window)."""
        kept: dict[int, tuple[list[int], list[bytes]]] = {}
        start, end = (None, None) if window is None else (window.start_ns, window.end_ns)
        metering.begin(f"reading {', '.join(sorted(topics))}", self._message_count(topics))
        try:
            messages = self._reader.iter_messages(
                topics=topics, starting_at=start, ending_at=end, log_time_order=False
            )
            n = 0
            for n, (_, channel, message) in enumerate(messages, 1):
                times, datas = kept.setdefault(channel.id, ([], []))
                times.append(message.log_time)
                datas.append(message.data)
                if n % COUNT_EVERY == 0:
                    metering.advance(COUNT_EVERY)
            metering.advance(n % COUNT_EVERY)
        except Exception as err:
            raise InputError(
                f"{self.path}: cannot read MCAP messages ({type(err).__name__}: {err}); the file is damaged"
            ) from err
        return kept

    def _message_count(self, topics: set[str]) -> int:
        """The messages on `topics` in the summary's statistics (0: not known)."""
        if self._summary is None or self._summary.statistics is None:
            return 0
        counts = self._summary.statistics.channel_message_counts
        return sum(counts.get(cid, 0) for cid, ch in self._summary.channels.items() if ch.topic in topics)

    def _metadata(self) -> list[Metadata]:
        try:
            return list(self._reader.iter_metadata())
        except _READ_ERRORS as err:
            raise InputError(f"{self.path}: cannot read MCAP metadata ({err}); the file is damaged") from err

    def _raw(
        self, topic: str, ch: McapChannel, schemas: Mapping[int, Schema], payloads: list[bytes], log_ns: I64
    ) -> RawTopic:
        schema = schemas.get(ch.schema_id)
        if schema is None and ch.message_encoding != "json":
            raise InputError(f"{self.path}: topic {topic!r} has no schema; vsfs needs the message definition")
        return RawTopic(
            topic=topic,
            msgtype=schema.name if schema else "",
            message_encoding=ch.message_encoding,
            schema_encoding=schema.encoding if schema else "",
            schema_data=schema.data if schema else b"",
            payloads=payloads,
            log_ns=log_ns,
        )


def _topic_infos(
    channels: Mapping[int, McapChannel],
    schemas: Mapping[int, Schema],
    counts: Mapping[int, int],
    span: Callable[[int], tuple[int, int]],
) -> list[TopicInfo]:
    infos: dict[str, TopicInfo] = {}
    for cid, ch in sorted(channels.items()):
        schema = schemas.get(ch.schema_id)
        msgtype = normalize_msgtype(schema.name) if schema else ""
        count = counts.get(cid, 0)
        start, end = span(cid) if count else (0, 0)
        if ch.topic in infos:  # the same topic on several channels: merge
            prev = infos[ch.topic]
            if count and prev.count:
                start, end = min(start, prev.start_ns), max(end, prev.end_ns)
            elif prev.count:
                start, end = prev.start_ns, prev.end_ns
            count += prev.count
        infos[ch.topic] = TopicInfo(ch.topic, msgtype, count, start, end)
    return list(infos.values())


def _flatten(records: list[Metadata]) -> dict[str, str]:
    """Metadata records -> one dict: keys of the "vsfs" record as they are, others as "<name>.<key>"."""
    out: dict[str, str] = {}
    for record in records:
        for key, value in record.metadata.items():
            out[key if record.name == METADATA_NAME else f"{record.name}.{key}"] = value
    return out


def check_chunk_sizes(f: IO[bytes], path: Path) -> None:
    """InputError if a compressed chunk claims (in its header or its zstd/lz4 frame) an uncompressed
    size beyond MAX_CHUNK_BYTES or MAX_CHUNK_RATIO times its compressed size.

    Walks the top-level records by their lengths (seeking past the data) up to the data end, so it
    costs one small read per record; a record running past the end of the file ends the walk (the
    readers then report the truncation).
    """
    size = f.seek(0, io.SEEK_END)
    pos = _MAGIC_SIZE
    while pos + 9 <= size:
        f.seek(pos)
        opcode, length = struct.unpack("<BQ", f.read(9))
        if opcode in (_OP_DATA_END, _OP_FOOTER) or pos + 9 + length > size:
            break
        if opcode == _OP_CHUNK:
            _check_chunk(f.read(min(length, 512)), pos, path)
        pos += 9 + length
    f.seek(0)


def _check_chunk(head: bytes, offset: int, path: Path) -> None:
    # start u64, end u64, uncompressed size u64, crc u32, compression (u32 length + text), records u64 + data
    if len(head) < 32:
        return  # too short to hold a chunk header: the mcap package reports it
    claimed, _crc, name_len = struct.unpack_from("<QII", head, 16)
    compression = head[32 : 32 + name_len].decode("utf-8", "replace")
    data_at = 32 + name_len + 8
    if compression not in ("zstd", "lz4") or len(head) < data_at + 8:
        return  # uncompressed chunks allocate nothing beyond what the file holds
    (stored,) = struct.unpack_from("<Q", head, data_at - 8)
    limit = min(MAX_CHUNK_BYTES, max(_MIN_CHUNK_LIMIT, MAX_CHUNK_RATIO * stored))
    framed = _frame_content_size(compression, head[data_at:])
    for what, value in (("header", claimed), (f"{compression} frame", framed)):
        if value is not None and value > limit:
            raise InputError(
                f"{path}: the chunk at byte {offset} claims {value} bytes uncompressed (its {what}) from "
                f"{stored} compressed, over the limit of {limit}; the file is damaged, vsfs refuses to "
                "decompress it (try `mcap recover` on a copy)"
            )


def _frame_content_size(compression: str, frame: bytes) -> int | None:
    """The content size a zstd or lz4 frame header declares, None if it declares none or is unreadable."""
    try:
        if compression == "zstd":
            import zstandard

            n = zstandard.frame_content_size(frame)
            return n if n >= 0 else None
        import lz4.frame

        n = lz4.frame.get_frame_info(frame).get("content_size", 0)
        return n if n > 0 else None
    except Exception:  # a garbled frame header: the decompressor reports it
        return None


def open_mcap(path: Path, channels: ChannelParams) -> McapLog:
    return McapLog(path, channels)
