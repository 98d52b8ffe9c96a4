"""The simulator is the project's ground truth: check its physics, its sensors and its files."""

from __future__ import annotations

import itertools
import math
import os
import stat
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vsfs_cli.errors import ConfigError
from vsfs_cli.model.signals import GRAVITY
from vsfs_cli.sim.gait import FORCE_LSB, GaitSpec, InjectedSlip, default_slips, parse_slip
from vsfs_cli.sim.lipm import Simulation, gait_phases, quat_matrix, simulate
from vsfs_cli.sim.logfiles import CSV_COLUMNS, EVENT_COLUMNS, TRUTH_COLUMNS, write_simulation

# Two steps keep the suite fast; the physics does not depend on the number of steps.
SHORT = GaitSpec(steps=2, seed=11)
LEFT_SLIP = InjectedSlip(leg="left", start_s=3.0, duration_s=0.2, force_n=40.0, direction_deg=0.0)


@pytest.fixture(scope="module")
def sim() -> Simulation:
    return simulate(replace(SHORT, slips=(LEFT_SLIP,)))


def omega2(spec: GaitSpec) -> float:
    return GRAVITY / spec.com_height


# --- the gait --------------------------------------------------------------------------------


def test_com_satisfies_the_lipm_on_the_truth_grid(sim: Simulation) -> None:
    tr, h = sim.truth, 1e-3
    assert np.all(np.diff(tr.stamp_ns) == 1_000_000)
    np.testing.assert_allclose(tr.com_acc, omega2(sim.spec) * (tr.com - tr.zmp), atol=1e-12)
    # The CoM itself: its second difference is c̈ up to the discretisation error at ZMP kinks.
    second = (tr.com[2:] - 2 * tr.com[1:-1] + tr.com[:-2]) / h**2
    assert np.max(np.abs(second - tr.com_acc[1:-1])) < 1e-3
    np.testing.assert_allclose(np.gradient(tr.com, h, axis=0)[1:-1], tr.com_vel[1:-1], atol=1e-5)


def test_com_is_bounded_and_stands_still_at_both_ends(sim: Simulation) -> None:
    tr = sim.truth
    assert np.max(np.linalg.norm(tr.com - tr.zmp, axis=1)) < 0.05
    for rows in (slice(0, 300), slice(-300, None)):
        assert np.max(np.abs(tr.com[rows] - tr.zmp[rows])) < 5e-4
        assert np.max(np.abs(tr.com_acc[rows])) < 5e-3
        assert np.max(np.abs(tr.com_vel[rows])) < 5e-3
    np.testing.assert_allclose(tr.com[[0, -1]], tr.zmp[[0, -1]], atol=1e-12)
    # It walks forward: steps − 1 step lengths, feet side by side at the end.
    np.testing.assert_allclose(tr.com[-1], [(sim.spec.steps - 1) * sim.spec.step_length, 0.0], atol=1e-9)


def test_forces_add_up_to_the_lipm(sim: Simulation) -> None:
    tr, m = sim.truth, sim.spec.mass
    np.testing.assert_allclose(tr.applied_left + tr.applied_right, m * tr.com_acc, atol=1e-9)
    np.testing.assert_allclose(tr.fz.sum(axis=1), m * GRAVITY, rtol=1e-12)
    # A foot in the air carries nothing; in single support the stance foot carries everything.
    for i, applied in enumerate((tr.applied_left, tr.applied_right)):
        off = ~tr.contact[:, i]
        assert off.any()
        assert np.all(tr.fz[off, i] == 0)
        assert np.all(applied[off] == 0)
        np.testing.assert_allclose(tr.fz[off, 1 - i], m * GRAVITY)
    # Horizontal split in proportion to the vertical forces (the simulator's truth convention).
    share = tr.fz[:, 0] / (m * GRAVITY)
    np.testing.assert_allclose(tr.applied_left, share[:, None] * m * tr.com_acc, atol=1e-9)


def test_zmp_is_the_load_weighted_mean_of_the_feet(sim: Simulation) -> None:
    tr = sim.truth
    w = tr.fz / tr.fz.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(w[:, :1] * tr.foot_left + w[:, 1:] * tr.foot_right, tr.zmp, atol=1e-9)


