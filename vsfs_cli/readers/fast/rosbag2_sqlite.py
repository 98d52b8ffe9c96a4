"""The ROS 2 bag reader's sqlite3 fast paths: open without counting, fetch in batches, decode with numpy.

rosbags' sqlite3 storage counts every topic's messages and the bag's time span when it opens (a join
and a scan over every message: ~0.5 s per 1M messages) although vsfs takes counts and spans from
its own query (`rosbag2_reader._db3_stats`). `compat_rosbags.QuickReader` is rosbags' rosbag2 Reader
whose sqlite3 storage reads only the topics and message definitions tables (`msgcount` 0, default
metadata); its connections are otherwise rosbags' own (tested against it), and its `messages()` is
rosbags'.

`read_fast` fetches the wanted topics' rows in batches (one query per storage file, rowid order) and
decodes each batch's payloads where they lie, joined into one buffer, with `fastcdr.decode_batch`:
no Python object per message beyond the row sqlite3 hands over.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Mapping, Sequence
from contextlib import closing
from itertools import islice
from pathlib import Path
from typing import Any

import apsw
import numpy as np

from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers.fast import fastcdr
from vsfs_cli.readers.fast.mcap_fast import Decoded, role_fields, standard_layout
from vsfs_cli.readers.messages import normalize_msgtype
from vsfs_cli.readers.metering import count
from vsfs_cli.readers.transforms import TfCollector

DB_ERRORS = (sqlite3.Error, apsw.Error)  # what a damaged file raises from read_fast or db3_stats

BATCH = 8192  # rows per fetch: per-batch numpy work is noise, and the rows stay in the CPU caches


def read_fast(
    files: Sequence[Path],
    topics: Mapping[str, tuple[str, str, str]],
    window: LogWindow | None = None,
    tf: TfCollector | None = None,
) -> dict[str, tuple[Decoded, bytes] | None]:
    """topics: name -> (msgtype, schema encoding, schema text). Returns name -> ((header_ns, log_ns,
    fields), the first message's payload), messages by log time (stable: ties in file, then rowid
    order, as the generic path gives them), or None where the generic decoder must run (a
    non-standard definition, a batch outside the fixed layout, no message). window: only the rows
    stamped inside it are fetched (a WHERE on the bag's timestamp column, which rosbag2 indexes).
    tf: the collector of the TF topics registered with it (CDR, standard definitions: the caller
    checks), fed from the same rows, each batch's other topics first; TF is read whole, so with it
    the window is left to the caller."""
    if tf is not None:
        window = None
    ok = {t: normalize_msgtype(m) for t, (m, enc, text) in topics.items()
          if standard_layout(m, enc, text.encode())}  # fmt: skip
    pieces: dict[str, list[tuple[np.ndarray, dict[str, np.ndarray]]]] = {t: [] for t in ok}
    first: dict[str, tuple[int, bytes]] = {}
    for path in files:
        # apsw (which rosbags reads sqlite3 with) hands over rows ~2x faster than the sqlite3 module
        flags = apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI
        with closing(apsw.Connection(f"file:{path}?immutable=1", flags=flags)) as db:
            names = dict(db.execute("SELECT id, name FROM topics"))
            ids = {tid: name for tid, name in names.items() if name in ok or (tf and name in tf.topics)}
            _fetch_file(db, ids, ok, pieces, first, every=len(ids) == len(names), window=window, tf=tf)
    out: dict[str, tuple[Decoded, bytes] | None] = {t: None for t in topics}
    for topic, parts in pieces.items():
        if parts and topic in ok and topic in first:
            out[topic] = (_merge(ok[topic], parts), first[topic][1])
    return out


def _fetch_file(
    db: apsw.Connection,
    ids: dict[int, str],
    ok: dict[str, str],
    pieces: dict[str, list[tuple[np.ndarray, dict[str, np.ndarray]]]],
    first: dict[str, tuple[int, bytes]],
    every: bool,
    window: LogWindow | None = None,
    tf: TfCollector | None = None,
) -> None:
    """Decode one file's rows of the topics `ids` (topic id -> name) into `pieces`; a topic whose
    batch does not decode is dropped from `ok` (and `pieces`). every: `ids` are all the file's topics."""
    if not ids:
        return
    # the IN test costs ~20% of the fetch: left out when every topic is wanted (rows of no topic
    # are then fetched and ignored)
    clauses, args = ([], []) if every else ([f"topic_id IN ({','.join('?' * len(ids))})"], list(ids))
    if window is not None:
        clauses.append("timestamp BETWEEN ? AND ?")
        args += [window.start_ns, window.end_ns]
    where = f"WHERE {' AND '.join(clauses)}" if clauses else ""
    # Whole: rowid order is a plain table scan (ORDER BY timestamp walks the timestamp index with a row
    # lookup each: 2x slower); _merge sorts by time, stably, which gives the index's order. A window:
    # the index finds its rows, already in that order (ORDER BY id would sort them in a temp B-tree).
    order = "timestamp, id" if window is not None else "id"
    query = f"SELECT topic_id, timestamp, data FROM messages {where} ORDER BY {order}"
    cur = db.execute(query, args)
    while rows := list(islice(cur, BATCH)):
        tids, stamps, datas = zip(*rows, strict=True)
        tid = np.array(tids, dtype=np.int64)
        log_ns = np.array(stamps, dtype=np.int64)
        lens = np.fromiter(map(len, datas), dtype=np.int64, count=len(datas))
        offs = np.zeros_like(lens)
        np.cumsum(lens[:-1], out=offs[1:])
        buf = np.frombuffer(b"".join(datas), dtype=np.uint8)
        count(len(buf))  # sqlite reads the pages itself: the payload bytes fetched stand for them
        for cid, topic in ids.items():
            if tf is not None and topic in tf.topics:
                continue
            if topic not in ok:
                continue
            idx = np.flatnonzero(tid == cid)
            if len(idx) == 0:
                continue
            got = fastcdr.decode_batch(ok[topic], (buf, offs[idx], lens[idx]))
            if got is None:
                del ok[topic]
                pieces[topic] = []
                continue
            t = log_ns[idx]
            pieces[topic].append((t, got))
            k = int(np.argmin(t))  # the first of the earliest: where the stable sort puts it
            if topic not in first or int(t[k]) < first[topic][0]:
                first[topic] = (int(t[k]), bytes(datas[int(idx[k])]))
            if tf is not None:
                tf.want([fastcdr.header_frame_id(first[topic][1]) or ""], source=topic)
        for cid, topic in ids.items() if tf is not None else ():
            if topic in tf.topics:  # type: ignore[union-attr]
                idx = np.flatnonzero(tid == cid)
                # key: the log time; the caller's generic path sorts by it, stably, as here
                tf.add(topic, buf, offs[idx], lens[idx], log_ns[idx], log_ns[idx])  # type: ignore[union-attr]


def _merge(msgtype: str, parts: list[tuple[np.ndarray, dict[str, Any]]]) -> Decoded:
    log_ns = np.concatenate([p[0] for p in parts])
    merged = {k: np.concatenate([p[1][k] for p in parts]) for k in parts[0][1]}
    if not bool(np.all(log_ns[1:] >= log_ns[:-1])):
        order = np.argsort(log_ns, kind="stable")
        log_ns = log_ns[order]
        merged = {k: v[order] for k, v in merged.items()}
    header_ns = merged.pop("header_ns").astype(np.int64)
    return header_ns, log_ns, role_fields(msgtype, merged)


EDGE = 1000  # index entries looked at from each end of the bag for the topics' first and last times


def db3_stats(db: sqlite3.Connection) -> dict[str, tuple[int, int, int]]:
    """topic name -> (count, first, last timestamp) of a rosbag2 sqlite3 file, as one
    `count(*), min, max ... JOIN topics GROUP BY name` gives them (tested), in about half its time:
    counts by topic id, and the first and last times from the timestamp index's first and last EDGE
    entries; only topics absent there are scanned for their span."""
    names = dict(db.execute("SELECT id, name FROM topics"))
    q = "SELECT topic_id, count(*) FROM messages GROUP BY topic_id"
    counts = {tid: n for tid, n in db.execute(q) if tid in names}
    firsts, lasts = ({tid: t for tid, t in db.execute(
        f"SELECT topic_id, {agg}(timestamp) FROM (SELECT topic_id, timestamp FROM messages "
        f"ORDER BY timestamp {order} LIMIT ?) GROUP BY topic_id", (EDGE,))}
        for agg, order in (("min", "ASC"), ("max", "DESC")))  # fmt: skip
    rest = [tid for tid in counts if tid not in firsts or tid not in lasts]
    if rest:
        q = (f"SELECT topic_id, min(timestamp), max(timestamp) FROM messages "
             f"WHERE topic_id IN ({','.join('?' * len(rest))}) GROUP BY topic_id")  # fmt: skip
        for tid, t0, t1 in db.execute(q, rest):
            firsts[tid], lasts[tid] = t0, t1
    out: dict[str, tuple[int, int, int]] = {}
    for tid, n in counts.items():
        name, t0, t1 = names[tid], int(firsts[tid]), int(lasts[tid])
        m, s0, s1 = out.get(name, (0, t0, t1))
        out[name] = (m + int(n), min(s0, t0), max(s1, t1))
    return out


# --- salvage: a .db3 cut short --------------------------------------------------------------------

_SALVAGE_VFS = "vsfs-salvage"


class _PaddedFile(apsw.VFSFile):
    """A database file as long as its header says: sqlite refuses a file shorter than its declared
    page count, and reads past the end of this one come back as zeros (sqlite's short-read rule),
    so every page that is there stays readable. Opened read-only: nothing is written."""

    def __init__(self, vfs: str, name: Any, flags: list[int], size: int) -> None:
        super().__init__(vfs, name, flags)
        self.size = size

    def xFileSize(self) -> int:  # apsw's name
        return max(int(super().xFileSize()), self.size)


class _PaddedVfs(apsw.VFS):
    def __init__(self) -> None:
        super().__init__(_SALVAGE_VFS, "")

    def xOpen(self, name: Any, flags: list[int]) -> _PaddedFile:  # apsw's name
        path = name.filename() if isinstance(name, apsw.URIFilename) else name
        return _PaddedFile("", name, flags, declared_size(Path(path)))


_vfs: list[_PaddedVfs] = []  # registered once per process, kept alive here


def declared_size(path: Path) -> int:
    """The size a sqlite3 file's header declares (page size times page count); 0 if unreadable."""
    with path.open("rb") as f:
        head = f.read(100)
    if len(head) < 32:
        return 0
    page = int.from_bytes(head[16:18], "big")
    page = 65536 if page == 1 else page
    return page * int.from_bytes(head[28:32], "big")


def salvage_rows(
    path: Path,
) -> tuple[list[tuple[int, str, str, str]], dict[str, tuple[str, str]], list[tuple[int, int, bytes]], str]:
    """What sqlite can read of a rosbag2 sqlite3 file that may be cut short: its topics (id, name,
    type, serialization), message definitions (type -> encoding, text), the messages in rowid order
    up to the first page it cannot read, and why it stopped ("" if it read them all)."""
    if not _vfs:
        _vfs.append(_PaddedVfs())
    flags = apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI
    with closing(apsw.Connection(f"file:{path}?immutable=1", flags=flags, vfs=_SALVAGE_VFS)) as db:
        topics = list(db.execute("SELECT id, name, type, serialization_format FROM topics"))
        tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        defs: dict[str, tuple[str, str]] = {}
        if "message_definitions" in tables:
            q = "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
            for t, e, d in db.execute(q):
                defs.setdefault(t, (e, d))
        rows: list[tuple[int, int, bytes]] = []
        why = ""
        try:
            for tid, stamp, data in db.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
                rows.append((int(tid), int(stamp), bytes(data)))
        except apsw.Error as err:
            why = f"{type(err).__name__}: {err}"
    return topics, defs, rows, why
