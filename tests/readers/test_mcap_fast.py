"""The MCAP reader's numpy fast path gives exactly what the generic decoder gives, or hands over."""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import RawLog
from vsfs_cli.readers.fast import mcap_fast
from vsfs_cli.readers.mapping import plan_mapping
from vsfs_cli.readers.mcap_reader import McapLog

P = ChannelParams()


def read(path: Path, *, fast: bool) -> RawLog:
    with closing(McapLog(path, P, fast=fast)) as log:
        return log.read(plan_mapping(log.topics(), P, str(path)).require())


def assert_same(a: RawLog, b: RawLog, frame_id: bool = True) -> None:
    assert a.channels.keys() == b.channels.keys()
    for role in a.channels:
        x, y = a.channels[role], b.channels[role]
        assert (x.topic, x.msgtype) == (y.topic, y.msgtype)
        assert x.frame_id == y.frame_id or not frame_id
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

    def wrapped(*args, **kw):
        out = real(*args, **kw)
        seen.update(out)
        return out

    monkeypatch.setattr("vsfs_cli.readers.mcap_reader.read_fast", wrapped)
    return seen


def random_topics(ros, n: int, seed: int):
    """Random values, varying frame_id lengths, partly invalid orientations, a few zero stamps."""
    rng = np.random.default_rng(seed)
    T = ros.Topic
    stamps = ros.T0 + np.cumsum(rng.integers(900_000, 1_100_000, size=n))

    def hdr(msg, k):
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
    {
        "compression": CompressionType.ZSTD,
        "chunk_size": 4096,
        "index_types": IndexType.ALL & ~IndexType.MESSAGE,
    },
]


@pytest.mark.parametrize("options", OPTIONS, ids=["zstd", "lz4", "none", "no-message-index"])
@pytest.mark.parametrize("seed", [0, 1])
def test_fast_equals_generic(mcap_file, ros, monkeypatch, options, seed) -> None:
    path = mcap_file(random_topics(ros, 600, seed), metadata={"vsfs": {"mass": "30"}}, **options)
    seen = spy(monkeypatch)
    fast = read(path, fast=True)
    assert len(seen) == 4
    assert all(v is not None for v in seen.values())
    assert_same(fast, read(path, fast=False))


def test_imu_all_orientations_invalid(mcap_file, ros, monkeypatch) -> None:
    topics = ros.biped_topics(50)
    topics["/imu/data"] = ros.Topic(
        ros.IMU, [(t, ros.imu(t, (1, 2, 3), (1, 0, 0, 0), -1.0)) for t, _ in topics["/zmp"].messages]
    )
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
    assert seen["/left_foot/wrench"] is None
    assert seen["/imu/data"] is not None
    assert_same(fast, read(path, fast=False))


def test_same_name_other_layout_goes_generic(mcap_file, ros, tmp_path, monkeypatch) -> None:
    """A schema called geometry_msgs/msg/PointStamped with other fields is not trusted by its name."""
    assert not mcap_fast.standard_layout(
        "geometry_msgs/msg/PointStamped", "ros2msg", b"float64 y\nfloat64 x\n"
    )
    text = ros.write_mcap.__globals__["STORE"].generate_msgdef(ros.POINT, ros_version=2)[0]
    assert mcap_fast.standard_layout(ros.POINT, "ros2msg", text.encode())
    assert not mcap_fast.standard_layout(
        ros.POINT, "ros2msg", text.replace("float64 x", "float32 x").encode()
    )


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
            sid = w.register_schema(
                topic.msgtype, "ros2msg", store.generate_msgdef(topic.msgtype, ros_version=2)[0].encode()
            )
            ids[name] = [w.register_channel(name, "cdr", sid) for _ in range(2 if name == "/zmp" else 1)]
        for name, topic in topics.items():
            for i, (t, m) in enumerate(topic.messages):
                cid = ids[name][i % len(ids[name])]
                w.add_message(
                    cid, log_time=t, data=bytes(store.serialize_cdr(m, topic.msgtype)), publish_time=t
                )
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
    vec3 = T["geometry_msgs/msg/Vector3"]
    topics["/zmp"] = ros.Topic(vector, [
        (t, T[vector](header=m.header, vector=vec3(x=m.point.x, y=m.point.y, z=0.5)))
        for t, m in topics["/zmp"].messages
    ])  # fmt: skip
    path = mcap_file(topics)
    seen = spy(monkeypatch)
    fast = read(path, fast=True)
    assert set(seen) == set(topics)
    assert all(v is not None for v in seen.values())
    assert fast.channels["zmp"].msgtype == vector
    assert_same(fast, read(path, fast=False))
    np.testing.assert_array_equal(fast.channels["zmp"].fields["y"], [-0.002 * k for k in range(60)])