def test_gait_phases_tile_the_walk_and_match_the_contacts(sim: Simulation) -> None:
    phases = gait_phases(sim.spec)
    assert phases[0].start_s == 0.0
    assert phases[-1].end_s == pytest.approx(sim.spec.duration_s)
    assert all(a.end_s == pytest.approx(b.start_s) for a, b in itertools.pairwise(phases))
    singles = [p.kind for p in phases if p.kind in ("left", "right")]
    assert singles == ["right", "left"][: sim.spec.steps]  # the left foot lifts first
    t = sim.truth.time_s
    for p in phases:
        rows = (t > p.start_s + 1e-4) & (t < p.end_s - 1e-4)
        want = {"stand": (True, True), "double": (True, True), "left": (True, False), "right": (False, True)}
        assert np.all(sim.truth.contact[rows] == want[p.kind]), p


# --- slips -----------------------------------------------------------------------------------


@pytest.mark.parametrize("heading_deg", [0.0, 30.0])
@pytest.mark.parametrize("direction_deg", [0.0, 90.0])
def test_a_left_slip_changes_only_the_left_force_along_its_direction(
    heading_deg: float, direction_deg: float
) -> None:
    slip = replace(LEFT_SLIP, direction_deg=direction_deg)
    clean = simulate(replace(SHORT, heading_deg=heading_deg))
    slipping = simulate(replace(SHORT, heading_deg=heading_deg, slips=(slip,)))
    # Same seed: the same noise and clocks, so the logs differ only by the slip.
    for role in ("imu", "right", "zmp"):
        for name, values in clean.channels[role].fields.items():
            np.testing.assert_array_equal(slipping.channels[role].fields[name], values, err_msg=role + name)
    left_a, left_b = clean.channels["left"], slipping.channels["left"]
    np.testing.assert_array_equal(left_a.header_ns, left_b.header_ns)
    np.testing.assert_array_equal(left_a.fields["fz"], left_b.fields["fz"])
    diff = np.column_stack([left_b.fields[k] - left_a.fields[k] for k in ("fx", "fy")])
    t = (left_a.header_ns - clean.spec.start_ns) / 1e9
    plateau = (t > slip.start_s + slip.rise_s + 0.002) & (t < slip.end_s - slip.rise_s - 0.002)
    outside = (t < slip.start_s) | (t > slip.end_s)
    angle = math.radians(heading_deg + direction_deg)
    want = -slip.force_n * np.array([math.cos(angle), math.sin(angle)])  # measured = applied − slip
    np.testing.assert_allclose(diff[plateau], np.broadcast_to(want, diff[plateau].shape), atol=FORCE_LSB)
    assert np.all(np.abs(diff[outside]) <= FORCE_LSB)
    # The truth says the same.
    tr = slipping.truth
    k = round((slip.start_s + slip.duration_s / 2) * 1000)
    np.testing.assert_allclose(tr.slip_left[k], -want, atol=1e-9)
    assert not np.any(tr.slip_right)


def test_slip_events_are_listed_in_the_truth(sim: Simulation) -> None:
    (event,) = sim.events
    assert event.leg == "left"
    assert event.peak_n == 40.0
    assert event.start_ns == sim.spec.start_ns + 3_000_000_000
    assert event.end_ns == sim.spec.start_ns + 3_200_000_000
    peak = np.max(np.linalg.norm(sim.truth.slip_left, axis=1))
    assert peak == pytest.approx(40.0)


def test_a_slip_outside_stance_is_refused_with_the_stance_periods() -> None:
    plan = simulate(SHORT).stance["left"]
    swing_start = plan[0][1]  # the left foot lifts first
    bad = InjectedSlip("left", swing_start + 0.1, 0.2, 40.0)
    with pytest.raises(ConfigError, match=r"not within a stance of the left leg.*0\.000–2\.000"):
        simulate(replace(SHORT, slips=(bad,)))
    with pytest.raises(ConfigError, match="stance"):
        simulate(replace(SHORT, slips=(InjectedSlip("right", 100.0, 0.2, 40.0),)))


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("left:4.2:0.2:40", InjectedSlip("left", 4.2, 0.2, 40.0, 0.0)),
        (" Right:3:0.25:35:90 ", InjectedSlip("right", 3.0, 0.25, 35.0, 90.0)),
        ("left:1.5:0.1:25:-45", InjectedSlip("left", 1.5, 0.1, 25.0, -45.0)),
    ],
)
def test_parse_slip_accepts_good_text(text: str, want: InjectedSlip) -> None:
    assert parse_slip(text) == want


