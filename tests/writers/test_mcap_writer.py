"""`<stem>.slip.mcap` reads back, through rosbags and mcap-ros2-support, as the values written."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from vsfs_cli.model.signals import Analysis, Channel, RawLog, Signals
from vsfs_cli.writers import mcap_writer
from vsfs_cli.writers.base import OutputJob

TOPICS = {
    "/vsfs/slip_magnitude/left",
    "/vsfs/slip_magnitude/right",
    "/vsfs/slip_threshold",
    "/vsfs/slip/left",
    "/vsfs/slip/right",
    "/vsfs/estimated/left",
    "/vsfs/estimated/right",
    "/vsfs/measured/left",
    "/vsfs/measured/right",
    "/vsfs/com",
    "/vsfs/zmp",
    "/vsfs/external_force",
    "/vsfs/contact",
    "/vsfs/events",
    "/vsfs/foot/left",
    "/vsfs/foot/right",
    "/vsfs/steps",
}
FEW = {"/vsfs/events", "/vsfs/steps"}  # one message per event / stance, not per grid step


@pytest.fixture(scope="module")
def analysis(gait_analysis: Analysis) -> Analysis:
    """The walking gait of conftest.make_gait (not the random table of make_analysis)."""
    return gait_analysis


@pytest.fixture(scope="module")
def signals(gait_signals: Signals) -> Signals:
    return gait_signals


def _decoded(path: Path) -> dict[str, list[tuple[int, object]]]:
    out: dict[str, list[tuple[int, object]]] = {}
    with open(path, "rb") as f:
        for _, channel, message, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, msg))
    return out


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory, analysis: Analysis, signals: Signals, robot) -> Path:
    out_dir = tmp_path_factory.mktemp("mcap")
    [path] = mcap_writer.write(OutputJob(analysis, out_dir, "walk", signals=signals, robot=robot))
    return path


def test_profile_schemas_and_topics(written: Path, analysis: Analysis) -> None:
    with open(written, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
    assert summary is not None
    assert {c.topic for c in summary.channels.values()} == TOPICS
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    n = len(analysis.estimate.stamp_ns)
    threshold_rows = (
        len(range(0, int(analysis.estimate.stamp_ns[-1] - analysis.estimate.stamp_ns[0]), 10**8)) + 1
    )
    few = {"/vsfs/events": len(analysis.events), "/vsfs/steps": len(analysis.steps),
           "/vsfs/slip_threshold": threshold_rows}  # fmt: skip
    assert counts == {t: few.get(t, n) for t in TOPICS if few.get(t, n)}  # (no count for 0 messages)


def test_mcap_ros2_support_decodes_the_values(written: Path, analysis: Analysis, signals: Signals) -> None:
    e = analysis.estimate
    got = _decoded(written)
    for topic, want in (
        ("/vsfs/slip/left", e.slip_left),
        ("/vsfs/estimated/right", e.est_right),
        ("/vsfs/external_force", e.ext_force),
    ):
        stamps = np.array([t for t, _ in got[topic]])
        np.testing.assert_array_equal(stamps, e.stamp_ns)
        np.testing.assert_array_equal(
            np.array([[m.wrench.force.x, m.wrench.force.y] for _, m in got[topic]]), want
        )
    meas = got["/vsfs/measured/left"]
    np.testing.assert_array_equal([m.wrench.force.z for _, m in meas], signals.left_force[:, 2])
    np.testing.assert_array_equal([[m.point.x, m.point.y] for _, m in got["/vsfs/zmp"]], e.zmp)
    contact = got["/vsfs/contact"]
    np.testing.assert_array_equal([[m.left, m.right] for _, m in contact], e.contact)
    np.testing.assert_array_equal([m.phase for _, m in contact], e.phase)
    events = got["/vsfs/events"]
    assert [(m.leg, t, m.peak_force) for t, m in events] == [
        (ev.leg, ev.start_ns, ev.peak_n) for ev in analysis.events
    ]
    assert events[0][1].end.sec * 10**9 + events[0][1].end.nanosec == analysis.events[0].end_ns


def test_rosbags_anyreader_decodes_the_values(written: Path, analysis: Analysis) -> None:
    e = analysis.estimate
    with AnyReader([written]) as reader:
        by_topic: dict[str, list] = {}
        for conn, t, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    assert set(by_topic) == {t for t in TOPICS if t != "/vsfs/steps" or analysis.steps}
    com = by_topic["/vsfs/com"]
    np.testing.assert_array_equal([[m.point.x, m.point.y] for _, m in com], e.com)
    assert {m.point.z for _, m in com} == {0.8}
    slip = by_topic["/vsfs/slip/right"]
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in slip] == e.stamp_ns.tolist()
    np.testing.assert_array_equal([[m.wrench.force.x, m.wrench.force.y] for _, m in slip], e.slip_right)
    contact = by_topic["/vsfs/contact"]
    np.testing.assert_array_equal([[m.slip_left, m.slip_right] for _, m in contact], e.slipping)
    np.testing.assert_array_equal([m.alpha for _, m in contact], e.alpha)
    assert contact[0][1].FLIGHT == 3


def test_messages_are_in_log_time_order_in_the_file(written: Path) -> None:
    with open(written, "rb") as f:
        times = [
            m.log_time
            for _, c, m in make_reader(f).iter_messages(log_time_order=False)
            if c.topic not in ("/vsfs/events", "/vsfs/slip_threshold")
        ]  # the few events and threshold levels have chunks of their own
    assert times == sorted(times)
    assert min(times) > 0


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_compression_choices(tmp_path: Path, compression: str, gait_factory) -> None:
    analysis, _ = gait_factory(300)
    [path] = mcap_writer.write(OutputJob(analysis, tmp_path, "a", compression=compression))
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        assert {c.compression for c in summary.chunk_indexes} == {
            "" if compression == "none" else compression
        }
        # per grid step: the per-step topics; then the events, the stances, and the threshold every
        # 100 ms and at the end
        levels = len(range(0, int(analysis.estimate.stamp_ns[-1] - analysis.estimate.stamp_ns[0]), 10**8)) + 1
        per_step = len(TOPICS - FEW - {"/vsfs/slip_threshold"})
        n_few = len(analysis.events) + len(analysis.steps) + levels
        assert sum(1 for _ in reader.iter_messages()) == per_step * 300 + n_few


def test_unknown_compression_is_refused(tmp_path: Path, analysis: Analysis) -> None:
    with pytest.raises(ValueError, match="zstd, lz4, none"):
        mcap_writer.write(OutputJob(analysis, tmp_path, "a", compression="gzip"))
    assert list(tmp_path.iterdir()) == []


def test_zero_based_stamps_are_shifted_never_zero(tmp_path: Path, gait_factory) -> None:
    analysis, _ = gait_factory(200)
    e = analysis.estimate
    zero = replace(analysis, estimate=replace(e, stamp_ns=e.stamp_ns - e.stamp_ns[0]), events=())
    [path] = mcap_writer.write(OutputJob(zero, tmp_path, "z"))
    with open(path, "rb") as f:
        reader = make_reader(f)
        times = [m.log_time for _, _, m in reader.iter_messages()]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert min(times) == 1
    assert meta["vsfs"]["stamp_offset_ns"] == "1"


def test_stamps_past_a_ros_time_s_int32_seconds_are_refused_in_one_line(tmp_path: Path, gait_factory) -> None:
    """A log stamped past 2038-01-19 (2^31 s): a ROS 2 Time cannot hold it. The bulk layout wrapped its
    seconds silently and the steps' serializer failed with struct.error; now one error, nothing left."""
    from vsfs_cli.errors import InputError

    analysis, _ = gait_factory(200)
    e = analysis.estimate
    late = replace(analysis, estimate=replace(e, stamp_ns=e.stamp_ns - e.stamp_ns[0] + 2**31 * 10**9))
    with pytest.raises(InputError, match=r"2\^31 s \(2038-01-19\).*--format csv,rrd") as err:
        mcap_writer.write(OutputJob(late, tmp_path, "late"))
    assert "\n" not in str(err.value)
    assert list(tmp_path.iterdir()) == []
    just_in = replace(analysis, estimate=replace(e, stamp_ns=e.stamp_ns - e.stamp_ns[-1] + 2**31 * 10**9 - 1))
    assert mcap_writer.write(OutputJob(replace(just_in, events=(), steps=()), tmp_path, "in"))


