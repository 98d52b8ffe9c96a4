"""ROS 2 bags: a bag directory (metadata.yaml; sqlite3 or mcap storage, compressed or not) through
rosbags' rosbag2 Reader, and a bare `.db3` file (no metadata.yaml) read with sqlite3 directly.

Decoding goes through the one hook (`cdr.decoder_for`). The message definition comes from the bag
(rosbag2 stores it since Iron), else from rosbags' Humble store for standard types. On sqlite3
storage (not message-compressed) the mapped topics of the standard types are fetched in batches and
decoded with numpy instead (`rosbag2_sqlite.read_fast`), and the bag is opened without rosbags'
message counts (`compat_rosbags.QuickReader`).

`topics()` reads no message: counts and spans come from SQL for sqlite3 storage and from the MCAP
summary and message index for mcap storage (`_storage_stats`). Only if a storage file is neither does
it fall back to reading every message's time.
"""

from __future__ import annotations

import dataclasses
import re
import sqlite3
from collections import defaultdict
from collections.abc import Iterator, Mapping
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import ReaderError

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import RawLog, Salvage, TopicInfo
from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers import metering
from vsfs_cli.readers.cdr import default_schema, message_decoder
from vsfs_cli.readers.channels import TF_ROLES, RawTopic, TfRepass, build_rawlog
from vsfs_cli.readers.compat_rosbags import QuickReader
from vsfs_cli.readers.fast.mcap_fast import Decoded
from vsfs_cli.readers.fast.rosbag2_sqlite import DB_ERRORS, db3_stats, declared_size, read_fast, salvage_rows
from vsfs_cli.readers.joint_states import JointCollector
from vsfs_cli.readers.messages import normalize_msgtype
from vsfs_cli.readers.salvage import Tally
from vsfs_cli.readers.transforms import TfCollector, is_tf, standard_tf

_READ_ERRORS = (ReaderError, OSError, ValueError, KeyError, IndexError, EOFError, *DB_ERRORS)


@dataclass(frozen=True)
class _Conn:
    """A topic of the bag: type, serialization and message definition (encoding, text)."""

    topic: str
    msgtype: str
    serialization: str
    schema_encoding: str
    schema: str


def _schema(msgtype: str, encoding: str, text: str) -> tuple[str, str]:
    if text and encoding in ("ros2msg", "ros2idl"):
        return encoding, text
    fallback = default_schema(msgtype, 2)
    return ("ros2msg", fallback) if fallback else ("", "")