@pytest.mark.parametrize(
    "text",
    ["", "left", "left:1:0.2", "centre:1:0.2:40", "left:a:0.2:40", "left:1:0.2:40:90:1", "left:1:0:40",
     "left:1:0.2:-40", "left:-1:0.2:40", "left:1:0.2:nan", "left:1:0.01:40"],
)  # fmt: skip
def test_parse_slip_refuses_bad_text_in_one_line(text: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_slip(text)
    assert "\n" not in str(info.value)


# --- sensors ---------------------------------------------------------------------------------


@pytest.mark.parametrize("heading_deg", [0.0, 30.0])
def test_imu_specific_force_rotated_to_world_is_the_true_acceleration(heading_deg: float) -> None:
    bias = np.array([0.08, -0.06, 0.02])
    s = simulate(replace(SHORT, heading_deg=heading_deg, imu_bias=tuple(bias)))
    imu, tr = s.channels["imu"], s.truth
    f = np.column_stack([imu.fields[k] for k in ("ax", "ay", "az")])
    q = np.column_stack([imu.fields[k] for k in ("qw", "qx", "qy", "qz")])
    rot = quat_matrix(q)
    a = np.einsum("nij,nj->ni", rot, f) - [0.0, 0.0, GRAVITY]
    t, grid = (imu.header_ns - tr.stamp_ns[0]).astype(float), (tr.stamp_ns - tr.stamp_ns[0]).astype(float)
    truth = np.column_stack([np.interp(t, grid, tr.com_acc[:, i]) for i in (0, 1)])
    resid = a - np.column_stack([truth, np.zeros(len(t))]) - rot @ bias
    assert np.all(np.abs(resid.mean(axis=0)) < 3e-3)
    np.testing.assert_allclose(resid.std(axis=0), s.spec.imu_noise, rtol=0.1)
    # The trunk sways, so the IMU frame is not the world frame; its yaw is the heading.
    tilt = np.degrees(np.arccos(np.clip(rot[:, 2, 2], -1, 1)))
    assert 0.3 < tilt.max() < 2.0
    yaw = np.degrees(np.arctan2(rot[:, 1, 0], rot[:, 0, 0]))
    np.testing.assert_allclose(yaw, heading_deg, atol=0.1)


def test_channel_clocks_are_realistic(sim: Simulation) -> None:
    rates = {"imu": 1000.0, "left": 1000.0, "right": 1000.0, "zmp": 500.0}
    for role, ch in sim.channels.items():
        assert set(ch.fields) >= {"fx", "fy", "fz"} or role in ("imu", "zmp")
        dt = np.diff(ch.header_ns)
        assert np.all(dt > 0)
        assert np.all(np.diff(ch.log_ns) > 0)
        assert np.median(dt) == pytest.approx(1e9 / rates[role], rel=1e-3)
        assert 5_000 < np.std(dt) < 60_000  # stamp jitter, ~20 µs
        delay = ch.log_ns - ch.header_ns
        assert delay.min() >= 200_000
        assert delay.max() <= 2_100_000
        assert sim.spec.start_ns <= ch.header_ns[0] <= sim.spec.start_ns + 2_100_000
        assert ch.header_ns[-1] <= sim.truth.stamp_ns[-1]
    starts = {int(ch.header_ns[0]) for ch in sim.channels.values()}
    assert len(starts) == len(sim.channels)  # each channel starts at its own offset


def test_same_seed_same_log_other_seed_other_noise() -> None:
    a, b, c = simulate(SHORT), simulate(SHORT), simulate(replace(SHORT, seed=12))
    for role in a.channels:
        np.testing.assert_array_equal(a.channels[role].header_ns, b.channels[role].header_ns)
        np.testing.assert_array_equal(a.channels[role].log_ns, b.channels[role].log_ns)
        for name in a.channels[role].fields:
            np.testing.assert_array_equal(a.channels[role].fields[name], b.channels[role].fields[name])
    assert not np.array_equal(a.channels["imu"].fields["ax"][:100], c.channels["imu"].fields["ax"][:100])
    np.testing.assert_array_equal(a.truth.com, c.truth.com)  # the noise changes, the walk does not


def test_bad_gait_parameters_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="mass"):
        GaitSpec(mass=0.0)
    with pytest.raises(ConfigError, match="steps"):
        GaitSpec(steps=0)
    with pytest.raises(ConfigError, match="start_ns"):
        GaitSpec(start_ns=1_765_000_000_000_000_001)


# --- files -----------------------------------------------------------------------------------


