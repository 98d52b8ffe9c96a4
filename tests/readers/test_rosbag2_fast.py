"""The ROS 2 sqlite3 fast paths (rosbag2_sqlite): the counting-free open gives rosbags' connections, and
the batched fetch + numpy decode gives the generic path's RawLog bit for bit, on bags rewritten from
the sample: uncompressed, file- and message-compressed, out of log-time order, with an empty topic,
with a topic that is not in the standard layout, split over several batches."""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, Writer
from test_bag_fast import _assert_identical, _no_generic, _read

from vsfs_cli.readers.compat_rosbags import QuickReader
from vsfs_cli.readers.fast import rosbag2_sqlite

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "short_gait_ros2_sqlite3"


def _rewrite(dst: Path, mode: str = "none", shuffle: bool = False, extra: bool = False) -> Path:
    """The sample bag rewritten (rows shuffled with equal-time ties if `shuffle`; plus an empty
    topic and a non-standard-layout topic if `extra`)."""
    with Reader(SAMPLE) as r:
        msgs = [(c.topic, t, d) for c, t, d in r.messages()]
        conns_in = list(r.connections)
    if shuffle:
        rng = np.random.default_rng(7)
        msgs = [msgs[i] for i in rng.permutation(len(msgs))]
        msgs = [(topic, t - t % 5_000_000, d) for topic, t, d in msgs]  # many equal log times
    w = Writer(dst, version=8)
    if mode != "none":
        w.set_compression(getattr(CompressionMode, mode.upper()), CompressionFormat.ZSTD)
    with w:
        conns = {c.topic: w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest)
                 for c in conns_in}  # fmt: skip
        if extra:
            imu = next(c for c in conns_in if c.topic == "/imu/data")
            w.add_connection("/imu/unused", imu.msgtype, msgdef=imu.msgdef.data, rihs01=imu.digest)
        for topic, t, d in msgs:
            w.write(conns[topic], t, d)
    return dst


@pytest.mark.parametrize("mode", ["none", "file", "message", "odd definitions"])
def test_quick_open_gives_rosbags_connections(tmp_path: Path, mode: str) -> None:
    bag = _rewrite(tmp_path / "bag", "none" if mode == "odd definitions" else mode, extra=True)
    if mode == "odd definitions":  # of a type no topic has; a second one of a type that has one
        import sqlite3

        with closing(sqlite3.connect(bag / "bag.db3")) as db:
            q = ("INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition, "
                 "type_description_hash) VALUES (?, ?, ?, '')")  # fmt: skip
            db.execute(q, ("x_msgs/msg/Unused", "bogus", "int32 a"))
            db.execute(q, ("sensor_msgs/msg/Imu", "ros2msg", "int32 not_this_one"))
            db.commit()
    with Reader(bag) as full, QuickReader(bag) as quick:
        assert len(quick.connections) == len(full.connections) == 5
        for a, b in zip(quick.connections, full.connections, strict=True):
            key = (a.id, a.topic, a.msgtype, a.msgdef, a.digest, a.ext)
            assert key == (b.id, b.topic, b.msgtype, b.msgdef, b.digest, b.ext)
        for sa, sb in zip(quick.storage.storages, full.storage.storages, strict=True):
            key = [(c.id, c.topic, c.msgtype, c.msgdef, c.digest, c.ext) for c in sa.connections]
            assert key == [(c.id, c.topic, c.msgtype, c.msgdef, c.digest, c.ext) for c in sb.connections]
            assert sa.schema == sb.schema


@pytest.mark.parametrize(
    ("mode", "shuffle"), [("none", False), ("file", True), ("message", False), ("none", True)]
)
def test_fast_and_generic_identical(tmp_path: Path, mode: str, shuffle: bool) -> None:
    bag = _rewrite(tmp_path / "bag", mode, shuffle=shuffle, extra=True)
    _assert_identical(_read(bag, fast=True), _read(bag, fast=False))
    _assert_identical(_read(bag / "bag.db3", fast=True) if mode == "none" else _read(bag, True),
                      _read(bag, fast=False))  # fmt: skip


