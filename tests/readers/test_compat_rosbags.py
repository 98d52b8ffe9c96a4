"""Contract test of readers/compat_rosbags.py: the rosbags internals it builds on are still there, with
the signatures it expects, and the readers built on them agree with rosbags' own."""

from __future__ import annotations

import inspect
from pathlib import Path

from rosbags.interfaces import Connection
from rosbags.rosbag1 import Reader as Rosbag1Reader
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.reader import DirectoryReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

from vsfs_cli.readers import compat_rosbags
from vsfs_cli.readers.fast.rosbag1_fast import IndexReader

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def test_rosbag2_private_hooks_are_there() -> None:
    assert callable(Sqlite3Reader._open)
    assert list(inspect.signature(Sqlite3Reader._open).parameters) == ["self"]
    assert Reader.STORAGE_PLUGINS["dir"] is DirectoryReader
    assert DirectoryReader.STORAGE_PLUGINS["sqlite3"] is Sqlite3Reader
    # QuickReader builds rosbags' Connection tuples positionally
    assert Connection._fields == ("id", "topic", "msgtype", "msgdef", "digest", "msgcount", "ext", "owner")


def test_rosbag1_private_hooks_are_there() -> None:
    params = list(inspect.signature(Rosbag1Reader.read_index_data).parameters)
    assert params == ["self", "pos", "indexes"]
    assert "bio" in inspect.getsource(Rosbag1Reader.open)
    # the read meter counts a bag's bytes by handing rosbags a path whose open("rb") counts
    # (readers/metering.opened_by_us): rosbags must open the bag through the path it is given
    assert "self.path.open('rb')" in inspect.getsource(Rosbag1Reader.open)


def test_quick_reader_connections_are_rosbags_own() -> None:
    bag = SAMPLES / "short_gait_ros2_sqlite3"
    with Reader(bag) as full, compat_rosbags.QuickReader(bag) as quick:
        strip = lambda c: (c.id, c.topic, c.msgtype, c.msgdef, c.digest, c.ext)  # noqa: E731
        assert [strip(c) for c in quick.connections] == [strip(c) for c in full.connections]


def test_indexing_reader_sees_every_index_record() -> None:
    bag = SAMPLES / "slow_gait_slips.bag"
    reader = IndexReader(bag)
    reader.open()
    try:
        with Rosbag1Reader(bag) as full:
            counts = {c.id: len(full.indexes[c.id]) for c in full.connections}
        seen = {}
        for rows in reader.index_rows.values():
            for cid, r in rows.items():
                seen[cid] = seen.get(cid, 0) + len(r)
        assert seen == counts
        assert compat_rosbags.stream(reader) is reader.bio
    finally:
        reader.close()