def test_mcap_is_a_readable_ros2_log(tmp_path: Path, sim: Simulation) -> None:
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore

    paths = write_simulation(sim, tmp_path / "walk.mcap")
    assert [p.name for p in paths] == ["walk.mcap", "walk.truth.csv", "walk.truth_events.csv", "vsfs.toml"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)  # no temp files
    store = get_typestore(Stores.ROS2_HUMBLE)
    seen: dict[str, list[object]] = {}
    with (tmp_path / "walk.mcap").open("rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        assert {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()} == {
            "/imu/data": "sensor_msgs/msg/Imu",
            "/left_foot/wrench": "geometry_msgs/msg/WrenchStamped",
            "/right_foot/wrench": "geometry_msgs/msg/WrenchStamped",
            "/zmp": "geometry_msgs/msg/PointStamped",
        }
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert all(c.compression == "zstd" for c in summary.chunk_indexes)
        for schema, channel, message in reader.iter_messages():
            assert message.log_time > 0
            assert message.publish_time == message.log_time
            msg = store.deserialize_cdr(message.data, schema.name)
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            assert 0 < stamp < message.log_time
            seen.setdefault(channel.topic, []).append((stamp, message.log_time, msg))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert metadata["vsfs"] == {"mass": "114", "com_height": "0.8"}
    imu = sim.channels["imu"]
    assert [s for s, _, _ in seen["/imu/data"]] == imu.header_ns.tolist()
    assert [t for _, t, _ in seen["/imu/data"]] == imu.log_ns.tolist()
    first = seen["/imu/data"][0][2]
    assert first.linear_acceleration.z == imu.fields["az"][0]
    assert first.orientation.w == imu.fields["qw"][0]
    left = seen["/left_foot/wrench"]
    assert left[0][2].header.frame_id == "world"
    np.testing.assert_array_equal([m.wrench.force.x for _, _, m in left], sim.channels["left"].fields["fx"])
    assert len(seen["/zmp"]) == len(sim.channels["zmp"])
    # mcap-ros2-support decodes it too (the schemas are complete ros2msg text).
    decoder = pytest.importorskip("mcap_ros2.decoder")
    with (tmp_path / "walk.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[decoder.DecoderFactory()])
        decoded = reader.iter_decoded_messages(topics=["/imu/data", "/zmp"])
        topics = {channel.topic: msg for _, channel, _, msg in itertools.islice(decoded, 20)}
    assert topics["/zmp"].header.stamp.sec > 1_700_000_000
    assert topics["/imu/data"].linear_acceleration.z == pytest.approx(GRAVITY, abs=0.2)


def test_csv_has_the_design_columns_on_the_imu_times(tmp_path: Path, sim: Simulation) -> None:
    import pandas as pd

    write_simulation(sim, tmp_path / "walk.csv")
    df = pd.read_csv(tmp_path / "walk.csv")
    assert tuple(df.columns) == CSV_COLUMNS
    assert CSV_COLUMNS == (
        "stamp_ns", "imu_ax", "imu_ay", "imu_az", "imu_qw", "imu_qx", "imu_qy", "imu_qz",
        "left_fx", "left_fy", "left_fz", "left_tx", "left_ty", "left_tz",
        "right_fx", "right_fy", "right_fz", "right_tx", "right_ty", "right_tz", "zmp_x", "zmp_y",
    )  # fmt: skip
    imu = sim.channels["imu"]
    assert df["stamp_ns"].dtype == np.int64
    np.testing.assert_array_equal(df["stamp_ns"].to_numpy(), imu.header_ns)
    np.testing.assert_allclose(df["imu_az"], imu.fields["az"], atol=5e-4)
    left = sim.channels["left"]
    np.testing.assert_allclose(
        df["left_fz"], np.interp(imu.header_ns, left.header_ns, left.fields["fz"]), atol=0.051
    )


def test_truth_files_and_config_beside_the_log(tmp_path: Path, sim: Simulation) -> None:
    import pandas as pd

    text = f"# mine\n[robot]\nmass = {sim.spec.mass}\ncom_height = {sim.spec.com_height}\n"
    (tmp_path / "vsfs.toml").write_text(text)
    paths = write_simulation(sim, tmp_path / "walk.csv")
    assert [p.name for p in paths] == ["walk.csv", "walk.truth.csv", "walk.truth_events.csv"]
    assert (tmp_path / "vsfs.toml").read_text() == text  # an existing config that agrees is left alone
    umask = os.umask(0)
    os.umask(umask)
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask for p in paths)  # not mkstemp's 0600
    truth = pd.read_csv(tmp_path / "walk.truth.csv")
    assert tuple(truth.columns) == TRUTH_COLUMNS
    assert len(truth) == len(sim.truth)
    np.testing.assert_array_equal(truth["stamp_ns"].to_numpy(), sim.truth.stamp_ns)
    np.testing.assert_allclose(truth["slip_left_x"], sim.truth.slip_left[:, 0], atol=0.051)
    np.testing.assert_allclose(truth["com_y"], sim.truth.com[:, 1], atol=1e-5)
    assert set(truth["contact_left"]) == {0, 1}
    events = pd.read_csv(tmp_path / "walk.truth_events.csv")
    assert tuple(events.columns) == EVENT_COLUMNS
    row = events.iloc[0]
    assert row["leg"] == "left"
    assert row["start_stamp_ns"] == sim.events[0].start_ns
    assert row["duration_s"] == pytest.approx(0.2)
    assert row["peak_slip_n"] == pytest.approx(40.0)


