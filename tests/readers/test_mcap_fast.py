"""The MCAP reader's numpy fast path gives exactly what the generic decoder gives, or hands over."""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType

from vsfs_cli.errors import InputError
from vsfs_cli.params import ChannelParams
from vsfs_cli.readers import mcap_fast
from vsfs_cli.readers.mapping import plan_mapping
from vsfs_cli.readers.mcap_reader import McapLog
from vsfs_cli.signals import RawLog

P = ChannelParams()


def read(path: Path, *, fast: bool) -> RawLog:
    with closing(McapLog(path, P, fast=fast)) as log:
        return log.read(plan_mapping(log.topics(), P, str(path)).require())


def assert_same(a: RawLog, b: RawLog) -> None:
    assert a.channels.keys() == b.channels.keys()
    for role in a.channels:
        x, y = a.channels[role], b.channels[role]
        assert (x.topic, x.msgtype) == (y.topic, y.msgtype)
        np.testing.assert_array_equal(x.header_ns, y.header_ns)
        np.testing.assert_array_equal(x.log_ns, y.log_ns)
        assert x.header_ns.dtype == y.header_ns.dtype == np.int64
        assert x.fields.keys() == y.fields.keys(), role
        for k in x.fields:
            np.testing.assert_array_equal(x.fields[k], y.fields[k])  # NaN == NaN here, bit for bit
            assert x.fields[k].dtype == y.fields[k].dtype
    assert a.metadata == b.metadata
    assert a.warnings == b.warnings


def spy(monkeypatch: pytest.MonkeyPatch) -> dict[str, object]:
    """Record what the fast path returned."""
    seen: dict[str, object] = {}
    real = mcap_fast.read_fast

    def wrapped(*args, **kw):  # noqa: ANN002, ANN003, ANN202
        out = real(*args, **kw)
        seen.update(out)
        return out

    monkeypatch.setattr("vsfs_cli.readers.mcap_reader.read_fast", wrapped)
    return seen


def random_topics(ros, n: int, seed: int):  # noqa: ANN001, ANN201
    """Random values, varying frame_id lengths, partly invalid orientations, a few zero stamps."""
    rng = np.random.default_rng(seed)
    T = ros.Topic
    stamps = ros.T0 + np.cumsum(rng.integers(900_000, 1_100_000, size=n))

    def hdr(msg, k):  # noqa: ANN001, ANN202
        msg.header.frame_id = "f" * int(rng.integers(0, 11))
        if k % 37 == 5:
            msg.header.stamp.sec, msg.header.stamp.nanosec = 0, 0
        return msg

    imu, left, right, zmp = [], [], [], []
    for k, s in enumerate(stamps.tolist()):
        quat = rng.normal(size=4) if k % 5 else (0.0, 0.0, 0.0, 0.0)
        cov0 = -1.0 if k % 7 == 3 else float(rng.normal())
        imu.append((s + 1000, hdr(ros.imu(s, rng.normal(size=3), quat, cov0), k)))
        left.append((s + 2000, hdr(ros.wrench(s, rng.normal(size=3) * 100, rng.normal(size=3)), k)))
        right.append((s + 3000, hdr(ros.wrench(s, rng.normal(size=3) * 100, rng.normal(size=3)), k)))
        if k % 2 == 0:
            zmp.append((s + 500, hdr(ros.point(s, *rng.normal(size=2)), k)))
    return {
        "/imu/data": T(ros.IMU, imu),
        "/left_foot/wrench": T(ros.WRENCH, left),
        "/right_foot/wrench": T(ros.WRENCH, right),
        "/zmp": T(ros.POINT, zmp),
    }


OPTIONS = [
    {"compression": CompressionType.ZSTD, "chunk_size": 4096},
    {"compression": CompressionType.LZ4, "chunk_size": 20_000},
    {"compression": CompressionType.NONE},
    {"compression": CompressionType.ZSTD, "chunk_size": 4096, "index_types": IndexType.ALL & ~IndexType.MESSAGE},
]


@pytest.mark.parametrize("options", OPTIONS, ids=["zstd", "lz4", "none", "no-message-index"])
@pytest.mark.parametrize("seed", [0, 1])
def test_fast_equals_generic(mcap_file, ros, monkeypatch, options, seed) -> None:
    path = mcap_file(random_topics(ros, 600, seed), metadata={"vsfs": {"mass": "30"}}, **options)
    seen = spy(monkeypatch)
    fast = read(path, fast=True)
    assert len(seen) == 4 and all(v is not None for v in seen.values())  # the fast path did the work
    assert_same(fast, read(path, fast=False))


def test_imu_all_orientations_invalid(mcap_file, ros, monkeypatch) -> None:
    topics = ros.biped_topics(50)
    topics["/imu/data"] = ros.Topic(ros.IMU, [(t, ros.imu(t, (1, 2, 3), (1, 0, 0, 0), -1.0)) for t, _ in topics["/zmp"].messages])
    path = mcap_file(topics)
    seen = spy(monkeypatch)
    fast = read(path, fast=True)
    assert seen["/imu/data"] is not None
    assert "qw" not in fast.channels["imu"].fields
    assert_same(fast, read(path, fast=False))