@pytest.mark.parametrize("mode", ["none", "file"])
def test_fast_path_takes_every_topic(tmp_path: Path, mode: str, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = _rewrite(tmp_path / "bag", mode, shuffle=True)
    _no_generic(monkeypatch)
    monkeypatch.setattr("vsfs_cli.readers.rosbag2_reader._Base._fetch_sql", lambda *_a: ({}, {}))
    assert {"imu", "left", "right", "zmp"} <= set(_read(bag, fast=True).channels)


def test_many_batches_and_a_batch_that_declines(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = _rewrite(tmp_path / "bag", shuffle=True)
    generic = _read(bag, fast=False)
    monkeypatch.setattr(rosbag2_sqlite, "BATCH", 97)
    _assert_identical(_read(bag, fast=True), generic)
    real = rosbag2_sqlite.fastcdr.decode_batch
    calls: list[str] = []

    def third_wrench_batch_declines(msgtype: str, batch: object) -> object:
        calls.append(msgtype)
        return None if calls.count(msgtype) == 3 and "Wrench" in msgtype else real(msgtype, batch)

    monkeypatch.setattr(rosbag2_sqlite.fastcdr, "decode_batch", third_wrench_batch_declines)
    got = rosbag2_sqlite.read_fast([bag / "bag.db3"], _topics(bag))
    assert [got[t] is None for t in ("/left_foot/wrench", "/right_foot/wrench")].count(True) == 1
    assert got["/imu/data"] is not None
    assert got["/zmp"] is not None
    _assert_identical(_read(bag, fast=True), generic)


def test_non_standard_definition_is_declined(tmp_path: Path) -> None:
    bag = _rewrite(tmp_path / "bag")
    topics = _topics(bag)
    msgtype, enc, text = topics["/zmp"]
    topics["/zmp"] = (msgtype, enc, text.replace("Point point", "Point point\nfloat64 extra", 1))
    got = rosbag2_sqlite.read_fast([bag / "bag.db3"], topics)
    assert got["/zmp"] is None
    assert got["/imu/data"] is not None


def _topics(bag: Path) -> dict[str, tuple[str, str, str]]:
    with QuickReader(bag) as r:
        return {c.topic: (c.msgtype, "ros2msg", c.msgdef.data) for c in r.connections}


_PLAIN_STATS = (
    "SELECT t.name, count(*), min(m.timestamp), max(m.timestamp) "
    "FROM messages AS m JOIN topics AS t ON t.id = m.topic_id GROUP BY t.name"
)


@pytest.mark.parametrize("edge", [1, 3, 1000])
def test_db3_stats_are_the_plain_group_by(tmp_path: Path, edge: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """Topics only in the middle (absent from the index's ends), two topic ids of one name, messages
    of no topic, a topic without messages, times out of rowid order."""
    import sqlite3

    monkeypatch.setattr(rosbag2_sqlite, "EDGE", edge)
    db = sqlite3.connect(tmp_path / "x.db3")
    db.executescript(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL);"
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
        " timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
        "CREATE INDEX timestamp_idx ON messages (timestamp ASC);"
    )
    topics = [(1, "/a"), (2, "/b"), (3, "/a"), (4, "/empty"), (5, "/mid")]
    db.executemany("INSERT INTO topics VALUES (?, ?)", topics)
    rng = np.random.default_rng(5)
    rows = [(int(rng.choice([1, 2, 3, 9])), int(t)) for t in rng.integers(0, 10**6, 300)]
    rows += [(5, int(t)) for t in rng.integers(4 * 10**5, 6 * 10**5, 4)]
    rng.shuffle(rows)
    db.executemany("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, x'00')", rows)
    db.commit()
    want = {name: (n, t0, t1) for name, n, t0, t1 in db.execute(_PLAIN_STATS)}
    assert rosbag2_sqlite.db3_stats(db) == want
    assert set(want) == {"/a", "/b", "/mid"}
    bag = _rewrite(tmp_path / "bag", shuffle=True, extra=True)
    with sqlite3.connect(bag / "bag.db3") as db2:
        assert rosbag2_sqlite.db3_stats(db2) == {n: (c, a, b) for n, c, a, b in db2.execute(_PLAIN_STATS)}


def test_rows_of_no_topic_are_ignored(tmp_path: Path) -> None:
    """Every topic wanted: the fetch has no WHERE, so rows of an unknown topic id come along."""
    import sqlite3

    bag = _rewrite(tmp_path / "bag")
    with sqlite3.connect(bag / "bag.db3") as db:
        row = db.execute("SELECT timestamp, data FROM messages WHERE topic_id = 1 LIMIT 1").fetchone()
        db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (77, ?, ?)", (row[0] - 1, row[1]))
    fast = _read(bag / "bag.db3", fast=True)
    _assert_identical(fast, _read(bag / "bag.db3", fast=False))
    assert set(fast.channels) == {"imu", "left", "right", "zmp"}


def test_two_storage_files(tmp_path: Path) -> None:
    """A bag split over two .db3 files (rows alternating, shuffled times with ties across files): the
    fast path orders by time, then file, then rowid, as rosbags' per-file time order then ours."""
    import sqlite3

    bag = _rewrite(tmp_path / "bag", shuffle=True)
    one, two = bag / "bag.db3", bag / "bag_1.db3"
    two.write_bytes(one.read_bytes())
    for path, keep in ((one, 0), (two, 1)):
        with closing(sqlite3.connect(path)) as db:
            db.execute("DELETE FROM messages WHERE id % 2 != ?", (keep,))
            db.commit()
    meta = (bag / "metadata.yaml").read_text()
    listed = "relative_file_paths:\n  - bag.db3\n"
    assert listed in meta
    (bag / "metadata.yaml").write_text(meta.replace(listed, listed + "  - bag_1.db3\n"))
    with QuickReader(bag) as r:
        assert len(r.storage.storages) == 2
    fast = _read(bag, fast=True)
    _assert_identical(fast, _read(bag, fast=False))
    assert len(fast.channels["imu"].log_ns) == 640  # the sample: 3.2 s of IMU at 200 Hz