class _Base:
    path: Path
    channels: ChannelParams

    def _conns(self) -> dict[str, _Conn]:
        raise NotImplementedError

    def _iter(self, topics: set[str], window: LogWindow | None = None) -> Iterator[tuple[str, int, bytes]]:
        raise NotImplementedError

    def topics(self) -> list[TopicInfo]:
        return self._topics_by_reading()

    def _topics_by_reading(self) -> list[TopicInfo]:
        """Counts and spans from every message's log time (the slow way; tests compare against it)."""
        times: dict[str, list[int]] = {t: [] for t in self._conns()}
        self._collect(set(times), lambda topic, t, _: times[topic].append(t))
        return [
            TopicInfo(topic, normalize_msgtype(c.msgtype), len(times[topic]),
                      min(times[topic], default=0), max(times[topic], default=0))
            for topic, c in self._conns().items()
        ]  # fmt: skip

    def _collect(self, topics: set[str], keep: object, window: LogWindow | None = None) -> None:
        try:
            share = self._bytes_per_message() if metering.active() else None
            for topic, t, data in self._iter(topics, window):
                # rosbags reads the storage files itself: each message stands for its share of them
                metering.count(len(data) if share is None else share)
                keep(topic, t, data)  # type: ignore[operator]
        except _READ_ERRORS as err:
            raise InputError(
                f"{self.path}: cannot read the bag's messages ({type(err).__name__}: {err}); "
                "the bag is damaged"
            ) from err

    def _bytes_per_message(self) -> float | None:
        """The log's bytes over its message count, where the count is known without reading (else
        each message counts its payload's length)."""
        return None

    fast: bool = True  # False: the generic path only (rosbags / one query for all topics, per-message decode)

    def _sqlite_files(self) -> list[Path]:
        """The sqlite3 files holding the messages, if every storage is one (else [])."""
        return []

    def _fetch_sql(
        self, topics: set[str], windows: Mapping[str, LogWindow | None],
        joints: Mapping[str, JointCollector] | None = None,
    ) -> tuple[dict[str, list[bytes]], dict[str, list[int]]]:  # fmt: skip
        """One query per topic and file, straight from sqlite (no per-message Python beyond the row);
        a topic with a window fetches only its rows (WHERE on the indexed timestamp). A topic of
        `joints` goes to its collector a batch of rows at a time, keyed by time (read() sorts the
        others by time, stably), so its payloads are not kept."""
        payloads: dict[str, list[bytes]] = defaultdict(list)
        times: dict[str, list[int]] = defaultdict(list)
        for path in self._sqlite_files():
            db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
            with closing(db):
                ids = dict(db.execute("SELECT name, id FROM topics"))
                for topic in topics:
                    if topic not in ids:
                        continue
                    # rowid order is a plain table scan (ORDER BY timestamp walks the timestamp index
                    # with a row lookup each: 2x slower); read() sorts by time, stably, so equal
                    # timestamps stay in rowid order as in the index, like the generic query.
                    window = windows.get(topic)
                    q = "SELECT timestamp, data FROM messages WHERE topic_id = ?"
                    args: tuple[int, ...] = (ids[topic],)
                    if window is not None:
                        q += " AND timestamp BETWEEN ? AND ?"
                        args += (window.start_ns, window.end_ns)
                    order = " ORDER BY timestamp, id" if window is not None else " ORDER BY id"
                    cursor = db.execute(q + order, args)
                    if joints and topic in joints:
                        while rows := cursor.fetchmany(JOINT_BATCH):
                            _to_collector(joints[topic], rows)
                        continue
                    rows = cursor.fetchall()
                    metering.count(sum(len(r[1]) for r in rows))  # the payloads stand for sqlite's pages
                    times[topic] += [r[0] for r in rows]
                    payloads[topic] += [r[1] for r in rows]
        return payloads, times

    def read(self, mapping: Mapping[str, str], window: LogWindow | None = None) -> RawLog:
        try:
            return self._read(mapping, window, tf_fast=True)
        except TfRepass:  # the fast TF read dropped an edge found needed later: TF the generic way
            return self._read(mapping, window, tf_fast=False)

    def _read(self, mapping: Mapping[str, str], window: LogWindow | None, tf_fast: bool) -> RawLog:
        wanted = set(mapping.values())
        files = self._sqlite_files() if self.fast else []
        tf = self._tf_collector(mapping) if files and tf_fast else None
        decoded = self._read_fast(files, mapping, window, tf) if files else {}
        untimed = {t for r, t in mapping.items() if r in TF_ROLES}  # TF is read whole
        rest = wanted - set(decoded) - (untimed if tf is not None else set())
        payloads: dict[str, list[bytes]] = defaultdict(list)
        times: dict[str, list[int]] = defaultdict(list)
        conns = self._conns()

        def keep(topic: str, t: int, data: bytes) -> None:
            payloads[topic].append(data)
            times[topic].append(t)

        joints = {t: JointCollector(t, conns[t].serialization) for r, t in mapping.items()
                  if r == "joint_states" and files and t in rest}  # fmt: skip
        if files:
            try:
                payloads, times = self._fetch_sql(rest, {t: window for t in rest - untimed}, joints)
            except sqlite3.Error as err:
                raise InputError(
                    f"{self.path}: cannot read the bag's messages ({err}); the bag is damaged"
                ) from err
        else:
            self._collect(rest - untimed, keep, window)
            self._collect(rest & untimed, keep)
        raws = {}
        for topic, collector in joints.items():  # the first payload, for the type
            payloads[topic], times[topic] = (
                ([collector.first], [0]) if collector.first is not None else ([], [])
            )
        for topic in wanted:
            c = conns[topic]
            if tf is not None and topic in untimed:
                continue
            if not c.schema:
                raise InputError(
                    f"{self.path}: topic {topic!r} is {c.msgtype} and the bag carries no definition of it; "
                    "record with ROS 2 Iron or later (which stores definitions) or convert the bag to MCAP"
                )
            if topic in decoded:
                got, first = decoded[topic]
                payloads[topic], log_ns, order = [first], got[1], None
            else:
                log_ns = np.array(times[topic], dtype=np.int64)
                in_order = bool(np.all(log_ns[1:] >= log_ns[:-1]))
                order = None if in_order else np.argsort(log_ns, kind="stable")
            raws[topic] = RawTopic(
                topic=topic,
                msgtype=c.msgtype,
                message_encoding=c.serialization,
                schema_encoding=c.schema_encoding,
                schema_data=c.schema.encode(),
                payloads=payloads[topic] if order is None else [payloads[topic][i] for i in order],
                log_ns=log_ns if order is None else log_ns[order],
            )
        got_all = {t: d[0] for t, d in decoded.items()}
        return build_rawlog(str(self.path), mapping, raws, self.channels, decoded=got_all, fast=self.fast,
                            tf=tf, joints=joints)  # fmt: skip

    def _tf_collector(self, mapping: Mapping[str, str]) -> TfCollector | None:
        """A collector for the TF topics if they are CDR with the standard TFMessage definition;
        None: TF goes the generic way."""
        tf_roles = {t: r for r, t in mapping.items() if r in TF_ROLES}
        if not tf_roles:
            return None
        conns = self._conns()
        walked = {t for r, t in mapping.items() if r not in TF_ROLES and not self.channels.paths_of(r)}
        tf = TfCollector.for_read(tf_roles, self.channels, walked)
        for topic, role in tf_roles.items():
            c = conns[topic]
            schema = c.schema.encode()
            if (
                c.serialization != "cdr"
                or not is_tf(c.msgtype)
                or not standard_tf("cdr", c.schema_encoding, schema)
            ):
                return None
            tf.topic(
                topic,
                "cdr",
                role == "tf_static",
                message_decoder("cdr", c.msgtype, c.schema_encoding, schema),
            )
        return tf

    def _read_fast(
        self, files: list[Path], mapping: Mapping[str, str], window: LogWindow | None = None,
        tf: TfCollector | None = None,
    ) -> dict[str, tuple[Decoded, bytes]]:  # fmt: skip
        """The topics `rosbag2_sqlite.read_fast` decodes: CDR, with a definition, at the default paths
        of every role they are mapped to (not TF, no custom field paths)."""
        conns = self._conns()
        other = {t for r, t in mapping.items() if r in TF_ROLES or self.channels.paths_of(r)}
        plain = {t: (conns[t].msgtype, conns[t].schema_encoding, conns[t].schema)
                 for t in set(mapping.values()) - other
                 if conns[t].schema and conns[t].serialization == "cdr"}  # fmt: skip
        try:
            got = read_fast(files, plain, window, tf)
        except DB_ERRORS as err:
            raise InputError(
                f"{self.path}: cannot read the bag's messages ({err}); the bag is damaged"
            ) from err
        return {t: d for t, d in got.items() if d is not None}


