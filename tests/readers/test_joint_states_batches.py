"""readers/joint_states.py's JointCollector, fed batch by batch as a reader walks its file, gives what the
generic decoder gives message by message: layouts met in later batches, a layout that starts only
after others, messages no layout fits, and rows put back into the generic path's order by key."""

from __future__ import annotations

import numpy as np
import pytest
from test_joint_states_decode import _generic, _message, _payload, _reference

from vsfs_cli.errors import InputError
from vsfs_cli.readers.joint_states import JointCollector


def _batches(
    payloads: list[bytes], cuts: list[int]
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, slice]]:
    """The payloads as a reader's batches: one buffer each, with other bytes between the messages."""
    out = []
    for a, b in zip([0, *cuts], [*cuts, len(payloads)], strict=True):
        buf, offs, lens = b"", [], []
        for p in payloads[a:b]:
            buf += b"\xab" * 5  # a record header, another channel's message
            offs.append(len(buf))
            lens.append(len(p))
            buf += p
        out.append(
            (np.frombuffer(buf, np.uint8), np.array(offs, np.int64), np.array(lens, np.int64), slice(a, b))
        )
    return out


@pytest.mark.parametrize("enc", ["cdr", "ros1"])
def test_batches_give_the_generic_decode(enc: str) -> None:
    rng = np.random.default_rng(3)
    legs = ["l_hip", "l_knee", "r_hip", "r_knee"]
    payloads = []
    for i in range(120):
        if i >= 70 and i % 9 == 0:  # a second publisher, first heard in the third batch
            names, pos = ["neck", "l_knee"], list(rng.normal(size=2))
        elif i == 33:  # no positions
            names, pos = legs, []
        else:
            names, pos = legs, list(rng.normal(size=4))
        payloads.append(_payload(enc, _message(enc, 10**18 + i * 10**6, names, pos, with_rest=bool(pos))))
    payloads[50] = payloads[50][:-3]  # cut short: no layout fits, the generic decoder refuses it
    log_ns = 10**18 + np.arange(120, dtype=np.int64) * 10**6
    collector = JointCollector("/joint_states", enc, expected=120)
    for buf, offs, lens, part in _batches(payloads, [40, 41, 90]):
        collector.add(buf, offs, lens, log_ns[part])
    assert collector.count == 120
    with pytest.raises(InputError, match="/joint_states"):
        collector.finish(_generic(enc))  # the cut message is decoded (and refused) only at the end

    payloads[50] = _payload(enc, _message(enc, 0, legs, list(rng.normal(size=4))))  # an unset stamp
    collector = JointCollector("/joint_states", enc)  # no count known: the columns grow
    order = rng.permutation(120)  # the walk's order is not the generic path's: keys put it back
    shuffled = [payloads[i] for i in order]
    for buf, offs, lens, part in _batches(shuffled, [10, 60, 61]):
        collector.add(buf, offs, lens, log_ns[order[part]], seq=order[part].astype(np.int64))
    got = collector.finish(_generic(enc))
    names, stamp, pos = _reference(enc, payloads, log_ns)
    assert list(got.names) == names == ["l_hip", "l_knee", "r_hip", "r_knee", "neck"]
    np.testing.assert_array_equal(got.log_ns, log_ns)
    np.testing.assert_array_equal(got.stamp_ns, stamp)
    assert got.stamp_ns[50] == log_ns[50]
    np.testing.assert_array_equal(got.position, pos)


def test_one_layout_in_order_keeps_its_positions_uncopied() -> None:
    payloads = [_payload("cdr", _message("cdr", 10**18 + i, ["a", "b"], [0.5 * i, -i])) for i in range(30)]
    collector = JointCollector("/js", "cdr", expected=30)
    for buf, offs, lens, part in _batches(payloads, [7, 19]):
        collector.add(buf, offs, lens, np.arange(30, dtype=np.int64)[part])
    got = collector.finish(_generic("cdr"))
    assert got.names == ("a", "b")
    np.testing.assert_array_equal(got.position, np.column_stack([0.5 * np.arange(30), -np.arange(30)]))
    assert got.position.base is not None  # a view of the collector's columns, not a scattered copy
