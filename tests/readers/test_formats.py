"""The same simulation written in every format gives the same analysis (issue 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vsfs_cli import readers
from vsfs_cli.align.grid import to_grid
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams, RobotParams

ROS_FORMATS = ["mcap", "mcap-ros1", "mcap-json", "bag", "bag-bz2", "bag-plain", "rosbag2-sqlite3",
               "rosbag2-mcap", "db3"]  # fmt: skip


@pytest.fixture(scope="module")
def written(short_walk) -> dict[str, Path]:
    """The session's short walk (tests/conftest.py) in every ROS format."""
    return short_walk.logs(ROS_FORMATS)


@pytest.fixture(scope="module")
def robot(short_walk) -> RobotParams:
    return RobotParams(short_walk.spec.mass, short_walk.spec.com_height)


def _slip(path: Path, robot: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    raw = readers.read_log(path, ChannelParams())
    sig = to_grid(raw)
    a = analyze_signals(sig, robot, FilterParams(), DetectParams())
    e = a.estimate
    return e.stamp_ns, np.column_stack([e.slip_left, e.slip_right, e.com, e.zmp])


def test_every_ros_format_gives_the_same_slip(written, robot) -> None:
    stamps, ref = _slip(written["mcap"], robot)
    for fmt, path in written.items():
        s, v = _slip(path, robot)
        np.testing.assert_array_equal(s, stamps, err_msg=fmt)
        assert np.max(np.abs(v - ref)) <= 1e-6, fmt


def test_every_ros_format_lists_the_same_topics(written) -> None:
    ref = {(t.topic, t.msgtype, t.count, t.start_ns, t.end_ns, t.role)
           for t in readers.inventory(written["mcap"], ChannelParams())}  # fmt: skip
    assert len(ref) == 4
    for fmt, path in written.items():
        got = {(t.topic, t.msgtype, t.count, t.start_ns, t.end_ns, t.role)
               for t in readers.inventory(path, ChannelParams())}  # fmt: skip
        assert got == ref, fmt
        assert readers.inspect(path, ChannelParams()).format in ("mcap", "rosbag1", "rosbag2")