JOINT_BATCH = 8192  # /joint_states rows fetched and decoded at a time


def _to_collector(collector: JointCollector, rows: list[tuple[int, bytes]]) -> None:
    """One batch of (timestamp, payload) rows into `collector`, keyed by time."""
    lens = np.fromiter((len(r[1]) for r in rows), dtype=np.int64, count=len(rows))
    metering.count(int(lens.sum()))  # the payloads stand for sqlite's pages
    offs = np.zeros(len(rows), dtype=np.int64)
    np.cumsum(lens[:-1], out=offs[1:])
    t_ns = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
    buf = np.frombuffer(b"".join(r[1] for r in rows), dtype=np.uint8)
    collector.add(buf, offs, lens, t_ns, seq=t_ns)


class Rosbag2Log(_Base):
    """A ROS 2 bag directory (the `OpenLog` of this format)."""

    def __init__(self, path: Path, channels: ChannelParams | None = None) -> None:
        self.path = path
        self.channels = channels or ChannelParams()
        try:
            self._reader = QuickReader(path)
            self._reader.open()
            metering.reading(self._storage_paths())  # the data files, not metadata.yaml
        except (*_READ_ERRORS, FileNotFoundError) as err:
            raise InputError(
                f"{path}: not a readable ROS 2 bag ({type(err).__name__}: {err}); "
                "check metadata.yaml and the storage files beside it"
            ) from err
        self._by_topic: dict[str, tuple[_Conn, list[Any]]] = {}
        for conn in self._reader.connections:
            msgdef = conn.msgdef
            enc = {MessageDefinitionFormat.MSG: "ros2msg", MessageDefinitionFormat.IDL: "ros2idl"}.get(
                msgdef.format, ""
            )
            schema_enc, schema = _schema(conn.msgtype, enc, msgdef.data)
            serialization = getattr(conn.ext, "serialization_format", "cdr")
            self._by_topic.setdefault(conn.topic, (_Conn(conn.topic, conn.msgtype, serialization,
                                                        schema_enc, schema), []))[1].append(conn)  # fmt: skip

    def close(self) -> None:
        self._reader.close()

    def salvage(self) -> Salvage | None:
        return None  # read through its metadata.yaml: as recorded

    def _conns(self) -> dict[str, _Conn]:
        return {topic: c for topic, (c, _) in self._by_topic.items()}

    def _bytes_per_message(self) -> float | None:
        # metadata.yaml's count; rosbags may read a decompressed copy, so payloads would overshoot
        n = self._reader.message_count
        return metering.data_size(self.path) / n if n > 0 else None

    def topics(self) -> list[TopicInfo]:
        stats = self._indexed_stats()
        if stats is None:
            return self._topics_by_reading()
        return [
            TopicInfo(topic, normalize_msgtype(c.msgtype), *stats.get(topic, (0, 0, 0)))
            for topic, c in self._conns().items()
        ]

    def _indexed_stats(self) -> dict[str, tuple[int, int, int]] | None:
        """topic -> (count, first, last log time) from the storage files' indexes, or None if one of
        them is not a local sqlite3 / mcap file (rosbags has decompressed file-compressed bags)."""
        storages = getattr(getattr(self._reader, "storage", None), "storages", None)
        if not storages:
            return None
        merged: dict[str, tuple[int, int, int]] = {}
        for storage in storages:
            path = getattr(storage, "path", None)
            if not isinstance(path, Path) or not path.is_file():
                return None
            got = _storage_stats(path, self.path)
            if got is None:
                return None
            for topic, (n, t0, t1) in got.items():
                if n == 0:
                    continue
                m, s0, s1 = merged.get(topic, (0, t0, t1))
                merged[topic] = (m + n, min(s0, t0), max(s1, t1))
        return merged

    def read(self, mapping: Mapping[str, str], window: LogWindow | None = None) -> RawLog:
        mcap = self._mcap_file() if self.fast else None
        if mcap is None:
            return super().read(mapping, window)
        # mcap storage: the MCAP reader's fast path (record walk + numpy decode) on the storage file;
        # the bag's own metadata is not the MCAP's, and the generic path gives none either
        from vsfs_cli.readers.mcap_reader import McapLog

        with closing(McapLog(mcap, self.channels)) as log:
            raw = log.read(mapping, window)
        return dataclasses.replace(raw, path=str(self.path), metadata={})

    def _storage_paths(self) -> list[Path]:
        """The storage files rosbags reads (for a file-compressed bag, its decompressed copies)."""
        storages = getattr(getattr(self._reader, "storage", None), "storages", None) or []
        paths = [getattr(s, "path", None) for s in storages]
        return [p for p in paths if isinstance(p, Path) and p.is_file()]

    def _mcap_file(self) -> Path | None:
        """The one storage file, if the bag has exactly one and it is an indexed MCAP file."""
        storages = getattr(getattr(self._reader, "storage", None), "storages", None) or []
        paths = [getattr(s, "path", None) for s in storages]
        if len(paths) != 1 or not isinstance(paths[0], Path) or not paths[0].is_file():
            return None
        with paths[0].open("rb") as f:
            return paths[0] if f.read(8) == b"\x89MCAP0\r\n" else None

    def _sqlite_files(self) -> list[Path]:
        if self._reader.compression_mode == "message":
            return []  # the rows hold zstd frames: the generic path (rosbags) decompresses them
        storages = getattr(getattr(self._reader, "storage", None), "storages", None) or []
        paths = [getattr(s, "path", None) for s in storages]
        if not paths or not all(isinstance(p, Path) and p.is_file() and _is_sqlite(p) for p in paths):
            return []
        return paths  # type: ignore[return-value]

    def _iter(self, topics: set[str], window: LogWindow | None = None) -> Iterator[tuple[str, int, bytes]]:
        conns = [c for topic in topics for c in self._by_topic[topic][1]]
        if not conns:
            return
        # rosbags' storages select by time themselves (sqlite: WHERE on the timestamp; mcap: chunk index)
        span = {} if window is None else {"start": window.start_ns, "stop": window.end_ns + 1}
        for conn, t, data in self._reader.messages(connections=conns, **span):
            yield conn.topic, t, data


