"""readers/joint_states.py: the strided decode of repeated JointState layouts gives exactly what rosbags'
generic decoder gives, message by message, and declines what it cannot read to it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from vsfs_cli.readers.joint_states import decode, parse

STORES = {"cdr": get_typestore(Stores.ROS2_HUMBLE), "ros1": get_typestore(Stores.ROS1_NOETIC)}
TYPE = "sensor_msgs/msg/JointState"


def _message(enc: str, stamp_ns: int, names: list[str], pos: list[float], with_rest: bool = True) -> Any:
    store = STORES[enc]
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    extra = {"seq": 7} if enc == "ros1" else {}
    header = t["std_msgs/msg/Header"](**extra, stamp=stamp, frame_id="")
    arr = np.array(pos, dtype=np.float64)
    rest = np.arange(len(pos), dtype=np.float64) if with_rest else np.empty(0)
    return t[TYPE](header=header, name=names, position=arr, velocity=rest, effort=rest)


def _payload(enc: str, msg: Any, big: bool = False) -> bytes:
    store = STORES[enc]
    if enc == "ros1":
        return bytes(store.serialize_ros1(msg, TYPE))
    return bytes(store.serialize_cdr(msg, TYPE, little_endian=not big))


def _generic(enc: str) -> Any:
    store = STORES[enc]
    if enc == "ros1":
        return lambda data: store.deserialize_ros1(data, TYPE)
    return lambda data: store.deserialize_cdr(data, TYPE)


def _reference(
    enc: str, payloads: list[bytes], log_ns: np.ndarray
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The generic decoder, message by message: joint columns in order of first appearance."""
    msgs = [_generic(enc)(p) for p in payloads]
    names: dict[str, int] = {}
    for m in msgs:
        for n in m.name:
            names.setdefault(n, len(names))
    pos = np.full((len(msgs), len(names)), np.nan)
    stamp = np.zeros(len(msgs), dtype=np.int64)
    for i, m in enumerate(msgs):
        s = m.header.stamp
        stamp[i] = int(s.sec) * 10**9 + int(getattr(s, "nanosec", getattr(s, "nsec", 0)))
        for n, v in zip(m.name, m.position, strict=False):
            pos[i, names[n]] = v
    return list(names), np.where(stamp == 0, log_ns, stamp), pos


@pytest.mark.parametrize("enc", ["cdr", "ros1"])
def test_the_fast_decode_is_the_generic_one(enc: str) -> None:
    rng = np.random.default_rng(5)
    legs = ["l_hip_yaw", "l_knee", "r_hip_yaw", "r_knee"]
    payloads = []
    for i in range(300):
        if i % 50 == 7:  # another publisher's layout: other joints, in another order
            msg = _message(enc, 10**18 + i * 10**6, ["r_knee", "neck"], list(rng.normal(size=2)))
        elif i % 97 == 3:  # no positions at all
            msg = _message(enc, 10**18 + i * 10**6, legs, [], with_rest=False)
        elif i == 11:  # an unset stamp: the log time stands in
            msg = _message(enc, 0, legs, list(rng.normal(size=4)))
        else:
            msg = _message(enc, 10**18 + i * 10**6, legs, list(rng.normal(size=4)))
        payloads.append(_payload(enc, msg))
    log_ns = 10**18 + np.arange(300, dtype=np.int64) * 10**6 + 123
    assert parse(payloads[0], enc) is not None  # the strided path reads the robot's layout
    got = decode(payloads, log_ns, enc, _generic(enc), "/joint_states")
    names, stamp, pos = _reference(enc, payloads, log_ns)
    assert list(got.names) == names
    np.testing.assert_array_equal(got.stamp_ns, stamp)
    np.testing.assert_array_equal(got.position, pos)  # NaN where a message has no such joint
    assert got.stamp_ns[11] == log_ns[11]


def test_big_endian_and_cut_messages_go_the_generic_way() -> None:
    msg = _message("cdr", 10**18, ["a", "b"], [0.5, -1.5])
    big = _payload("cdr", msg, big=True)
    assert parse(big, "cdr") is not None  # big-endian layouts are read too (the flag says so)
    little = _payload("cdr", msg)
    assert parse(little[:-3], "cdr") is None
    got = decode([little, big], np.array([1, 2]), "cdr", _generic("cdr"), "/js")
    np.testing.assert_array_equal(got.position, [[0.5, -1.5], [0.5, -1.5]])
    with pytest.raises(Exception, match="/js"):
        decode([little[:-3]], np.array([1]), "cdr", _generic("cdr"), "/js")
