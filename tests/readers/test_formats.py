"""The same simulation written in every format gives the same analysis (issue 3)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vsfs_cli import readers
from vsfs_cli.align.grid import to_grid
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams, RobotParams
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

SPEC = GaitSpec(steps=2, stand_start=0.8, stand_end=0.5, imu_rate=500.0, ft_rate=500.0, zmp_rate=250.0,
                seed=7, slips=(InjectedSlip("right", 0.9, 0.2, 40.0),))  # fmt: skip
ROS_FORMATS = {
    "mcap": "log.mcap", "mcap-ros1": "log.ros1.mcap", "mcap-json": "log.json.mcap", "bag": "log.bag",
    "bag-bz2": "log.bz2.bag", "bag-plain": "log.plain.bag", "rosbag2-sqlite3": "bag_sqlite",
    "rosbag2-mcap": "bag_mcap", "db3": "log.db3",
}  # fmt: skip


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> dict[str, Path]:
    sim = simulate(SPEC)
    out = tmp_path_factory.mktemp("formats")
    return {fmt: write_simulation(sim, out / name, fmt)[0] for fmt, name in ROS_FORMATS.items()}


def _slip(path: Path) -> tuple[np.ndarray, np.ndarray]:
    raw = readers.read_log(path, ChannelParams())
    sig = to_grid(raw)
    a = analyze_signals(sig, RobotParams(SPEC.mass, SPEC.com_height), FilterParams(), DetectParams())
    e = a.estimate
    return e.stamp_ns, np.column_stack([e.slip_left, e.slip_right, e.com, e.zmp])


def test_every_ros_format_gives_the_same_slip(written) -> None:
    stamps, ref = _slip(written["mcap"])
    for fmt, path in written.items():
        s, v = _slip(path)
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
