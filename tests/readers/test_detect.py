"""Format detection and the reader registry."""

from __future__ import annotations

import pytest

from vsfs_cli import readers
from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers import READERS, detect_format


@pytest.mark.parametrize(
    ("name", "head", "fmt"),
    [
        ("a.mcap", b"", "mcap"),
        ("a.MCAP", b"", "mcap"),
        ("a.csv", b"", "csv"),
        ("a.csv.gz", b"", "csv"),
        ("a.bag", b"", "rosbag1"),
        ("a.db3", b"", "rosbag2"),
        ("noext", b"\x89MCAP0\r\n\x01", "mcap"),
        ("noext", b"#ROSBAG V2.0\n", "rosbag1"),
        ("noext", b"time_s,imu_ax\n0,1\n", "csv"),
    ],
)
def test_detect_by_suffix_or_contents(tmp_path, name, head, fmt) -> None:
    path = tmp_path / name
    path.write_bytes(head)
    assert detect_format(path) == fmt


def test_bag_directory(tmp_path) -> None:
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    assert detect_format(tmp_path) == "rosbag2"
    with pytest.raises(InputError, match=r"not a readable ROS 2 bag .*; check metadata.yaml"):
        readers.read_log(tmp_path, ChannelParams())


def test_damaged_bags(tmp_path) -> None:
    (tmp_path / "x.bag").write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 40)
    with pytest.raises(InputError, match=r"x.bag: not a readable ROS 1 bag"):
        readers.read_log(tmp_path / "x.bag", ChannelParams())
    (tmp_path / "y.db3").write_bytes(b"SQLite format 3\x00" + b"\x00" * 40)
    with pytest.raises(InputError, match=r"y.db3: not a rosbag2 sqlite3 file"):
        readers.read_log(tmp_path / "y.db3", ChannelParams())


def test_unknown_and_missing(tmp_path) -> None:
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(InputError, match=r"x.txt: unknown log format; give a .mcap, .bag, .csv"):
        detect_format(tmp_path / "x.txt")
    with pytest.raises(InputError, match="no such file or directory"):
        detect_format(tmp_path / "nope.mcap")
    (tmp_path / "d").mkdir()
    with pytest.raises(InputError, match=r"without metadata\.yaml"):
        detect_format(tmp_path / "d")


def test_registry_is_a_plain_dict() -> None:
    assert set(READERS) == {"mcap", "csv", "rosbag1", "rosbag2"}