def test_big_endian_topic_goes_generic(mcap_file, ros, monkeypatch) -> None:
    topics = ros.biped_topics(40)
    msgs = topics["/left_foot/wrench"].messages
    topics["/left_foot/wrench"].messages = [
        (t, bytes(ros.write_mcap.__globals__["STORE"].serialize_cdr(m, ros.WRENCH, little_endian=(i != 7))))
        for i, (t, m) in enumerate(msgs)
    ]
    path = mcap_file(topics)
    seen = spy(monkeypatch)
    fast = read(path, fast=True)
    assert seen["/left_foot/wrench"] is None and seen["/imu/data"] is not None
    assert_same(fast, read(path, fast=False))


def test_same_name_other_layout_goes_generic(mcap_file, ros, tmp_path, monkeypatch) -> None:
    """A schema called geometry_msgs/msg/PointStamped with other fields is not trusted by its name."""
    assert not mcap_fast.standard_layout("geometry_msgs/msg/PointStamped", "ros2msg", b"float64 y\nfloat64 x\n")
    text = ros.write_mcap.__globals__["STORE"].generate_msgdef(ros.POINT, ros_version=2)[0]
    assert mcap_fast.standard_layout(ros.POINT, "ros2msg", text.encode())
    assert not mcap_fast.standard_layout(ros.POINT, "ros2msg", text.replace("float64 x", "float32 x").encode())


def test_damaged_payload_same_error(mcap_file, ros) -> None:
    topics = ros.biped_topics(20)
    topics["/zmp"].messages[3] = (topics["/zmp"].messages[3][0], b"\x00\x01\x00\x00\x01")
    path = mcap_file(topics)
    errors = []
    for fast in (True, False):
        with pytest.raises(InputError) as info:
            read(path, fast=fast)
        errors.append(str(info.value))
    assert errors[0] == errors[1]


def test_multiple_channels_one_topic(mcap_file, ros, tmp_path, monkeypatch) -> None:
    """Two channels with the same topic: merged channel by channel, as the generic path does."""
    from mcap.writer import Writer

    store = ros.write_mcap.__globals__["STORE"]
    path = tmp_path / "two.mcap"
    topics = ros.biped_topics(30)
    with path.open("wb") as f:
        w = Writer(f, chunk_size=2000)
        w.start("ros2", "t")
        ids = {}
        for name, topic in topics.items():
            sid = w.register_schema(topic.msgtype, "ros2msg", store.generate_msgdef(topic.msgtype, ros_version=2)[0].encode())
            ids[name] = [w.register_channel(name, "cdr", sid) for _ in range(2 if name == "/zmp" else 1)]
        for name, topic in topics.items():
            for i, (t, m) in enumerate(topic.messages):
                cid = ids[name][i % len(ids[name])]
                w.add_message(cid, log_time=t, data=bytes(store.serialize_cdr(m, topic.msgtype)), publish_time=t)
        w.finish()
    seen = spy(monkeypatch)
    fast = read(path, fast=True)
    assert seen["/zmp"] is not None
    assert_same(fast, read(path, fast=False))


def test_flat_layouts_are_ros2_humbles() -> None:
    from rosbags.typesys import Stores, get_typestore

    defs = get_typestore(Stores.ROS2_HUMBLE).fielddefs
    for msgtype, flat in mcap_fast.FLAT_LAYOUTS.items():
        assert mcap_fast.flatten(defs, msgtype) == flat


def test_vector3stamped_zmp_takes_the_fast_path(mcap_file, ros, monkeypatch) -> None:
    """A Vector3Stamped ZMP is a fixed layout too: decoded by numpy, same values as the generic path."""
    T = ros.write_mcap.__globals__["T"]
    vector = "geometry_msgs/msg/Vector3Stamped"
    topics = ros.biped_topics(60)
    topics["/zmp"] = ros.Topic(vector, [
        (t, T[vector](header=m.header, vector=T["geometry_msgs/msg/Vector3"](x=m.point.x, y=m.point.y, z=0.5)))
        for t, m in topics["/zmp"].messages
    ])  # fmt: skip
    path = mcap_file(topics)
    seen = spy(monkeypatch)
    fast = read(path, fast=True)
    assert set(seen) == set(topics) and all(v is not None for v in seen.values())
    assert fast.channels["zmp"].msgtype == vector
    assert_same(fast, read(path, fast=False))
    np.testing.assert_array_equal(fast.channels["zmp"].fields["y"], [-0.002 * k for k in range(60)])


def test_fast_path_failure_is_an_input_error_not_a_silent_fallback(mcap_file, monkeypatch) -> None:
    """Only NotFastDecodable falls back to the generic decoder; any other failure names the file."""
    path = mcap_file()

    def broken(*_args, **_kw):  # noqa: ANN002, ANN003, ANN202
        raise ValueError("bad record length")

    monkeypatch.setattr("vsfs_cli.readers.mcap_fast.fastcdr.decode_batch", broken)
    with pytest.raises(InputError, match=r"log\.mcap: cannot read MCAP chunks \(ValueError: bad record length\)"):
        read(path, fast=True)

    def declines(*_args, **_kw):  # noqa: ANN002, ANN003, ANN202
        raise mcap_fast.NotFastDecodable("no layout")

    monkeypatch.setattr("vsfs_cli.readers.mcap_reader.read_fast", declines)
    assert_same(read(path, fast=True), read(path, fast=False))