class Db3Log(_Base):
    """A bare rosbag2 sqlite3 file without its metadata.yaml."""

    def __init__(self, path: Path, channels: ChannelParams | None = None) -> None:
        self.path = path
        self.channels = channels or ChannelParams()
        try:
            self._db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
            rows = self._db.execute("SELECT id, name, type, serialization_format FROM topics").fetchall()
            tables = {r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            defs = {}
            if "message_definitions" in tables:
                q = "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
                defs = {t: (e, d) for t, e, d in self._db.execute(q)}
        except sqlite3.Error as err:
            raise InputError(f"{path}: not a rosbag2 sqlite3 file ({err}); check the file") from err
        self._ids = {name: tid for tid, name, _, _ in rows}
        self._by_topic = {
            name: _Conn(name, msgtype, fmt, *_schema(msgtype, *defs.get(msgtype, ("", ""))))
            for _, name, msgtype, fmt in rows
        }

    def close(self) -> None:
        self._db.close()

    def salvage(self) -> Salvage | None:
        return None  # a whole bare .db3 (a cut one is a RowsLog)

    def _conns(self) -> dict[str, _Conn]:
        return self._by_topic

    def topics(self) -> list[TopicInfo]:
        stats = _db3_stats(self._db, self.path)
        return [
            TopicInfo(name, normalize_msgtype(c.msgtype), *stats.get(name, (0, 0, 0)))
            for name, c in self._by_topic.items()
        ]

    def _sqlite_files(self) -> list[Path]:
        return [self.path]

    def _iter(self, topics: set[str], window: LogWindow | None = None) -> Iterator[tuple[str, int, bytes]]:
        names = {self._ids[t]: t for t in topics}
        marks = ",".join("?" * len(names))
        args: list[int] = list(names)
        within = ""
        if window is not None:
            within, args = " AND timestamp BETWEEN ? AND ?", [*args, window.start_ns, window.end_ns]
        query = (
            f"SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({marks}){within}"
            " ORDER BY timestamp"
        )
        for tid, t, data in self._db.execute(query, args):
            yield names[tid], int(t), bytes(data)


class RowsLog(_Base):
    """A ROS 2 bag read from its sqlite3 storage files alone, as far as sqlite can read them: a bag
    directory whose metadata.yaml was never written (the recorder was killed), or a .db3 cut short."""

    def __init__(
        self, path: Path, files: list[Path], reason: str, channels: ChannelParams | None = None
    ) -> None:
        self.path = path
        self.channels = channels or ChannelParams()
        self.fast = False  # the rows are in memory: decoded by build_rawlog's batch decoder
        self._by_topic: dict[str, _Conn] = {}
        self._rows: dict[str, tuple[list[int], list[bytes]]] = {}
        tally = Tally(sum(f.stat().st_size for f in files))
        stops: list[str] = []
        for file in files:
            try:
                topics, defs, rows, why = salvage_rows(file)
            except (*DB_ERRORS, OSError) as err:
                raise InputError(
                    f"{path}: cannot read {file.name} as rosbag2 sqlite3 storage ({err})"
                ) from err
            names = {}
            for tid, name, msgtype, fmt in topics:
                names[tid] = name
                self._by_topic.setdefault(
                    name, _Conn(name, msgtype, fmt, *_schema(msgtype, *defs.get(msgtype, ("", ""))))
                )
                self._rows.setdefault(name, ([], []))
            for tid, stamp, data in rows:
                if tid in names:
                    times, datas = self._rows[names[tid]]
                    times.append(stamp)
                    datas.append(data)
            tally.count(np.array([r[1] for r in rows], dtype=np.int64))
            if why:
                stops.append(f"{file.name} unreadable after {len(rows)} messages ({why})")
                tally.good_end += min(file.stat().st_size, declared_size(file))
                break  # the files after a damaged one are not the bag's continuation as recorded
            tally.good_end += file.stat().st_size
        if tally.messages == 0:
            raise InputError(
                f"{path}: no message could be read from {', '.join(f.name for f in files)} ({reason})"
            )
        self._salvage = tally.salvage("; ".join([reason, *stops]))

    def close(self) -> None:
        self._rows = {}

    def salvage(self) -> Salvage | None:
        return self._salvage

    def _conns(self) -> dict[str, _Conn]:
        return self._by_topic

    def _iter(self, topics: set[str], window: LogWindow | None = None) -> Iterator[tuple[str, int, bytes]]:
        for topic in topics:
            times, datas = self._rows.get(topic, ([], []))
            for t, d in zip(times, datas, strict=True):
                if window is None or window.start_ns <= t <= window.end_ns:
                    yield topic, t, d

    def read(self, mapping: Mapping[str, str], window: LogWindow | None = None) -> RawLog:
        raw = super().read(mapping, window)
        warning = (f"{self.path}: read from its storage files alone ({self._salvage.reason}): "
                   f"{self._salvage.describe()}; analysing what was read")  # fmt: skip
        return dataclasses.replace(raw, warnings=(warning, *raw.warnings), salvage=self._salvage)


class McapStorageLog:
    """A bag directory without metadata.yaml whose storage is one MCAP file: read as that MCAP."""

    def __init__(self, path: Path, file: Path, reason: str, channels: ChannelParams) -> None:
        from vsfs_cli.readers.mcap_reader import McapLog

        self.path, self.reason = path, reason
        self._log = McapLog(file, channels)
        self._size = file.stat().st_size

    def topics(self) -> list[TopicInfo]:
        return self._log.topics()

    def salvage(self) -> Salvage | None:
        inner = self._log.salvage()
        if inner is not None:
            return dataclasses.replace(inner, reason=f"{self.reason}; {inner.reason}")
        infos = self._log.topics()
        return Salvage(self.reason, self._size, self._size, sum(t.count for t in infos),
                       max((t.end_ns for t in infos if t.count), default=0))  # fmt: skip

    def read(self, mapping: Mapping[str, str], window: LogWindow | None = None) -> RawLog:
        raw = self._log.read(mapping, window)
        salvage = self.salvage()
        assert salvage is not None
        warning = (
            f"{self.path}: read from its storage file alone: {salvage.describe()}; analysing what was read"
        )
        return dataclasses.replace(raw, path=str(self.path), metadata={}, salvage=salvage,
                                   warnings=(warning, *raw.warnings))  # fmt: skip

    def close(self) -> None:
        self._log.close()


def storage_files(bag: Path) -> list[Path]:
    """The storage files of a bag directory, in file-name order with numbers compared as numbers
    (rosbag2 splits into <name>_0, <name>_1 ... <name>_10)."""

    def key(p: Path) -> list[tuple[int, int | str]]:
        return [(0, int(x)) if x.isdigit() else (1, x) for x in re.split(r"(\d+)", p.name) if x]

    return sorted((p for p in bag.iterdir() if p.suffix in (".db3", ".mcap") and p.is_file()), key=key)


def _open_without_metadata(path: Path, channels: ChannelParams) -> RowsLog | McapStorageLog:
    files = storage_files(path)
    reason = "no metadata.yaml"
    mcaps = [f for f in files if f.suffix == ".mcap"]
    if mcaps and len(files) == 1:
        return McapStorageLog(path, mcaps[0], reason, channels)
    if mcaps:
        raise InputError(
            f"{path}: no metadata.yaml, and the storage is {len(files)} files with MCAP among them; vsfs"
            " reads such a directory only if its storage is sqlite3 files or one MCAP file: give the"
            " MCAP file itself"
        )
    return RowsLog(path, files, reason, channels)


def _is_sqlite(path: Path) -> bool:
    with path.open("rb") as f:
        return f.read(16) == b"SQLite format 3\x00"


def _db3_stats(db: sqlite3.Connection, where: Path) -> dict[str, tuple[int, int, int]]:
    """topic name -> (count, first, last timestamp), by SQL over rosbag2's messages table."""
    try:
        return db3_stats(db)
    except sqlite3.Error as err:
        raise InputError(f"{where}: cannot read the messages table ({err}); the file is damaged") from err


def _storage_stats(path: Path, bag: Path) -> dict[str, tuple[int, int, int]] | None:
    """Counts and spans of one storage file of a bag from its index: SQL or the MCAP summary."""
    with path.open("rb") as f:
        head = f.read(16)
    if head.startswith(b"SQLite format 3\x00"):
        try:
            db = sqlite3.connect(f"file:{path}?mode=ro&immutable=1", uri=True)
        except sqlite3.Error as err:
            raise InputError(f"{bag}: cannot open {path.name} ({err}); the bag is damaged") from err
        with closing(db):
            return _db3_stats(db, bag)
    if head.startswith(b"\x89MCAP0\r\n"):
        from vsfs_cli.readers.mcap_reader import McapLog

        with closing(McapLog(path)) as log:
            return {t.topic: (t.count, t.start_ns, t.end_ns) for t in log.topics()}
    return None


def open_rosbag2(path: Path, channels: ChannelParams) -> Rosbag2Log | Db3Log | RowsLog | McapStorageLog:
    if path.is_file():
        if path.stat().st_size < declared_size(path):  # cut short: what sqlite can read of it
            return RowsLog(path, [path], "the file is cut short", channels)
        return Db3Log(path, channels)
    if not (path / "metadata.yaml").is_file():
        return _open_without_metadata(path, channels)
    cut = _cut_sqlite_files(path)
    if cut:  # a copy cut short (a transfer or a disk that ran out): sqlite cannot open it as a whole
        file, size = cut[0], cut[0].stat().st_size
        reason = f"{file.name} is cut short: {size} of the {declared_size(file)} bytes its header declares"
        return RowsLog(path, [f for f in storage_files(path) if f.suffix == ".db3"], reason, channels)
    return Rosbag2Log(path, channels)


def _cut_sqlite_files(bag: Path) -> list[Path]:
    """The sqlite3 storage files of a bag directory shorter than their headers declare."""
    return [
        f
        for f in storage_files(bag)
        if f.suffix == ".db3" and _is_sqlite(f) and f.stat().st_size < declared_size(f)
    ]
