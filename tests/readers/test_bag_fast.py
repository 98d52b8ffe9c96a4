"""The bag readers' numpy fast paths (ROS 1 chunk walk, ROS 2 sqlite queries + batch decode) against
the generic path (rosbags, message by message): bit-identical channels, the same slip CSV, and the
fast path really taken on the sample bags."""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import numpy as np
import pytest

from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers import open_log
from vsfs_cli.readers.mapping import plan_mapping
from vsfs_cli.writers import output_stem

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
BAGS = ["slow_gait_slips.bag", "short_gait_ros2_sqlite3"]


def _read(path: Path, fast: bool):
    with closing(open_log(path, ChannelParams())) as log:
        log.fast = fast  # type: ignore[attr-defined]
        mapping = plan_mapping(log.topics(), ChannelParams(), str(path)).require()
        return log.read(mapping)


def _assert_identical(a, b) -> None:
    assert a.channels.keys() == b.channels.keys()
    for role, x in a.channels.items():
        y = b.channels[role]
        assert (x.topic, x.msgtype, x.frame_id) == (y.topic, y.msgtype, y.frame_id), role
        np.testing.assert_array_equal(x.header_ns, y.header_ns)
        np.testing.assert_array_equal(x.log_ns, y.log_ns)
        assert x.fields.keys() == y.fields.keys(), role
        for k, v in x.fields.items():
            w = np.asarray(y.fields[k], dtype=np.float64)
            assert v.dtype == np.float64, (role, k)
            assert np.array_equal(v.view(np.uint64), w.view(np.uint64)), (role, k)
    assert a.warnings == b.warnings
    assert a.metadata == b.metadata


@pytest.mark.parametrize("name", [*BAGS, "short_gait_ros2_mcap"])
def test_fast_and_generic_decode_bit_identical(name: str) -> None:
    _assert_identical(_read(SAMPLES / name, fast=True), _read(SAMPLES / name, fast=False))


def _no_generic(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the per-message paths fail, so a test passes only if the fast path took every topic."""

    def boom(*_a, **_k):
        raise AssertionError("generic per-message decoding ran")

    monkeypatch.setattr("vsfs_cli.readers.cdr.decode_all", boom)
    monkeypatch.setattr("rosbags.rosbag1.Reader.messages", boom)
    monkeypatch.setattr("vsfs_cli.readers.rosbag2_reader._Base._collect", boom)


@pytest.mark.parametrize("name", [*BAGS, "short_gait_ros2_mcap"])
def test_fast_path_is_taken_on_the_sample_bags(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    _no_generic(monkeypatch)
    raw = _read(SAMPLES / name, fast=True)
    assert {"imu", "left", "right"} <= set(raw.channels)


@pytest.mark.parametrize("name", BAGS)
def test_declined_batches_fall_back_with_the_same_result(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    fast = _read(SAMPLES / name, fast=True)
    monkeypatch.setattr("vsfs_cli.readers.fast.fastcdr.decode_batch", lambda *_a, **_k: None)
    _assert_identical(_read(SAMPLES / name, fast=True), fast)


@pytest.mark.parametrize("name", BAGS)
def test_same_slip_csv_from_fast_and_generic(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    stem = output_stem(SAMPLES / name)
    opts = Options(out_dir=tmp_path / "fast", formats=("csv",))
    analyze_log(SAMPLES / name, opts)
    monkeypatch.setattr("vsfs_cli.readers.fast.fastcdr.decode_batch", lambda *_a, **_k: None)
    monkeypatch.setattr("vsfs_cli.readers.rosbag2_reader._Base.fast", False)
    analyze_log(SAMPLES / name, Options(out_dir=tmp_path / "generic", formats=("csv",)))
    fast_csv = (tmp_path / "fast" / f"{stem}.slip.csv").read_bytes()
    assert fast_csv == (tmp_path / "generic" / f"{stem}.slip.csv").read_bytes()
    assert len(fast_csv) > 1000


def test_ros1_index_reader_gives_rosbags_topics() -> None:
    from vsfs_cli.readers.rosbag1_reader import Rosbag1Log

    path = SAMPLES / "slow_gait_slips.bag"
    with closing(Rosbag1Log(path)) as fast, closing(Rosbag1Log(path, fast=False)) as generic:
        assert fast._index is not None
        assert fast.topics() == generic.topics()
