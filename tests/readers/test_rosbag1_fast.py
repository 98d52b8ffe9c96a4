"""The ROS 1 chunk walk (rosbag1_fast) against the generic path (rosbags, message by message) on bags
rewritten from the sample: uncompressed, bz2 and lz4 chunks, many small chunks decoded in several
groups, out of log-time order with ties, a topic over two connections, an empty connection, and a
topic whose definition is not the standard layout (taken by the generic decoder)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Reader, Writer
from test_bag_fast import _assert_identical, _no_generic, _read

from vsfs_cli.readers.fast import rosbag1_fast

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "slow_gait_slips.bag"


def _rewrite(dst: Path, compression: str = "none", *, shuffle: bool = False, split: bool = False,
             odd_zmp: bool = False, chunk: int = 1 << 20) -> Path:  # fmt: skip
    """The sample rewritten: shuffled with equal-time ties, the left wrench split over two
    connections (alternating), an extra empty connection, a ZMP definition with an extra field."""
    with Reader(SAMPLE) as r:
        msgs = [(c.topic, t, d) for c, t, d in r.messages()]
        conns_in = {c.topic: c for c in r.connections}
    if shuffle:
        msgs = [msgs[i] for i in np.random.default_rng(3).permutation(len(msgs))]
        msgs = [(topic, t - t % 5_000_000, d) for topic, t, d in msgs]
    w = Writer(dst)
    w.chunk_threshold = chunk
    if compression != "none":
        w.set_compression(getattr(Writer.CompressionFormat, compression.upper()))
    with w:
        conns = {}
        for topic, c in conns_in.items():
            msgdef = c.msgdef.data
            if odd_zmp and "zmp" in topic:
                msgdef = msgdef.replace("Point point", "Point point\nfloat64 extra", 1)
                assert msgdef != c.msgdef.data
            conns[topic] = [w.add_connection(topic, c.msgtype, msgdef=msgdef, md5sum=c.digest, callerid="/a")]
            if split and "left" in topic:
                conns[topic].append(w.add_connection(topic, c.msgtype, msgdef=msgdef, md5sum=c.digest,
                                                     callerid="/b"))  # fmt: skip
        imu = conns_in[next(t for t in conns_in if "imu" in t)]
        w.add_connection("/imu/unused", imu.msgtype, msgdef=imu.msgdef.data, md5sum=imu.digest)
        for k, (topic, t, d) in enumerate(msgs):
            if odd_zmp and "zmp" in topic:
                d = d + bytes(8)  # the extra float64
            w.write(conns[topic][k % len(conns[topic])], t, d)
    return dst


CASES = [
    ("none", dict()),
    ("lz4", dict(shuffle=True)),
    ("bz2", dict(split=True)),
    ("lz4", dict(shuffle=True, split=True, chunk=4096)),
    ("none", dict(odd_zmp=True, chunk=10_000)),
]


@pytest.mark.parametrize(("compression", "options"), CASES)
def test_fast_and_generic_identical(
    tmp_path: Path, compression: str, options: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    bag = _rewrite(tmp_path / "x.bag", compression, **options)
    generic = _read(bag, fast=False)
    _assert_identical(_read(bag, fast=True), generic)
    monkeypatch.setattr(rosbag1_fast, "GROUP_BYTES", 20_000)  # many groups of a few chunks
    _assert_identical(_read(bag, fast=True), generic)


def test_fast_path_takes_every_topic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = _rewrite(tmp_path / "x.bag", "lz4", shuffle=True, split=True, chunk=4096)
    monkeypatch.setattr(rosbag1_fast, "GROUP_BYTES", 20_000)
    _no_generic(monkeypatch)
    assert {"imu", "left", "right", "zmp"} <= set(_read(bag, fast=True).channels)


def test_non_standard_topic_is_left_to_the_generic_decoder(tmp_path: Path) -> None:
    bag = _rewrite(tmp_path / "x.bag", odd_zmp=True)
    with Reader(bag) as r:
        r2 = rosbag1_fast.IndexReader(bag)
        r2.open()
        topics = sorted({c.topic for c in r.connections})
        got = rosbag1_fast.read_fast(r2, topics)
        r2.close()
    assert got["/zmp"] is None
    assert sum(v is not None for v in got.values()) == 3  # imu and both wrenches; not the empty one


def test_order_is_lexsort() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        keys = tuple(np.sort(rng.integers(0, 3, 12)) if k == 2 else rng.integers(0, 3, 12) for k in range(3))
        got = rosbag1_fast._order(keys)
        want = np.lexsort(keys)
        assert np.array_equal(np.arange(12) if got is None else got, want)