def test_include_input_copies_an_mcap_input_as_is(tmp_path: Path, analysis: Analysis) -> None:
    from mcap.writer import Writer

    src = tmp_path / "in.mcap"
    with open(src, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2")
        sid = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        cid = w.register_channel("/chatter", "cdr", sid, {"k": "v"})
        for i in range(50):
            w.add_message(
                cid,
                log_time=1_700_000_000_000_000_000 + i,
                publish_time=5 + i,
                sequence=i,
                data=b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00",
            )
        w.add_metadata("robot", {"mass": "60"})
        w.finish()
    [out] = mcap_writer.write(OutputJob(analysis, tmp_path, "in", log_path=src, include_input=True))
    with open(out, "rb") as f:
        reader = make_reader(f)
        copied = [
            (c.topic, c.metadata, s.name, m.sequence, m.log_time, m.publish_time, m.data)
            for s, c, m in reader.iter_messages()
            if c.topic == "/chatter"
        ]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        summary = reader.get_summary()
    assert len(copied) == 50
    assert copied[3] == (
        "/chatter",
        {"k": "v"},
        "std_msgs/msg/String",
        3,
        1_700_000_000_000_000_003,
        8,
        b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00",
    )
    assert meta["robot"] == {"mass": "60"}
    # the estimates' topics are there too (their values: the decode tests above)
    assert summary is not None
    assert {c.topic for c in summary.channels.values()} >= TOPICS | {"/chatter"}


def test_include_input_serializes_decoded_channels(tmp_path: Path, analysis: Analysis) -> None:
    n = 20
    t = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000
    ramp = np.linspace(0, 1, n)
    raw = RawLog(
        "walk.csv",
        {
            "imu": Channel("imu", "csv", t, t + 7, {"ax": ramp, "ay": -ramp, "az": 9.8 + ramp}),
            "left": Channel("/left_foot/wrench", "csv", t, t, {"fx": ramp, "fy": ramp, "fz": 300 + ramp}),
            "zmp": Channel("zmp", "csv", t, t, {"x": ramp, "y": -ramp}),
        },
    )
    [out] = mcap_writer.write(OutputJob(analysis, tmp_path, "walk", raw=raw, include_input=True))
    with AnyReader([out]) as reader:
        got: dict[str, list] = {}
        for conn, stamp, data in reader.messages():
            if not conn.topic.startswith("/vsfs"):
                got.setdefault(conn.topic, []).append(
                    (conn.msgtype, stamp, reader.deserialize(data, conn.msgtype))
                )
    assert set(got) == {"/input/imu", "/left_foot/wrench", "/input/zmp"}
    imu = got["/input/imu"]
    assert imu[0][0] == "sensor_msgs/msg/Imu"
    assert [s for _, s, _ in imu] == (t + 7).tolist()
    np.testing.assert_array_equal([m.linear_acceleration.z for _, _, m in imu], 9.8 + ramp)
    assert imu[0][2].orientation_covariance[0] == -1.0
    np.testing.assert_array_equal([m.wrench.force.z for _, _, m in got["/left_foot/wrench"]], 300 + ramp)
    np.testing.assert_array_equal([m.point.y for _, _, m in got["/input/zmp"]], -ramp)


@pytest.mark.slow  # speed is measured by benchmarks; run with -m slow
def test_300k_steps_write_within_budget(tmp_path: Path, gait_factory, budget) -> None:
    """A 5-minute 1 kHz log: 300k steps x 10 topics must add at most 2 s."""
    analysis, signals = gait_factory(300_000)
    job = OutputJob(analysis, tmp_path, "big", signals=signals)
    elapsed = budget(lambda: mcap_writer.write(job), 2.0, "mcap 300k steps")
    assert elapsed <= 2.0


def _traced_peak(job: OutputJob) -> int:
    import tracemalloc

    tracemalloc.start()
    try:
        mcap_writer.write(job)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_the_writers_memory_per_row_is_not_a_dozen_vector_columns(
    tmp_path: Path, gait_factory, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The per-step vectors are laid out a chunk of rows at a time (cdr.Planar): building each
    series' (N, 3) column first cost 12-15 of them (280-365 bytes a row; +0.6 GB on an hour's grid),
    now about 4 (the scalars' own columns). The slope between two lengths leaves fixed costs out."""
    monkeypatch.setattr(mcap_writer, "CHUNK_BYTES", 1 << 16)  # a chunk's buffer well below the columns
    peaks = []
    for n in (10_000, 30_000):
        analysis, signals = gait_factory(n)
        peaks.append(_traced_peak(OutputJob(analysis, tmp_path / str(n), "walk", signals=signals)))
    per_row = (peaks[1] - peaks[0]) / 20_000
    assert per_row < 8 * 24, per_row  # 8 columns of (N, 3) float64
