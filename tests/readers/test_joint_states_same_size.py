"""readers/joint_states.py compares each payload's structural bytes in place: layouts of the same byte
length (the same joints in another order, a renamed joint) stay apart; and /joint_states is decoded
once, its payloads let go then (readers/channels.py)."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest
from test_joint_states_decode import _generic, _message, _payload, _reference

from vsfs_cli.readers.channels import RawTopic, _decoded_once
from vsfs_cli.readers.joint_states import decode


@pytest.mark.parametrize("enc", ["cdr", "ros1"])
def test_layouts_of_one_size_are_told_apart(enc: str) -> None:
    rng = np.random.default_rng(9)
    orders = [["l_knee", "r_knee", "l_hip"], ["r_knee", "l_knee", "l_hip"], ["l_knee", "r_kne2", "l_hip"]]
    payloads = [_payload(enc, _message(enc, 10**18 + i * 10**6, orders[i % 3], list(rng.normal(size=3))))
                for i in range(90)]  # fmt: skip
    assert len({len(p) for p in payloads}) == 1  # one byte length, three layouts
    log_ns = 10**18 + np.arange(90, dtype=np.int64) * 10**6
    got = decode(payloads, log_ns, enc, _generic(enc), "/joint_states")
    names, stamp, pos = _reference(enc, payloads, log_ns)
    assert list(got.names) == names == ["l_knee", "r_knee", "l_hip", "r_kne2"]
    np.testing.assert_array_equal(got.stamp_ns, stamp)
    np.testing.assert_array_equal(got.position, pos)


def test_the_joints_are_decoded_once_and_their_payloads_let_go() -> None:
    payloads = [
        _payload("cdr", _message("cdr", 10**18 + i, ["a", "b"], [0.1 * i, -0.1 * i])) for i in range(5)
    ]
    raw = RawTopic("/joint_states", "sensor_msgs/msg/JointState", "cdr", "ros2msg", b"", payloads,
                   np.arange(5, dtype=np.int64) + 10**18)  # fmt: skip
    alive = weakref.ref(raw)
    states = _decoded_once(raw, _generic("cdr"))
    del raw
    gc.collect()
    assert alive() is not None  # kept until decoded: TF may yet lack the feet
    first = states()
    gc.collect()
    assert alive() is None  # the payloads went once decoded
    assert states() is first
    np.testing.assert_array_equal(first.position[:, 1], -0.1 * np.arange(5))
