"""The numpy fast path gives exactly what rosbags' generic decoders give, or declines (None)."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from vsfs_cli.readers.fast.fastcdr import decode_batch, field_names, header_frame_id

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
TYPES = [
    "sensor_msgs/msg/Imu",
    "geometry_msgs/msg/WrenchStamped",
    "geometry_msgs/msg/PointStamped",
    "geometry_msgs/msg/Vector3Stamped",
]


def make_msg(ts, msgtype: str, rng: np.random.Generator, frame_id: str):
    t = ts.types
    sec = int(rng.integers(0, 2**31 - 1))
    nsec = int(rng.integers(0, 1_000_000_000))
    stamp = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
    if ts is ROS1:
        header = t["std_msgs/msg/Header"](seq=int(rng.integers(0, 2**32)), stamp=stamp, frame_id=frame_id)
    else:
        header = t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)
    v3 = t["geometry_msgs/msg/Vector3"]

    def vec():
        return v3(*rng.normal(size=3))

    if msgtype.endswith("Imu"):
        return t[msgtype](
            header=header,
            orientation=t["geometry_msgs/msg/Quaternion"](*rng.normal(size=4)),
            orientation_covariance=rng.normal(size=9),
            angular_velocity=vec(),
            angular_velocity_covariance=rng.normal(size=9),
            linear_acceleration=vec(),
            linear_acceleration_covariance=rng.normal(size=9),
        )
    if msgtype.endswith("WrenchStamped"):
        return t[msgtype](header=header, wrench=t["geometry_msgs/msg/Wrench"](force=vec(), torque=vec()))
    if msgtype.endswith("PointStamped"):
        return t[msgtype](header=header, point=t["geometry_msgs/msg/Point"](*rng.normal(size=3)))
    return t[msgtype](header=header, vector=vec())


def expected(msg, msgtype: str) -> dict[str, float]:
    stamp = msg.header.stamp
    out = {"header_ns": stamp.sec * 1_000_000_000 + stamp.nanosec}
    if msgtype.endswith("Imu"):
        a, q = msg.linear_acceleration, msg.orientation
        out |= {"ax": a.x, "ay": a.y, "az": a.z, "qw": q.w, "qx": q.x, "qy": q.y, "qz": q.z}
        out["orientation_cov0"] = msg.orientation_covariance[0]
    elif msgtype.endswith("WrenchStamped"):
        f, tq = msg.wrench.force, msg.wrench.torque
        out |= {"fx": f.x, "fy": f.y, "fz": f.z, "tx": tq.x, "ty": tq.y, "tz": tq.z}
    else:
        p = msg.point if msgtype.endswith("PointStamped") else msg.vector
        out |= {"x": p.x, "y": p.y, "z": p.z}
    return out


def frame_ids(rng: np.random.Generator, n: int) -> list[str]:
    return ["f" * int(k) for k in rng.integers(0, 13, size=n)]


def check(decoded, msgs, msgtype: str) -> None:
    assert decoded is not None
    assert set(decoded) == {"header_ns", *field_names(msgtype)}
    for i, m in enumerate(msgs):
        exp = expected(m, msgtype)
        for k, v in exp.items():
            assert decoded[k][i] == v, (k, i)  # bit-exact
    assert decoded["header_ns"].dtype == np.int64


@pytest.mark.parametrize("msgtype", TYPES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cdr_matches_rosbags(msgtype: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    msgs = [make_msg(ROS2, msgtype, rng, fid) for fid in frame_ids(rng, 200)]
    raw = [bytes(ROS2.serialize_cdr(m, msgtype)) for m in msgs]
    back = [ROS2.deserialize_cdr(r, msgtype) for r in raw]
    check(decode_batch(msgtype, raw), back, msgtype)


@pytest.mark.parametrize("msgtype", TYPES)
def test_ros1_matches_rosbags(msgtype: str) -> None:
    rng = np.random.default_rng(7)
    msgs = [make_msg(ROS1, msgtype, rng, fid) for fid in frame_ids(rng, 200)]
    raw = [bytes(ROS1.serialize_ros1(m, msgtype)) for m in msgs]
    back = [ROS1.deserialize_ros1(r, msgtype) for r in raw]
    check(decode_batch(msgtype, raw, encoding="ros1"), back, msgtype)
    # The ROS 1 spelling of the type name is accepted too.
    check(decode_batch(msgtype.replace("/msg/", "/"), raw, encoding="ros1"), back, msgtype)


def test_buffer_offsets_form_with_interleaved_messages() -> None:
    """(buffer, offsets, lengths) with other bytes between the messages, as inside an MCAP chunk."""
    rng = np.random.default_rng(3)
    msgtype = "sensor_msgs/msg/Imu"
    msgs = [make_msg(ROS2, msgtype, rng, fid) for fid in frame_ids(rng, 50)]
    raw = [bytes(ROS2.serialize_cdr(m, msgtype)) for m in msgs]
    parts, offsets = [], []
    pos = 0
    for r in raw:
        junk = bytes(rng.integers(0, 256, size=int(rng.integers(0, 40)), dtype=np.uint8))
        parts += [junk, r]
        offsets.append(pos + len(junk))
        pos += len(junk) + len(r)
    buf = b"".join(parts)
    out = decode_batch(msgtype, (buf, np.array(offsets), np.array([len(r) for r in raw])))
    check(out, [ROS2.deserialize_cdr(r, msgtype) for r in raw], msgtype)


def test_evenly_spaced_zero_copy_path() -> None:
    rng = np.random.default_rng(4)
    msgtype = "geometry_msgs/msg/WrenchStamped"
    msgs = [make_msg(ROS2, msgtype, rng, "left_foot") for _ in range(30)]
    raw = [bytes(ROS2.serialize_cdr(m, msgtype)) for m in msgs]
    stride = len(raw[0]) + 13
    buf = b"".join(r + b"\x00" * 13 for r in raw)
    offs = np.arange(30) * stride
    out = decode_batch(msgtype, (buf, offs, np.full(30, len(raw[0]))))
    check(out, msgs, msgtype)


def test_big_endian_declines() -> None:
    rng = np.random.default_rng(5)
    msgtype = "geometry_msgs/msg/PointStamped"
    msg = make_msg(ROS2, msgtype, rng, "map")
    be = bytes(ROS2.serialize_cdr(msg, msgtype, little_endian=False))
    assert be[1] == 0
    assert decode_batch(msgtype, [be]) is None
    le = bytes(ROS2.serialize_cdr(msg, msgtype))
    assert (
        decode_batch(msgtype, [le, be]) is None
    )  # one odd message sends the whole batch to the generic path


@pytest.mark.parametrize("cut", [1, 5, 8, 17, 30])
def test_truncated_declines(cut: int) -> None:
    rng = np.random.default_rng(6)
    msgtype = "sensor_msgs/msg/Imu"
    raw = bytes(ROS2.serialize_cdr(make_msg(ROS2, msgtype, rng, "imu"), msgtype))
    assert decode_batch(msgtype, [raw, raw[:-cut]]) is None
    assert decode_batch(msgtype, [raw[:cut]]) is None
    assert decode_batch(msgtype, [raw[:cut]], encoding="ros1") is None


def test_bad_offsets_and_unknown_types_decline() -> None:
    assert decode_batch("std_msgs/msg/String", [b"\x00\x01\x00\x00"]) is None
    assert decode_batch("sensor_msgs/msg/Imu", (b"abc", np.array([2]), np.array([50]))) is None
    # A huge frame_id length field must not allocate or raise.
    bogus = b"\x00\x01\x00\x00" + b"\x00" * 8 + b"\xff\xff\xff\xff" + b"\x00" * 300
    assert decode_batch("sensor_msgs/msg/Imu", [bogus]) is None


def test_empty_batch() -> None:
    out = decode_batch("geometry_msgs/msg/PointStamped", [])
    assert out is not None
    assert all(len(v) == 0 for v in out.values())


@pytest.mark.parametrize("msgtype", TYPES)
def test_out_arrays_are_written_in_place(msgtype: str) -> None:
    """out=: the same values, written into the given slices (here the middle of bigger arrays);
    a declined batch leaves them untouched."""
    rng = np.random.default_rng(8)
    msgs = [make_msg(ROS2, msgtype, rng, fid) for fid in frame_ids(rng, 40)]
    raw = [bytes(ROS2.serialize_cdr(m, msgtype)) for m in msgs]
    names = ("header_ns", *field_names(msgtype))
    big = {k: np.full(60, 7, np.int64 if k == "header_ns" else np.float64) for k in names}
    got = decode_batch(msgtype, raw, out={k: a[10:50] for k, a in big.items()})
    check(got, msgs, msgtype)
    for k, a in big.items():
        np.testing.assert_array_equal(a[10:50], decode_batch(msgtype, raw)[k])
        assert (a[:10] == 7).all()
        assert (a[50:] == 7).all()
        assert np.shares_memory(got[k], a)
    before = {k: a.copy() for k, a in big.items()}
    be = bytes(ROS2.serialize_cdr(msgs[0], msgtype, little_endian=False))
    assert decode_batch(msgtype, [*raw[:39], be], out={k: a[10:50] for k, a in big.items()}) is None
    for k in names:
        np.testing.assert_array_equal(big[k], before[k])
    with pytest.raises(ValueError, match="shape"):
        decode_batch(msgtype, raw, out={k: a[:39] for k, a in big.items()})


@pytest.mark.parametrize("msgtype", TYPES)
@pytest.mark.parametrize("frame", ["", "imu", "base_link/ä", "x" * 37])
def test_header_frame_id_is_the_decoders(msgtype: str, frame: str) -> None:
    """The frame_id read at its fixed place equals rosbags' decoded header.frame_id, CDR and ROS 1."""
    rng = np.random.default_rng(3)
    for ts, encoding, serialize, deserialize in (
        (ROS2, "cdr", ROS2.serialize_cdr, ROS2.deserialize_cdr),
        (ROS1, "ros1", ROS1.serialize_ros1, ROS1.deserialize_ros1),
    ):
        raw = bytes(serialize(make_msg(ts, msgtype, rng, frame), msgtype))
        assert header_frame_id(raw, encoding) == deserialize(raw, msgtype).header.frame_id == frame


def test_header_frame_id_declines_what_it_cannot_read() -> None:
    msgtype = "geometry_msgs/msg/PointStamped"
    msg = make_msg(ROS2, msgtype, np.random.default_rng(4), "zmp")
    le = bytes(ROS2.serialize_cdr(msg, msgtype))
    assert header_frame_id(bytes(ROS2.serialize_cdr(msg, msgtype, little_endian=False))) is None
    assert header_frame_id(le[:18]) is None  # the string leaves the payload
    assert header_frame_id(le[:19] + b"x" + le[20:]) is None  # no NUL where the length says
    assert header_frame_id(le, "json") is None  # type: ignore[arg-type]
    bad = bytearray(le)
    bad[16] = 0xFF  # not UTF-8
    assert header_frame_id(bytes(bad)) is None