def test_fast_path_failure_is_an_input_error_not_a_silent_fallback(mcap_file, monkeypatch) -> None:
    """Only NotFastDecodable falls back to the generic decoder; any other failure names the file."""
    path = mcap_file()

    def broken(*_args, **_kw):
        raise ValueError("bad record length")

    monkeypatch.setattr("vsfs_cli.readers.fast.mcap_fast.fastcdr.decode_batch", broken)
    with pytest.raises(
        InputError, match=r"log\.mcap: cannot read MCAP chunks \(ValueError: bad record length\)"
    ):
        read(path, fast=True)

    def declines(*_args, **_kw):
        raise mcap_fast.NotFastDecodable("no layout")

    monkeypatch.setattr("vsfs_cli.readers.mcap_reader.read_fast", declines)
    assert_same(read(path, fast=True), read(path, fast=False))


def write_unsorted(path: Path, ros, messages, chunk_size: int) -> Path:
    """(channel name, topic, log_ns, message) in the order given (not log time order), one channel per
    distinct name, so a topic can have several channels."""
    from mcap.writer import Writer

    store = ros.write_mcap.__globals__["STORE"]
    types = {ros.IMU: "/imu/data", ros.WRENCH: "wrench", ros.POINT: "/zmp"}
    with path.open("wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start("ros2", "t")
        text = {m: store.generate_msgdef(m, ros_version=2)[0].encode() for m in types}
        sids = {m: w.register_schema(m, "ros2msg", text[m]) for m in types}
        ids: dict[str, int] = {}
        for name, topic, t, (msgtype, msg) in messages:
            if name not in ids:
                ids[name] = w.register_channel(topic, "cdr", sids[msgtype])
            data = bytes(store.serialize_cdr(msg, msgtype))
            w.add_message(ids[name], log_time=t, data=data, publish_time=t)
        w.finish()
    return path


def first_by_mcap(path: Path, topic: str) -> tuple[bytes, int]:
    """What McapLog fetched through mcap before the fast path kept it: the first message, in file order,
    at the topic's minimum log time."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        reader = make_reader(f)
        t0 = min(m.log_time for _, _, m in reader.iter_messages(topics=[topic]))
        it = reader.iter_messages(topics=[topic], starting_at=t0, ending_before=t0 + 1, log_time_order=False)
        _, _, msg = next(iter(it))
    return msg.data, t0


def frame_ided_topics(ros):
    """Several messages at each topic's minimum log time, with other frame_ids, in other chunks and
    channels, after later messages in the file: only the first of them in file order is the right one."""
    out = []
    for k in range(120):
        t = ros.T0 + (0 if k % 40 == 3 else 1_000_000 * (1 + k % 40))  # minimum at k = 3, 43, 83
        for name, topic, msgtype, make in (
            ("imu", "/imu/data", ros.IMU, lambda s: ros.imu(s, (1, 2, 3))),
            ("left", "/left_foot/wrench", ros.WRENCH, lambda s: ros.wrench(s, (1, 2, 300))),
            ("right", "/right_foot/wrench", ros.WRENCH, lambda s: ros.wrench(s, (3, 2, 100))),
            (f"zmp{k % 2}", "/zmp", ros.POINT, lambda s: ros.point(s, 0.1, 0.2)),  # two channels
        ):
            msg = make(t)
            msg.header.frame_id = f"{name}_{k}"
            out.append((name, topic, t, (msgtype, msg)))
    return out


@pytest.mark.parametrize("chunk_size", [300, 4096, 1 << 20])
def test_first_payload_is_the_message_mcap_gave(tmp_path, ros, monkeypatch, chunk_size) -> None:
    """The RawTopic of a fast-decoded topic (its one payload gives the frame_id) is exactly the one
    McapLog built from mcap's iter_messages at the topic's first log time."""
    path = write_unsorted(tmp_path / "f.mcap", ros, frame_ided_topics(ros), chunk_size)
    raws: dict = {}
    real = __import__("vsfs_cli.readers.mcap_reader", fromlist=["build_rawlog"]).build_rawlog

    def capture(path, mapping, got, *args, **kw):
        raws.update(got)
        return real(path, mapping, got, *args, **kw)

    monkeypatch.setattr("vsfs_cli.readers.mcap_reader.build_rawlog", capture)
    seen = spy(monkeypatch)
    fast = read(path, fast=True)
    assert len(seen) == 4
    assert all(v is not None for v in seen.values())
    for topic, raw in raws.items():
        data, t0 = first_by_mcap(path, topic)
        assert raw.payloads == [data], topic
        assert type(raw.payloads[0]) is bytes
        assert raw.log_ns.dtype == np.int64
        assert raw.log_ns.tolist() == [t0]
        assert (raw.topic, raw.message_encoding, raw.schema_encoding) == (topic, "cdr", "ros2msg")
    assert fast.channels["zmp"].frame_id == "zmp1_3"  # not zmp1_43 nor zmp1_83, not zmp0_*
    # Known and kept: in a file not in log time order the generic path takes the frame_id of the
    # first message in file order ("zmp0_0" here), the fast path that of the first at the minimum log time.
    generic = read(path, fast=False)
    assert generic.channels["zmp"].frame_id == "zmp0_0"
    assert_same(fast, generic, frame_id=False)


@pytest.mark.parametrize("counts", [None, {}, {1: 1, 2: 7, 3: 0, 4: 10**6}, {1: 2**63, 2: 10**15}])
def test_output_arrays_grow_when_the_summary_count_is_wrong(mcap_file, ros, counts) -> None:
    """Preallocated from the summary's message counts, but a wrong count changes nothing."""
    from mcap.reader import make_reader

    path = mcap_file(random_topics(ros, 300, 2), chunk_size=4096)
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    topics = sorted({c.topic for c in summary.channels.values()})
    args = (path, topics, summary.channels, summary.schemas)
    want = mcap_fast.read_fast(*args, summary.statistics.channel_message_counts)
    got = mcap_fast.read_fast(*args, counts)
    for topic in topics:
        (wh, wl, wf), wfirst = want[topic]
        (gh, gl, gf), gfirst = got[topic]
        assert len(wl) > 0
        np.testing.assert_array_equal(gh, wh)
        np.testing.assert_array_equal(gl, wl)
        assert gf.keys() == wf.keys()
        assert gfirst == wfirst
        for k in wf:
            np.testing.assert_array_equal(gf[k], wf[k])


def test_orientation_fields_rows_and_columns_agree() -> None:
    """The columns the fast paths hand over give what the (n, 4) rows of the generic path give:
    invalid samples (covariance -1, all-zero quaternion) NaN, NaN samples kept, the input untouched."""
    from vsfs_cli.readers.messages import orientation_fields

    rng = np.random.default_rng(5)
    quat = rng.normal(size=(50, 4))
    quat[3] = 0.0
    quat[7, 2] = np.nan
    cov0 = rng.normal(size=50)
    cov0[11] = -1.0
    before = quat.copy()
    rows = orientation_fields(quat, cov0)
    cols = orientation_fields([quat[:, i].copy() for i in range(4)], cov0)
    np.testing.assert_array_equal(quat, before)
    assert list(rows) == list(cols) == ["qw", "qx", "qy", "qz"]
    for k, i in zip(rows, range(4), strict=True):
        np.testing.assert_array_equal(rows[k], cols[k])
        expected = before[:, i].copy()
        expected[[3, 11]] = np.nan
        np.testing.assert_array_equal(rows[k], expected)
    assert orientation_fields(np.zeros((5, 4)), np.zeros(5)) == {}
    assert orientation_fields([np.ones(5)] * 4, np.full(5, -1.0)) == {}
