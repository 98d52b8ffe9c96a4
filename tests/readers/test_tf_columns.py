"""tfcdr's layout check and its decode of the transforms a reader keeps, bit for bit against rosbags."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from vsfs_cli.readers.fast import tfcdr
from vsfs_cli.readers.transforms import TF_TYPE
from vsfs_cli.sim.bags import _ros1_store

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = _ros1_store()
CASES = [("cdr", False), ("cdr", True), ("ros1", False)]
FRAMES = [("/odom", "base_link"), ("base_link", "l_hip"), ("l_hip", "l_knee"), ("base_link", "arm"),
          ("l_knee", "l_sole")]  # fmt: skip


def _messages(store: Any, encoding: str, big: bool, count: int) -> tuple[list[bytes], list[Any]]:
    t = store.types
    rng = np.random.default_rng(3)
    msgs = []
    for k in range(count):
        rows = []
        for j, (parent, child) in enumerate(FRAMES):
            stamp = 0 if (k, j) == (1, 2) else 1_700_000_000_000_000_000 + 1_000_003 * k + j
            time = t["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9)
            header = (
                t["std_msgs/msg/Header"](seq=k, stamp=time, frame_id=parent)
                if store is ROS1
                else t["std_msgs/msg/Header"](stamp=time, frame_id=parent)
            )
            rows.append(
                t["geometry_msgs/msg/TransformStamped"](
                    header=header,
                    child_frame_id=child,
                    transform=t["geometry_msgs/msg/Transform"](
                        translation=t["geometry_msgs/msg/Vector3"](*rng.normal(size=3)),
                        rotation=t["geometry_msgs/msg/Quaternion"](*rng.normal(size=4)),
                    ),
                )
            )
        msgs.append(t[TF_TYPE](transforms=rows))
    if encoding == "ros1":
        return [bytes(store.serialize_ros1(m, TF_TYPE)) for m in msgs], msgs
    return [bytes(store.serialize_cdr(m, TF_TYPE, little_endian=not big)) for m in msgs], msgs


def _batch(payloads: list[bytes], gap: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The payloads in one buffer, `gap` bytes of other records between them (as in a chunk)."""
    lens = np.array([len(p) for p in payloads], dtype=np.int64)
    offs = (np.arange(len(payloads)) * gap + np.concatenate([[0], np.cumsum(lens[:-1])])).astype(np.int64)
    buf = b"".join(p + b"\xab" * gap for p in payloads)
    return np.frombuffer(buf, dtype=np.uint8), offs, lens


@pytest.mark.parametrize(("encoding", "big"), CASES)
@pytest.mark.parametrize("cols", [[0, 1, 2, 3, 4], [1, 2, 4], [3], [4, 0]])
@pytest.mark.parametrize("gap", [0, 13])
def test_decode_of_the_kept_transforms_is_bit_exact(
    encoding: str, big: bool, cols: list[int], gap: int
) -> None:
    store = ROS1 if encoding == "ros1" else ROS2
    payloads, msgs = _messages(store, encoding, big, 6)
    buf, offs, lens = _batch(payloads, gap)
    runs, rest = tfcdr.split(buf, offs, lens, encoding, {})  # type: ignore[arg-type]
    assert len(rest) == 0
    assert len(runs) == 1
    layout, idx = runs[0]
    stamps, trans, rot = tfcdr.decode(buf, offs[idx], layout, np.array(cols))
    assert stamps.shape == (6, len(cols))
    for row, msg in enumerate(msgs):
        for at, j in enumerate(cols):
            tr = msg.transforms[j]
            s = tr.header.stamp
            assert stamps[row, at] == s.sec * 10**9 + s.nanosec
            t, q = tr.transform.translation, tr.transform.rotation
            want = np.array([t.x, t.y, t.z, q.w, q.x, q.y, q.z])
            got = np.concatenate([trans[row, at], rot[row, at]])
            assert np.array_equal(got.view(np.uint64), want.view(np.uint64))
    if 2 in cols:
        assert stamps[1, cols.index(2)] == 0  # a stamp of 0 stays 0 here (the collector fills it in)


@pytest.mark.parametrize(("encoding", "big"), CASES)
def test_one_structural_byte_changed_is_another_layout(encoding: str, big: bool) -> None:
    """A name of the same length with one letter changed is not the first layout (its values would be
    read under the wrong frame); values changed are the same layout."""
    store = ROS1 if encoding == "ros1" else ROS2
    payloads, _ = _messages(store, encoding, big, 3)
    renamed = payloads[1].replace(b"l_knee", b"l_kneX", 1)
    assert len(renamed) == len(payloads[1])
    revalued = bytearray(payloads[2])
    revalued[-3] ^= 0x40  # inside the last rotation's float64
    buf, offs, lens = _batch([payloads[0], renamed, bytes(revalued)])
    runs, rest = tfcdr.split(buf, offs, lens, encoding, {})  # type: ignore[arg-type]
    assert len(rest) == 0
    assert sorted(idx.tolist() for _, idx in runs) == [[0, 2], [1]]
    by_first = {int(idx[0]): layout for layout, idx in runs}
    assert by_first[1].children[2] == "l_kneX"
    assert by_first[0].children[2] == "l_knee"
