"""MCAP reader: round trip of every field, header vs log time, orientation rules, metadata, damage."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli import readers
from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers.mcap_reader import McapLog

P = ChannelParams()
N = 200


def test_round_trip_every_field(mcap_file, ros) -> None:
    raw = readers.read_log(mcap_file(), P)
    k = np.arange(N, dtype=np.float64)
    header = ros.T0 + np.arange(N, dtype=np.int64) * 1_000_000
    assert set(raw.channels) == {"imu", "left", "right", "zmp"}
    for ch in raw.channels.values():
        np.testing.assert_array_equal(ch.header_ns, header)  # exact int64 ns at an absolute epoch
        np.testing.assert_array_equal(ch.log_ns, header + 300_000)
        assert ch.header_ns.dtype == np.int64
        assert len(ch) == N
    imu, left, right, zmp = (raw.channels[r] for r in ("imu", "left", "right", "zmp"))
    assert imu.topic == "/imu/data"
    assert imu.msgtype == "sensor_msgs/msg/Imu"
    np.testing.assert_array_equal(imu.fields["ax"], k)
    np.testing.assert_array_equal(imu.fields["ay"], -k)
    np.testing.assert_array_equal(imu.fields["az"], 9.8 + k)
    np.testing.assert_array_equal(imu.fields["qw"], np.ones(N))
    for f in ("qx", "qy", "qz"):
        np.testing.assert_array_equal(imu.fields[f], np.zeros(N))
    np.testing.assert_array_equal(left.fields["fx"], k)
    np.testing.assert_array_equal(left.fields["fy"], 2 * k)
    np.testing.assert_array_equal(left.fields["fz"], np.full(N, 300.0))
    assert [left.fields[f][0] for f in ("tx", "ty", "tz")] == [1, 2, 3]
    assert [right.fields[f][-1] for f in ("fx", "fy", "fz", "tx", "ty", "tz")] == [-(N - 1), 0, 100, 4, 5, 6]
    np.testing.assert_allclose(zmp.fields["x"], 0.001 * k)
    np.testing.assert_allclose(zmp.fields["y"], -0.002 * k)
    assert set(zmp.fields) == {"x", "y"}
    assert raw.warnings == ()


def test_quaternion_fields_in_order(mcap_file, ros) -> None:
    q = (0.5, 0.5, -0.5, 0.5)  # w, x, y, z
    topics = ros.biped_topics(20)
    topics["/imu/data"] = ros.Topic(
        ros.IMU, [(ros.T0 + i, ros.imu(ros.T0 + i, (0, 0, 9.8), q)) for i in range(20)]
    )
    imu = readers.read_log(mcap_file(topics), P).channels["imu"]
    assert [imu.fields[f][3] for f in ("qw", "qx", "qy", "qz")] == list(q)


@pytest.mark.parametrize(
    ("quat", "cov0"),
    [((1, 0, 0, 0), -1.0), ((0, 0, 0, 0), 0.0)],
    ids=["covariance -1", "zero quaternion"],
)
def test_imu_without_orientation_has_no_quaternion_fields(mcap_file, ros, quat, cov0) -> None:
    topics = ros.biped_topics(20)
    stamps = [ros.T0 + i * 1_000_000 for i in range(20)]
    topics["/imu/data"] = ros.Topic(ros.IMU, [(s, ros.imu(s, (0, 0, 9.8), quat, cov0)) for s in stamps])
    imu = readers.read_log(mcap_file(topics), P).channels["imu"]
    assert set(imu.fields) == {"ax", "ay", "az", "wx", "wy", "wz"}  # the gyro is read all the same


def test_partly_invalid_orientation_is_nan_there(mcap_file, ros) -> None:
    topics = ros.biped_topics(20)
    stamps = [ros.T0 + i * 1_000_000 for i in range(20)]
    msgs = [
        (s, ros.imu(s, (0, 0, 9.8), (1, 0, 0, 0) if i >= 5 else (0, 0, 0, 0))) for i, s in enumerate(stamps)
    ]
    topics["/imu/data"] = ros.Topic(ros.IMU, msgs)
    qw = readers.read_log(mcap_file(topics), P).channels["imu"].fields["qw"]
    assert np.isnan(qw[:5]).all()
    assert (qw[5:] == 1).all()


def test_metadata_records(mcap_file) -> None:
    path = mcap_file(metadata={"vsfs": {"mass": "42.5", "com_height": "0.81"}, "robot": {"name": "bip"}})
    assert readers.read_log(path, P).metadata == {"mass": "42.5", "com_height": "0.81", "robot.name": "bip"}


def test_inventory_counts_and_exact_spans_across_chunks(mcap_file, ros) -> None:
    topics = ros.biped_topics(400)
    half = ros.Topic(ros.POINT, [(t, m) for t, m in topics["/zmp"].messages[::2]][10:])  # 500 Hz, starts late
    topics["/zmp"] = half
    path = mcap_file(topics, chunk_size=4096)  # many chunks
    infos = {t.topic: t for t in readers.inventory(path, P)}
    assert infos["/imu/data"].count == 400
    assert infos["/imu/data"].start_ns == ros.T0 + 300_000
    assert infos["/imu/data"].end_ns == ros.T0 + 399 * 1_000_000 + 300_000
    zmp = infos["/zmp"]
    assert zmp.count == 190
    assert zmp.start_ns == ros.T0 + 20_000_000 + 300_000
    assert zmp.rate_hz == pytest.approx(500.0)
    assert zmp.role == "zmp"
    assert zmp.reason.startswith("auto")


def test_spans_from_message_indexes_read_with_numpy_as_with_mcap(mcap_file, ros, monkeypatch) -> None:
    """The exact spans come from the first and last chunk's message index, read with numpy: the same
    TopicInfos as when the mcap package parses those records."""
    topics = ros.biped_topics(300)
    zmp = topics["/zmp"].messages
    topics["/zmp"] = ros.Topic(ros.POINT, [(t + 7 * (k % 3), m) for k, (t, m) in enumerate(zmp)])  # unsorted
    path = mcap_file(topics, chunk_size=3000)
    calls = []
    real = McapLog._index_log_times

    def spy(self, offset):
        got = real(self, offset)
        calls.append(got is not None)
        return got

    monkeypatch.setattr(McapLog, "_index_log_times", spy)
    fast = readers.inventory(path, P)
    assert len(calls) == 8
    assert all(calls)
    monkeypatch.setattr(McapLog, "_index_log_times", lambda self, offset: None)
    assert readers.inventory(path, P) == fast
    assert {t.topic: t.start_ns for t in fast}["/zmp"] == ros.T0 + 300_000


@pytest.mark.parametrize(
    "options", [{"use_chunking": False}, {"use_statistics": False}], ids=["unchunked", "no statistics"]
)
def test_files_without_a_usable_summary_are_scanned(mcap_file, ros, options) -> None:
    path = mcap_file(metadata={"vsfs": {"mass": "40"}}, **options)
    infos = {t.topic: t for t in readers.inventory(path, P)}
    assert infos["/zmp"].count == N
    assert infos["/zmp"].start_ns == ros.T0 + 300_000
    raw = readers.read_log(path, P)
    assert len(raw.channels["imu"]) == N
    assert raw.metadata == {"mass": "40"}


def test_truncated_file_keeps_what_was_read(mcap_file, ros) -> None:
    path = mcap_file(ros.biped_topics(2000), chunk_size=8192)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    raw = readers.read_log(path, P)
    n = len(raw.channels["imu"])
    assert 0 < n < 2000
    assert any("no summary section" in w and "readable part ends at byte" in w for w in raw.warnings)
    assert raw.salvage is not None
    assert raw.salvage.bytes_present == len(data) // 2


def test_only_mapped_topics_are_decoded(mcap_file, ros) -> None:
    topics = ros.biped_topics(20)
    topics["/left_hand/wrench"] = ros.Topic(ros.WRENCH, [(ros.T0, b"\x00\x01garbage")])
    raw = readers.read_log(mcap_file(topics), P)
    assert {c.topic for c in raw.channels.values()} == {
        "/imu/data",
        "/left_foot/wrench",
        "/right_foot/wrench",
        "/zmp",
    }


def test_damaged_payload_of_a_mapped_topic(mcap_file, ros) -> None:
    topics = ros.biped_topics(20)
    topics["/zmp"].messages[3] = (topics["/zmp"].messages[3][0], b"\x00\x01\x00\x00\x01")
    with pytest.raises(
        InputError, match=r"log.mcap: topic '/zmp' \(zmp\): a geometry_msgs/msg/PointStamped message cannot"
    ):
        readers.read_log(mcap_file(topics), P)


def test_missing_header_stamp_falls_back_to_log_time(mcap_file, ros) -> None:
    topics = ros.biped_topics(20)
    topics["/zmp"] = ros.Topic(ros.POINT, [(ros.T0 + i * 10**6, ros.point(0, i, 0)) for i in range(20)])
    raw = readers.read_log(mcap_file(topics), P)
    zmp = raw.channels["zmp"]
    np.testing.assert_array_equal(zmp.header_ns, zmp.log_ns)
    assert any("without header stamp" in w for w in raw.warnings)


def test_overrides_and_ambiguity_through_read_log(mcap_file, ros) -> None:
    topics = ros.biped_topics(20)
    topics["/imu/raw"] = ros.Topic(
        ros.IMU, [(t, ros.imu(t, (7, 7, 7))) for t, _ in topics["/imu/data"].messages]
    )
    path = mcap_file(topics)
    with pytest.raises(
        InputError, match=r"2 candidates for the IMU: /imu/data, /imu/raw; choose one with --imu"
    ):
        readers.read_log(path, P)
    raw = readers.read_log(path, ChannelParams(imu="/imu/raw"))
    assert raw.channels["imu"].fields["ax"][0] == 7
    inspection = readers.inspect(path, P)
    assert inspection.format == "mcap"
    assert len(inspection.problems) == 1
    assert "zmp" in inspection.roles


def test_unsupported_encoding(mcap_file, ros) -> None:
    topics = ros.biped_topics(20)
    topics["/zmp"].encoding = "protobuf"
    with pytest.raises(
        InputError, match=r"topic '/zmp' \(zmp\): message encoding 'protobuf' is not supported"
    ):
        readers.read_log(mcap_file(topics), P)
    topics["/zmp"].encoding = "json"  # with a ros2msg schema
    with pytest.raises(InputError, match=r"schema encoding 'ros2msg' does not go with json messages"):
        readers.read_log(mcap_file(topics), P)


def test_not_an_mcap(tmp_path) -> None:
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"hello world, not mcap at all")
    with pytest.raises(InputError, match=r"x.mcap: not an MCAP file") as err:
        readers.read_log(bad, P)
    assert err.value.__cause__ is not None
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(InputError, match=r"empty.mcap: not an MCAP file \(empty or too short\)"):
        readers.read_log(tmp_path / "empty.mcap", P)
    with pytest.raises(InputError, match="no such file"):
        readers.read_log(tmp_path / "missing.mcap", P)


def test_open_log_is_reusable(mcap_file) -> None:
    log = McapLog(mcap_file())
    try:
        assert len(log.topics()) == 4
        raw = log.read({"zmp": "/zmp"})
        assert set(raw.channels) == {"zmp"}
    finally:
        log.close()