def test_vsfs_toml_is_written_when_missing(tmp_path: Path) -> None:
    import tomllib

    write_simulation(simulate(SHORT), tmp_path / "clean.csv")
    robot = tomllib.loads((tmp_path / "vsfs.toml").read_text())["robot"]
    assert robot == {"mass": 114.0, "com_height": 0.8}
    events = (tmp_path / "clean.truth_events.csv").read_text().splitlines()
    assert events == [",".join(EVENT_COLUMNS)]


def test_the_written_vsfs_toml_gives_the_sensors_height_above_the_soles(tmp_path: Path) -> None:
    """A log whose /tf_static puts the F/T sensors above the soles: its vsfs.toml says how high, so
    the analysis takes the CoP from the right point and has nothing to warn about (align/sensor_height)."""
    import tomllib

    import vsfs_cli

    spec = replace(SHORT, publish_zmp=False, publish_tf=True, ft_height=0.1, wrench_frame="foot")
    log = write_simulation(simulate(spec), tmp_path / "walk.mcap")[0]
    robot = tomllib.loads((tmp_path / "vsfs.toml").read_text())["robot"]
    assert robot == {"mass": 114.0, "com_height": 0.8, "ft_sensor_height": 0.1}
    assert not [w for w in vsfs_cli.analyze(log).warnings if "ft_sensor_height" in w]


def test_unknown_suffix_is_a_config_error(tmp_path: Path, sim: Simulation) -> None:
    with pytest.raises(ConfigError, match=r"\.mcap"):
        write_simulation(sim, tmp_path / "walk.txt")
    assert list(tmp_path.iterdir()) == []


def test_a_vsfs_toml_that_disagrees_with_the_simulated_robot_is_refused(
    tmp_path: Path, sim: Simulation
) -> None:
    """Issue 14, item 2: never leave a config that disagrees with the log just written."""
    (tmp_path / "vsfs.toml").write_text("[robot]\nmass = 99.0\ncom_height = 0.7\n")
    with pytest.raises(ConfigError, match=r"vsfs.toml sets \[robot\] mass 99 \(the simulation: 114\)"):
        write_simulation(sim, tmp_path / "walk.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vsfs.toml"]  # nothing written


def test_default_slips_lie_in_single_support() -> None:
    """`vsfs simulate`'s slips without --slip: 20 % into each single support, half of it long, 4 % of
    the weight; forward in the first two steps, sideways in the next two."""
    spec = GaitSpec(mass=114.0, steps=4, stand_start=2.0, double_support=0.9, single_support=0.6)
    assert default_slips(spec) == (
        InjectedSlip("right", 3.02, 0.3, 45.0, 0.0),
        InjectedSlip("left", 4.52, 0.3, 45.0, 0.0),
        InjectedSlip("right", 6.02, 0.3, 45.0, 90.0),
        InjectedSlip("left", 7.52, 0.3, 45.0, 90.0),
    )


@pytest.mark.parametrize("steps", [1, 2, 5])
def test_default_slips_accepted_by_simulator(steps: int) -> None:
    spec = replace(GaitSpec(), steps=steps, imu_rate=200.0, ft_rate=200.0, zmp_rate=100.0)
    assert len(default_slips(spec)) == min(steps, 4)
    simulate(replace(spec, slips=default_slips(spec)))  # raises if a slip is outside a stance
