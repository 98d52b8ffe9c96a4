"""The physics bench's simulation: it walks, it slides where the ice is, and its truth files agree with
what MuJoCo simulated. One short case runs by default; every scenario runs with -m slow."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("mujoco")

from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers import read_log
from vsfs_cli.sim.physics import PatchSpec, PhysicsSimulation, Scenario, simulate_physics, write_physics
from vsfs_cli.sim.physics.scenarios import load_scenarios
from vsfs_cli.sim.physics.truth import SLIP_SPEED

# The right foot stands on ice (mu 0.03) through the first single support, [3.0, 3.6] s; the left foot
# lands at 3.6 s (a little early: the slide carried it) and skids, which is a real slip too.
SHORT = Scenario(name="short_patch", steps=2, patches=(PatchSpec(mu=0.03, stance=-1),), seed=4)
FIRST_SS = (3.0, 3.55)


@pytest.fixture(scope="module")
def sim() -> PhysicsSimulation:
    return simulate_physics(SHORT)


@pytest.fixture(scope="module")
def files(sim: PhysicsSimulation, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("physics")
    write_physics(sim, folder / "short.mcap")
    return folder


def test_walks_and_the_iced_foot_slides_in_single_support(sim: PhysicsSimulation) -> None:
    assert not sim.record.fell
    first = [e for e in sim.events if FIRST_SS[0] - 0.05 <= e.start / 1000 < FIRST_SS[1]]
    assert first, "no slip in the first single support"
    assert {e.leg for e in first} == {"right"}  # the foot on the ice, not the swing foot
    assert sum(e.distance for e in first) > 0.02
    assert all(e.phase == "single" for e in first)


def test_slip_distance_is_the_soles_displacement(sim: PhysicsSimulation) -> None:
    """∫ contact-point velocity over an event ≈ how far the sole really moved (a check of axes and sign)."""
    rec = sim.record
    for e in (e for e in sim.events if e.distance > 0.01):
        i = 0 if e.leg == "left" else 1
        travelled = rec.point_vel[i, e.start : e.end, :2].sum(axis=0) / 1000
        moved = rec.sole[i, e.end - 1, :2] - rec.sole[i, e.start, :2]
        # Not exact: the sole centre also moves when the foot yaws about its centre of pressure.
        np.testing.assert_allclose(travelled, moved, atol=0.005 + 0.3 * np.linalg.norm(moved))
        cosine = travelled @ moved / (np.linalg.norm(travelled) * np.linalg.norm(moved))
        assert cosine > 0.9  # same direction: no sign or axis mix-up


def test_ground_forces_carry_the_weight(sim: PhysicsSimulation) -> None:
    rec = sim.record
    weight = rec.mass * 9.806
    standing = slice(100, 500)
    assert rec.grf[:, standing, 2].sum(axis=0).mean() == pytest.approx(weight, rel=0.01)
    # The ankle sensors sit above the feet: they miss the feet's own weight (2 x 1.5 kg at 60 kg).
    feet = 2 * 1.5 * rec.mass / 60 * 9.806
    assert rec.force[:, standing, 2].sum(axis=0).mean() == pytest.approx(weight - feet, rel=0.01)


def test_truth_csv_agrees_with_the_simulation(sim: PhysicsSimulation, files: Path) -> None:
    table = pd.read_csv(files / "short.truth.csv")
    rec = sim.record
    assert len(table) == len(rec)
    assert (table["stamp_ns"].to_numpy() == sim.stamp_ns).all()
    for i, leg in enumerate(("left", "right")):
        assert (table[f"contact_{leg}"].to_numpy() == rec.contact[:, i]).all()
        speed = np.hypot(table[f"vel_{leg}_x"], table[f"vel_{leg}_y"]).to_numpy()
        label = table[f"slip_{leg}"].to_numpy().astype(bool)
        expected = (table[f"contact_{leg}"].to_numpy() == 1) & (speed > SLIP_SPEED)
        borderline = np.abs(speed - SLIP_SPEED) < 2e-4  # the CSV's 4 decimals
        assert (label == expected)[~borderline].all()
        np.testing.assert_allclose(table[f"grf_{leg}_z"], rec.grf[i, :, 2], atol=0.05)
        np.testing.assert_allclose(table[f"sole_{leg}_x"], rec.sole[i, :, 0], atol=1e-5)
    np.testing.assert_allclose(table[["com_x", "com_y", "com_z"]], rec.com, atol=1e-5)


def test_truth_events_agree_with_the_labels(sim: PhysicsSimulation, files: Path) -> None:
    table = pd.read_csv(files / "short.truth.csv")
    events = pd.read_csv(files / "short.truth_events.csv")
    assert len(events) == len(sim.events) > 0
    for row in events.itertuples():
        rows = (table["stamp_ns"] >= row.start_stamp_ns) & (table["stamp_ns"] < row.end_stamp_ns)
        inside = table[rows]
        sliding = inside[f"slip_{row.leg}"] == 1
        assert inside[f"slip_{row.leg}"].iloc[0] == 1
        assert inside[f"slip_{row.leg}"].iloc[-1] == 1
        assert (inside[f"speed_{row.leg}"][sliding].sum() / 1000) == pytest.approx(row.distance_m, abs=1e-3)
        assert inside[f"speed_{row.leg}"].max() == pytest.approx(row.peak_speed_mps, abs=1e-3)


def test_the_log_reads_back_with_its_frames(sim: PhysicsSimulation, files: Path) -> None:
    raw = read_log(files / "short.mcap", ChannelParams())
    assert set(raw.channels) == {"imu", "left", "right", "zmp"}
    assert raw.channels["left"].frame_id == "l_foot"
    assert raw.channels["right"].frame_id == "r_foot"
    np.testing.assert_allclose(raw.channels["left"].fields["fz"], sim.channels["left"].fields["fz"])
    assert raw.metadata["mass"] == "60"
    assert raw.transforms is not None
    tf = raw.transforms
    edges = set(zip(tf.names(tf.parent), tf.names(tf.child), strict=True))
    assert edges == {("odom", "base_link"), ("base_link", "l_foot"), ("base_link", "r_foot"),
                     ("base_link", "imu_link")}  # fmt: skip
    toml = (files / "vsfs.toml").read_text()
    assert "ft_sensor_height = 0.04" in toml


def test_leg_odometry_is_fooled_by_the_slide(sim: PhysicsSimulation) -> None:
    """The log's odom -> base_link is the robot's own estimate, not the truth: a slide moves the robot
    while the estimator believes the stance foot stood still."""
    drift = np.linalg.norm(sim.odom[:, :2] - sim.record.base_pos[:, :2], axis=1)
    assert drift[2900] < 0.005  # before the first single support: right
    slid = sum(e.distance for e in sim.events)
    assert drift[-1] > 0.5 * min(slid, 0.03)


@pytest.mark.slow
def test_clean_walk_does_not_fall_or_slip() -> None:
    sim = simulate_physics(load_scenarios()["clean"])
    assert not sim.record.fell
    assert sim.events == ()
    # It walked: the CoM advanced by the plan's length (7 x 0.15 m) within 5 cm.
    assert sim.record.com[-1, 0] - sim.record.com[0, 0] == pytest.approx(1.05, abs=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(load_scenarios()))
def test_every_scenario_does_what_it_says(name: str) -> None:
    scn = load_scenarios()[name]
    sim = simulate_physics(scn)
    assert not sim.record.fell
    # Truth contacts are ground contacts: their centre of pressure lies on the floor or a 1 mm patch.
    # In the fast gait the swing toe clips the stance foot; that contact once counted as a slip.
    rec = sim.record
    assert np.abs(rec.cop[:, :, 2][rec.contact.T > 0]).max() < 0.002
    if scn.expect_slip and "micro" in scn.tags:  # creeps: a few mm each, never a slide
        assert sim.events
        assert max(e.distance for e in sim.events) < 0.008
    elif scn.expect_slip:
        assert max(e.distance for e in sim.events) > 0.01  # the fast gait's landings skid 6 to 15 mm
    else:
        assert sim.events == ()


def test_the_imu_measures_the_motion(sim: PhysicsSimulation) -> None:
    """The IMU's specific force, rotated to the world and gravity removed, integrates to the base's
    velocity change over 100 ms within 0.5 cm/s: MuJoCo's own accelerometer, taken before the implicit
    integrator's damping and contact correction, was 3 to 7 cm/s off, which the fused detector's
    gate read as slips of a holding foot."""
    from vsfs_cli.sim.lipm import quat_matrix

    rec = sim.record
    acc = np.einsum("nij,nj->ni", quat_matrix(rec.quat), rec.acc) - np.array([0.0, 0.0, 9.806])
    integral = np.concatenate([np.zeros((1, 3)), np.cumsum(acc, axis=0) / 1000])
    vel = np.gradient(rec.base_pos, 0.001, axis=0)
    w = 100
    err = (integral[w + 1 :] - integral[1:-w]) - (vel[w:] - vel[:-w])
    assert float(np.sqrt((err**2).mean())) < 0.005


def test_the_smoothers_one_solve_gives_the_filter_and_smoothers_events(
    files: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The fused detector on the physics log, with the smoother solved at once (core/motion.py) and
    with its oracle, the Kalman filter + RTS smoother as loops: the same events, and contact-point
    velocities within 1e-6 m/s (benchmarks/bench_smoother.py does every bench scenario)."""
    import vsfs_cli
    from tests.core.motion_reference import robust_smooth_reference
    from vsfs_cli.core import motion

    new = vsfs_cli.analyze(files / "short.mcap")
    monkeypatch.setattr(motion, "_robust_smooth", robust_smooth_reference)
    old = vsfs_cli.analyze(files / "short.mcap")
    assert new.summary["detector"] == "fused"
    assert len(new.events) > 0
    assert new.events.equals(old.events)
    cols = [c for c in new.slip.columns if "vel" in c]
    assert cols
    assert float((new.slip[cols] - old.slip[cols]).abs().max().max()) < 1e-6
