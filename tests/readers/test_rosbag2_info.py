"""`vsfs info` on ROS 2 bag directories reads no message: counts and spans from SQL or the MCAP index."""

from __future__ import annotations

from contextlib import closing

import pytest

from vsfs_cli import readers
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers.rosbag2_reader import Db3Log, Rosbag2Log
from vsfs_cli.sim.gait import GaitSpec

SPEC = GaitSpec(steps=1, stand_start=0.3, stand_end=0.3, imu_rate=200.0, ft_rate=200.0, zmp_rate=100.0,
                seed=5, publish_tf=True)  # fmt: skip
STORAGES = ["rosbag2-sqlite3", "rosbag2-mcap", "rosbag2-sqlite3-zstd", "rosbag2-mcap-zstd", "db3"]


@pytest.fixture(scope="module")
def walk(walk_logs):
    """This spec's walk, shared through the session (tests/conftest.py)."""
    return walk_logs(SPEC)


@pytest.mark.parametrize("fmt", STORAGES)
def test_info_figures_equal_a_full_read_without_reading_messages(walk, fmt, monkeypatch) -> None:
    path = walk.log(fmt)
    with closing(readers.open_log(path, ChannelParams())) as log:
        slow = sorted(log._topics_by_reading(), key=lambda t: t.topic)

    def no_messages(*_args, **_kw):
        raise AssertionError("topics() read the messages")

    monkeypatch.setattr(Rosbag2Log, "_iter", no_messages)
    monkeypatch.setattr(Db3Log, "_iter", no_messages)
    with closing(readers.open_log(path, ChannelParams())) as log:
        fast = sorted(log.topics(), key=lambda t: t.topic)
    assert fast == slow
    assert len(fast) == 6
    assert all(t.count > 0 and t.end_ns >= t.start_ns > 0 for t in fast)
    assert {t.topic: t.count for t in fast}["/imu/data"] == len(walk.sim.channels["imu"])
    inspected = readers.inspect(path, ChannelParams())  # what `vsfs info` shows
    assert not inspected.problems
    assert sorted((t.topic, t.count, t.start_ns, t.end_ns) for t in inspected.topics) == [
        (t.topic, t.count, t.start_ns, t.end_ns) for t in slow
    ]
