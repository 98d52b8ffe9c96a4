"""TF in the readers' fast pass (tfcdr runs + TfCollector) against rosbags' generic decoder: the same
Transforms bit for bit, on hand-made odd messages and on every simulator format; only the edges the
analysis may use are kept, and a fast read that dropped one too early reads TF again."""

from __future__ import annotations

from contextlib import closing
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from vsfs_cli.align.grid import to_grid
from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import Transforms
from vsfs_cli.readers import open_log
from vsfs_cli.readers.channels import RawTopic, build_rawlog, decode_transforms
from vsfs_cli.readers.fast import tfcdr
from vsfs_cli.readers.mapping import plan_mapping
from vsfs_cli.readers.transforms import TF_TYPE, TfCollector, prune, standard_tf
from vsfs_cli.sim.bags import _ros1_store
from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.writers import output_stem

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = _ros1_store()
T0 = 1_700_000_000_000_000_000


def tf_message(store: Any, rows: list[tuple[str, str, int]], rng: np.random.Generator) -> Any:
    """A TFMessage of (parent, child, stamp ns) rows with random values."""
    t = store.types
    out = []
    for parent, child, stamp in rows:
        time = t["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9)
        header = (
            t["std_msgs/msg/Header"](seq=int(rng.integers(0, 2**32)), stamp=time, frame_id=parent)
            if store is ROS1
            else t["std_msgs/msg/Header"](stamp=time, frame_id=parent)
        )
        out.append(
            t["geometry_msgs/msg/TransformStamped"](
                header=header,
                child_frame_id=child,
                transform=t["geometry_msgs/msg/Transform"](
                    translation=t["geometry_msgs/msg/Vector3"](*rng.normal(size=3)),
                    rotation=t["geometry_msgs/msg/Quaternion"](*rng.normal(size=4)),
                ),
            )
        )
    return t[TF_TYPE](transforms=out)


LEG = [("base_link", "l_hip"), ("l_hip", "l_knee"), ("l_knee", "l_sole")]
ODD = [
    LEG,
    LEG,
    [("base_link", "r_hip")],  # another frame set
    [],  # an empty transform array
    [("/odom", "/base_link"), ("/base_link", "l_hip")],  # leading slashes
    [("b", "ab"), ("abc", "d")],  # names of other lengths: other alignment padding
    [("a", "bb"), ("abc", "d")],  # the same byte length as the one before, other names
    LEG,
    [("l_sole", "l_toe_with_a_long_name_and_more")],
]


def odd_payloads(store: Any, encoding: str, big: bool = False) -> tuple[list[bytes], list[Any]]:
    rng = np.random.default_rng(7)
    msgs = []
    for k, frames in enumerate(ODD):
        stamp = 0 if k == 1 else T0 + k * 1_000_000 + 17  # message 1: stamps of 0
        msgs.append(tf_message(store, [(p, c, stamp) for p, c in frames], rng))
    if encoding == "ros1":
        return [bytes(store.serialize_ros1(m, TF_TYPE)) for m in msgs], msgs
    return [bytes(store.serialize_cdr(m, TF_TYPE, little_endian=not big)) for m in msgs], msgs


CASES = [("cdr", False), ("cdr", True), ("ros1", False)]


def _batch(payloads: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lens = np.array([len(p) for p in payloads], dtype=np.int64)
    offs = np.concatenate([[0], np.cumsum(lens[:-1])]).astype(np.int64)
    return np.frombuffer(b"".join(payloads), dtype=np.uint8), offs, lens


@pytest.mark.parametrize(("encoding", "big"), CASES)
def test_runs_decode_bit_exact_against_rosbags(encoding: str, big: bool) -> None:
    store = ROS1 if encoding == "ros1" else ROS2
    payloads, _ = odd_payloads(store, encoding, big)
    buf, offs, lens = _batch(payloads)
    runs, rest = tfcdr.split(buf, offs, lens, encoding, {})  # type: ignore[arg-type]
    assert len(rest) == 0
    covered = sorted(i for _, idx in runs for i in idx.tolist())
    assert covered == list(range(len(payloads)))
    assert len(runs) == 7  # LEG three times is one run; the two same-length messages are two
    for layout, idx in runs:
        stamps, trans, rot = tfcdr.decode(buf, offs[idx], layout)
        for row, i in enumerate(idx.tolist()):
            msg = (store.deserialize_ros1 if encoding == "ros1" else store.deserialize_cdr)(
                payloads[i], TF_TYPE
            )
            assert [tr.header.frame_id for tr in msg.transforms] == list(layout.parents)
            assert [tr.child_frame_id for tr in msg.transforms] == list(layout.children)
            for j, tr in enumerate(msg.transforms):
                s = tr.header.stamp
                assert stamps[row, j] == s.sec * 10**9 + s.nanosec
                t, q = tr.transform.translation, tr.transform.rotation
                want = np.array([t.x, t.y, t.z, q.w, q.x, q.y, q.z])
                got = np.concatenate([trans[row, j], rot[row, j]])
                assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_payloads_that_fit_no_layout_are_left_over() -> None:
    payloads, _ = odd_payloads(ROS2, "cdr")
    cut = payloads[0][:-3]  # cut short
    other = b"\x00\x03" + payloads[0][2:]  # another encapsulation (PL_CDR)
    buf, offs, lens = _batch([payloads[0], cut, other, payloads[0]])
    runs, rest = tfcdr.split(buf, offs, lens, "cdr", {})
    assert rest.tolist() == [1, 2]
    assert [idx.tolist() for _, idx in runs] == [[0, 3]]


def _rows(tf: Transforms) -> list[tuple[Any, ...]]:
    """Every row by frame names, values as bits."""
    bits = np.concatenate([tf.translation, tf.rotation], axis=1).view(np.uint64)
    return list(zip(tf.names(tf.parent), tf.names(tf.child), tf.stamp_ns.tolist(), tf.log_ns.tolist(),
                    map(tuple, bits.tolist()), tf.static.tolist(), strict=True))  # fmt: skip


def _raw(store: Any, encoding: str, payloads: list[bytes], topic: str = "/tf") -> RawTopic:
    ros1 = encoding == "ros1"
    text, _ = store.generate_msgdef(TF_TYPE, ros_version=1 if ros1 else 2)
    log = np.array([T0 + 5_000 * k for k in range(len(payloads))], dtype=np.int64)
    return RawTopic(topic, TF_TYPE, encoding, "ros1msg" if ros1 else "ros2msg", text.encode(), payloads, log)


@pytest.mark.parametrize(("encoding", "big"), CASES)
def test_collector_gives_the_generic_table(encoding: str, big: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """Odd messages, some through rosbags (one layout per byte length allowed here: the second of a
    length goes the generic way), every frame wanted: the table rosbags gives."""
    monkeypatch.setattr(tfcdr, "MAX_LAYOUTS_PER_SIZE", 1)
    store = ROS1 if encoding == "ros1" else ROS2
    payloads, _ = odd_payloads(store, encoding, big)
    payloads.insert(3, payloads[0])
    raw = _raw(store, encoding, payloads)
    assert standard_tf(encoding, raw.schema_encoding, raw.schema_data)
    frames = {"l_hip", "l_knee", "r_hip", "base_link", "ab", "d", "bb", "l_toe_with_a_long_name_and_more"}
    generic = prune(decode_transforms([(raw, False)]), frames)
    tf = TfCollector(frames)
    tf.topic(
        "/tf",
        encoding,
        False,
        lambda p: (store.deserialize_ros1 if encoding == "ros1" else store.deserialize_cdr)(p, TF_TYPE),
    )
    buf, offs, lens = _batch(payloads)
    half = len(payloads) // 2  # two batches, as a reader's walk gives them
    for a, b in ((0, half), (half, len(payloads))):
        tf.add("/tf", buf, offs[a:b], lens[a:b], raw.log_ns[a:b], np.arange(a, b))
    fast = tf.finish(["/tf"])
    assert fast is not None
    assert _rows(fast) == _rows(generic)
    assert len(generic) == sum(len(f) for f in ODD) + len(LEG)  # everything kept: all on wanted chains


def test_stamps_of_zero_take_the_log_time() -> None:
    payloads, _ = odd_payloads(ROS2, "cdr")
    raw = _raw(ROS2, "cdr", payloads)
    raw_log = build_rawlog("x", {"tf": "/tf"}, {"/tf": raw}, ChannelParams(left_frame="l_sole"))
    tf = raw_log.transforms
    assert tf is not None
    second = tf.log_ns == raw.log_ns[1]
    assert second.sum() == len(LEG)
    assert np.array_equal(tf.stamp_ns[second], tf.log_ns[second])


def test_changing_frame_sets_keep_message_order() -> None:
    """Two layouts interleaved on one edge: its rows stay in message order, as the generic path has it."""
    rng = np.random.default_rng(1)
    frames = [[("base_link", "l_sole")], [("base_link", "l_sole"), ("base_link", "arm")]] * 5
    msgs = [tf_message(ROS2, [(p, c, T0 + k) for p, c in f], rng) for k, f in enumerate(frames)]
    payloads = [bytes(ROS2.serialize_cdr(m, TF_TYPE)) for m in msgs]
    raw = _raw(ROS2, "cdr", payloads)
    fast = build_rawlog("x", {"tf": "/tf"}, {"/tf": raw}, ChannelParams()).transforms
    generic = build_rawlog("x", {"tf": "/tf"}, {"/tf": raw}, ChannelParams(), fast=False).transforms
    assert fast is not None
    assert generic is not None
    assert _rows(fast) == _rows(generic)
    assert fast.names(fast.child) == ["l_sole"] * 10  # the arm is off every chain: dropped
    assert np.all(np.diff(fast.stamp_ns) > 0)


# --- the simulator's formats --------------------------------------------------------------------
# Each test takes its logs from the session's TF walk (tests/conftest.py), which writes a format on its
# first use: a test run of some formats writes only those.

FORMATS = [
    "mcap",
    "mcap-ros1",
    "bag",
    "bag-bz2",
    "rosbag2-sqlite3",
    "rosbag2-sqlite3-zstd",
    "rosbag2-mcap",
    "db3",
]


def _read(path: Path, fast: bool) -> Any:
    with closing(open_log(path, ChannelParams())) as log:
        log.fast = fast  # type: ignore[attr-defined]
        mapping = plan_mapping(log.topics(), ChannelParams(), str(path)).require()
        return log.read(mapping)


# A compressed variant decompresses (bz2 chunks; the zstd file, into a copy rosbags reads) and then
# takes its family's TF path, which the default run has on "bag" and "rosbag2-sqlite3" here; the
# decompression itself, fast against generic, is tests/readers/test_rosbag1_fast.py's (bz2) and
# test_rosbag2_fast.py's (file). The variants run with `-m slow`.
COMPRESSED_VARIANTS = {"bag-bz2", "rosbag2-sqlite3-zstd"}


@pytest.mark.parametrize(
    "fmt", [pytest.param(f, marks=[pytest.mark.slow] if f in COMPRESSED_VARIANTS else []) for f in FORMATS]
)
def test_simulated_tf_is_the_generic_paths(fmt: str, tf_walk: Any) -> None:
    fast, generic = _read(tf_walk.log(fmt), True), _read(tf_walk.log(fmt), False)
    assert fast.transforms is not None
    assert len(fast.transforms) > 500
    assert _rows(fast.transforms) == _rows(generic.transforms)
    assert fast.warnings == generic.warnings
    for role, ch in fast.channels.items():
        assert ch.frame_id == generic.channels[role].frame_id
        np.testing.assert_array_equal(ch.header_ns, generic.channels[role].header_ns)


@pytest.mark.parametrize("fmt", ["mcap", "mcap-ros1", "bag", "rosbag2-sqlite3", "rosbag2-mcap"])
def test_the_walk_decodes_tf_without_rosbags(fmt: str, tf_walk: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """No generic TF decode and no second read of the TF topics by mcap's reader or rosbags'."""

    def boom(*_a: Any, **_k: Any) -> None:
        raise AssertionError("TF went the generic way")

    monkeypatch.setattr("vsfs_cli.readers.channels.decode_transforms", boom)
    monkeypatch.setattr("vsfs_cli.readers.transforms.TfCollector._generic", boom)
    if fmt != "mcap-ros1":  # its IMU and wrenches are ROS 1 in MCAP: mcap's reader reads those
        monkeypatch.setattr("vsfs_cli.readers.mcap_reader.McapLog._messages", boom)
    monkeypatch.setattr("rosbags.rosbag1.Reader.messages", boom)
    raw = _read(tf_walk.log(fmt), True)
    assert raw.transforms is not None
    assert len(raw.transforms) > 500


def test_same_fused_events_and_slip_csv_fast_and_generic(
    tf_walk: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from vsfs_cli.readers import mcap_reader

    log = tf_walk.log("mcap")
    stem = output_stem(log)
    fused = Options(out_dir=tmp_path / "fast", formats=("csv",), detector="fused")
    a = analyze_log(log, fused)
    monkeypatch.setattr(mcap_reader, "open_mcap", lambda p, c: mcap_reader.McapLog(p, c, fast=False))
    b = analyze_log(log, replace(fused, out_dir=tmp_path / "generic"))
    assert a.analysis.events == b.analysis.events
    assert a.analysis.evidence == b.analysis.evidence
    assert "kinematic" in a.analysis.evidence
    csv = (tmp_path / "fast" / f"{stem}.slip.csv").read_bytes()
    assert csv == (tmp_path / "generic" / f"{stem}.slip.csv").read_bytes()


# --- keeping only what the analysis uses ----------------------------------------------------------

ARMS = [("base_link", "l_shoulder"), ("l_shoulder", "l_elbow"), ("base_link", "head"), ("head", "camera")]


def _with_arms(tf: Transforms) -> Transforms:
    """The table with an arm and a head (two edges each) beside every dynamic sample of the first edge."""
    dyn = np.flatnonzero(~tf.static)
    first = dyn[tf.child[dyn] == tf.child[dyn[0]]]
    parents, children = tf.names(tf.parent), tf.names(tf.child)
    k = len(first)
    for p, c in ARMS:
        parents += [p] * k
        children += [c] * k
    rep = np.concatenate([np.arange(len(tf))] + [first] * len(ARMS))
    return Transforms.from_names(parents, children, tf.stamp_ns[rep], tf.log_ns[rep], tf.translation[rep],
                                 tf.rotation[rep], tf.static[rep])  # fmt: skip


def test_pruned_edges_change_no_kinematics() -> None:
    spec = GaitSpec(steps=2, stand_start=0.6, stand_end=0.4, seed=3, publish_tf=True, tf_base=True)
    sim = simulate(spec)
    raw = sim.raw_log()
    assert raw.transforms is not None
    full = replace(raw, transforms=_with_arms(raw.transforms))
    frames = {ch.frame_id for ch in raw.channels.values()}
    pruned = replace(raw, transforms=prune(full.transforms, frames))  # type: ignore[arg-type]
    assert pruned.transforms is not None
    assert full.transforms is not None
    kept = set(pruned.transforms.names(pruned.transforms.child))
    assert kept.isdisjoint({c for _, c in ARMS})
    assert len(pruned.transforms) == len(raw.transforms)
    a = to_grid(full, channels=ChannelParams(), ft_sensor_height=spec.ft_height, kinematics=True)
    b = to_grid(pruned, channels=ChannelParams(), ft_sensor_height=spec.ft_height, kinematics=True)
    assert a.kinematics == b.kinematics
    assert a.kinematics
    for name in ("left_in_imu", "right_in_imu", "left_rate_in_imu", "right_rate_in_imu", "left_force", "zmp"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.warnings == b.warnings


def _leg_log(ros: Any, late: str) -> dict[str, Any]:
    """The biped topics with /tf (base -> l_shank, base -> r_shank, an arm) and the shanks -> the soles
    either in /tf_static (late="static": published once, at the end) or in a second /tf layout from
    the middle on (late="layout"): the shanks are on a foot's chain only through those."""
    rng = np.random.default_rng(3)
    topics = ros.biped_topics()
    stamps = [t for t, _ in topics["/imu/data"].messages]
    dyn = [("base_link", "l_shank"), ("base_link", "r_shank"), ("base_link", "l_arm")]
    legs = [("l_shank", "l_sole"), ("r_shank", "r_sole")]
    half = len(stamps) // 2
    frames = [dyn + legs if late == "layout" and k >= half else dyn for k in range(len(stamps))]
    topics["/tf"] = ros.Topic(
        TF_TYPE,
        [(t, tf_message(ROS2, [(p, c, t) for p, c in f], rng)) for t, f in zip(stamps, frames, strict=True)],
    )
    at = stamps[-1] if late == "static" else stamps[0] - 1
    static = legs if late == "static" else [("base_link", "imu")]
    topics["/tf_static"] = ros.Topic(TF_TYPE, [(at, tf_message(ROS2, [(p, c, at) for p, c in static], rng))])
    return topics


@pytest.mark.parametrize(("late", "reads"), [("static", [True]), ("layout", [True, False])])
def test_a_late_link_keeps_the_result_of_the_generic_path(
    ros: Any, mcap_file: Any, late: str, reads: list[bool], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A /tf_static published late: the rows are kept until it comes (one read). A /tf layout that
    links a dropped edge to a foot later on: TF is read again the generic way. The generic table
    either way."""
    from vsfs_cli.readers.mcap_reader import McapLog

    path = mcap_file(_leg_log(ros, late), chunk_size=4096)  # many chunks: the walk sees /tf first
    calls: list[bool] = []
    real = McapLog._read

    def counted(self: McapLog, mapping: Any, window: Any, tf_fast: bool) -> Any:
        calls.append(tf_fast)
        return real(self, mapping, window, tf_fast)

    monkeypatch.setattr(McapLog, "_read", counted)
    fast = _read(path, True)
    assert calls == reads
    generic = _read(path, False)
    assert _rows(fast.transforms) == _rows(generic.transforms)
    kept = set(fast.transforms.names(fast.transforms.child))
    assert kept == {"l_shank", "r_shank", "l_sole", "r_sole"}  # the arm dropped, the shanks kept


def test_batches_out_of_order_come_out_in_message_order() -> None:
    """A reader hands batches in file order; `seq` (the generic path's order, e.g. ROS 1 connections
    merged by time) decides the rows' order."""
    payloads, _ = odd_payloads(ROS2, "cdr")
    raw = _raw(ROS2, "cdr", payloads)
    generic = prune(decode_transforms([(raw, False)]), {"l_hip", "l_knee", "r_hip", "ab", "d", "bb"})
    tf = TfCollector({"l_hip", "l_knee", "r_hip", "ab", "d", "bb"})
    tf.topic("/tf", "cdr", False, lambda p: ROS2.deserialize_cdr(p, TF_TYPE))
    buf, offs, lens = _batch(payloads)
    odd, even = np.arange(1, len(payloads), 2), np.arange(0, len(payloads), 2)
    for idx in (odd, even):  # the later messages first
        tf.add("/tf", buf, offs[idx], lens[idx], raw.log_ns[idx], idx)
    fast = tf.finish(["/tf"])
    assert fast is not None
    assert _rows(fast) == _rows(generic)


def test_ros1_tf_from_two_publishers_is_merged_as_rosbags_merges_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """/tf on two connections (two publishers), each message split in two at one log time and the
    second connection's half written first: rosbags orders ties by connection, so must the walk."""
    from rosbags.rosbag1 import Writer

    from vsfs_cli.sim.rosmsgs import ros_messages

    sim = simulate(GaitSpec(steps=1, stand_start=0.5, stand_end=0.3, seed=2, publish_tf=True, tf_base=True))
    store = ROS1
    path = tmp_path / "two.bag"
    writer = Writer(path)
    writer.open()
    conns = {
        ch.topic: writer.add_connection(ch.topic, ch.msgtype, typestore=store) for ch in sim.channels.values()
    }
    other = writer.add_connection("/tf", TF_TYPE, typestore=store, callerid="/second")
    heads: list[str] = []  # the first split message's children, in the order rosbags gives them
    for topic, msgtype, log_ns, msg in ros_messages(sim, store):
        if topic != "/tf" or len(msg.transforms) < 2:
            writer.write(conns[topic], log_ns, bytes(store.serialize_ros1(msg, msgtype)))
            continue
        first, second = msg.transforms[:1], msg.transforms[1:]
        heads = heads or [tr.child_frame_id for tr in msg.transforms]
        for conn, part in ((other, second), (conns[topic], first)):
            data = store.serialize_ros1(store.types[TF_TYPE](transforms=part), TF_TYPE)
            writer.write(conn, log_ns, bytes(data))
    writer.close()
    generic = _read(path, False)
    monkeypatch.setattr("vsfs_cli.readers.channels.decode_transforms", None)  # the walk must take TF
    fast = _read(path, True)
    assert _rows(fast.transforms) == _rows(generic.transforms)
    tf = fast.transforms
    dyn = np.flatnonzero(~tf.static)
    assert tf.names(tf.child[dyn[: len(heads)]]) == heads  # not the file's order (second half first)


def test_columns_grow_past_their_first_size() -> None:
    """Many batches, no expected count: the columns grow (and keep every row) as the generic path's."""
    rng = np.random.default_rng(9)
    msgs = [tf_message(ROS2, [(p, c, T0 + k) for p, c in LEG], rng) for k in range(3000)]
    payloads = [bytes(ROS2.serialize_cdr(m, TF_TYPE)) for m in msgs]
    raw = _raw(ROS2, "cdr", payloads)
    generic = prune(decode_transforms([(raw, False)]), ())
    tf = TfCollector()
    tf.topic("/tf", "cdr", False, lambda p: ROS2.deserialize_cdr(p, TF_TYPE))
    buf, offs, lens = _batch(payloads)
    for a in range(0, len(payloads), 100):
        tf.add("/tf", buf, offs[a : a + 100], lens[a : a + 100], raw.log_ns[a : a + 100])
    fast = tf.finish(["/tf"])
    assert fast is not None
    assert len(fast) == 9000
    assert _rows(fast) == _rows(generic)
