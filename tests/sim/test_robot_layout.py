"""`vsfs simulate --engine physics --tf-layout robot`: the walk as a robot's robot_state_publisher and
drivers publish it, and the analysis finds the same slips in it as in the simple layout."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip("mujoco")

import vsfs_cli
from vsfs_cli.align.tftree import TfTree
from vsfs_cli.cli.app import app
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.rotation import quat_mul, rotate
from vsfs_cli.readers import read_log
from vsfs_cli.sim.logfiles import LOG_FORMATS
from vsfs_cli.sim.physics import PhysicsSimulation, robot
from vsfs_cli.sim.physics.model import JOINTS

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
runner = CliRunner()


def _yaw(deg: float, n: int) -> np.ndarray:
    half = np.radians(deg) / 2
    return np.tile([np.cos(half), 0.0, 0.0, np.sin(half)], (n, 1))


@pytest.mark.parametrize(("name", "count"), [("robot", 11), ("robot30", 30)])
def test_each_tf_message_holds_every_moving_joint(
    layout_sims: dict[str, PhysicsSimulation], name: str, count: int
) -> None:
    sim = layout_sims[name]
    tf, joints = sim.channels["tf"], sim.channels["joint_states"]
    np.testing.assert_array_equal(tf.header_ns, joints.header_ns)  # one message per joint-state tick
    edges = sim.tf_edges("tf", 0)
    assert len(edges) == count
    children = [child for _, _, child, _ in edges]
    assert len(set(children)) == count
    assert ("odom", "base_link") in {(parent, child) for _, parent, child, _ in edges}
    # each leg is a chain of moving joint links from the fixed hip frame down to the foot
    parents = {child: parent for _, parent, child, _ in edges}
    for p in ("l_", "r_"):
        node, links = f"{p}foot_link", 0
        while node != f"{p}hip":
            node, links = parents[node], links + 1
        assert links == (6 if count >= robot.FULL_LEGS else 3)


def test_the_published_chain_puts_the_ft_sensor_where_mujoco_has_it(
    layout_sims: dict[str, PhysicsSimulation], layout_logs: dict[str, Path]
) -> None:
    """Composed from the log's /tf and /tf_static as read back, base_link -> l_ft / r_ft is MuJoCo's
    foot sensor site (fk_pos, fk_quat), turned by the sensor's mounting."""
    sim = layout_sims["robot"]
    raw = read_log(layout_logs["robot"], ChannelParams())
    assert raw.transforms is not None
    tree = TfTree(raw.transforms)
    stamps = sim.channels["tf"].header_ns[1:]  # the first row has no joint reading before it
    rows = np.round((stamps - sim.stamp_ns[0]) / 1e6).astype(int)
    for i, leg in enumerate(("left", "right")):
        p, q = tree.pose_below("base_link", robot.SENSOR[leg], stamps)
        np.testing.assert_allclose(p, sim.record.fk_pos[i, rows], atol=1e-9)
        want = quat_mul(sim.record.fk_quat[i, rows], _yaw(robot.FT_YAW_DEG[leg], len(rows)))
        np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", q, want)), 1.0, atol=1e-9)
    assert raw.channels["left"].frame_id == "l_ft"
    assert raw.channels["imu"].frame_id == "imu_link"


def test_the_turned_imu_reads_in_its_own_axes_at_its_own_point(
    layout_sims: dict[str, PhysicsSimulation],
) -> None:
    """The robot layout's IMU, upside down: its z axis points down in the world, and its specific force,
    rotated to the world with its own orientation, integrates to the velocity change of its own point
    (base velocity + R(ω × r)), not of the base's origin."""
    rec = layout_sims["robot"].record
    acc, gyro, quat = robot.to_imu_axes(robot.lever_arm(rec.acc, rec.gyro, rec.quat), rec.gyro, rec.quat)
    assert rotate(quat[:1], np.array([[0.0, 0.0, 1.0]]))[0, 2] < -0.99
    np.testing.assert_allclose(rotate(quat, gyro), rotate(rec.quat, rec.gyro), atol=1e-12)
    world = rotate(quat, acc) - np.array([0.0, 0.0, 9.806])
    integral = np.concatenate([np.zeros((1, 3)), np.cumsum(world, axis=0) / 1000])
    base = np.gradient(rec.base_pos, 0.001, axis=0)
    point = base + rotate(rec.quat, np.cross(rec.gyro, np.asarray(robot.IMU_OFFSET)))
    w = 100  # as test_physics_sim's test_the_imu_measures_the_motion: over 100 ms, RMS

    def rms(vel: np.ndarray) -> float:
        err = (integral[w + 1 :] - integral[1:-w]) - (vel[w:] - vel[:-w])
        return float(np.sqrt((err**2).mean()))

    assert rms(point) < 0.005
    assert rms(base) > 2 * rms(point)  # the base's origin moves otherwise: the lever arm is in it


def test_the_analysis_finds_base_feet_and_imu_in_the_robot_tree(layout_logs: dict[str, Path]) -> None:
    result = vsfs_cli.analyze(layout_logs["robot"], detector="fused")
    assert result.signals.kinematics == "base_link: imu imu_link, left l_ft, right r_ft"
    assert result.warnings == ()
    # the base's origin seen from the IMU: −R_biᵀ r, the lever arm the fused detector carries it by
    q_bi = np.array([robot.IMU_QUAT])
    want = rotate(q_bi * np.array([1.0, -1.0, -1.0, -1.0]), -np.array([robot.IMU_OFFSET]))[0]
    assert result.signals.imu_lever is not None
    np.testing.assert_allclose(result.signals.imu_lever, want, atol=1e-12)


def test_the_fused_detector_finds_the_same_slips_in_either_layout(layout_logs: dict[str, Path]) -> None:
    """The same recording, published as `simple` (IMU at the base's origin, base -> foot) and as
    `robot` (IMU turned and offset, joint chains, turned F/T frames): the same events, to 3 ms (the
    IMU samples a touchdown's jolt at its own instants: the lever-arm term differs there for a row),
    and the same contact-point velocities to 5 mm/s (with the IMU's point taken for the base's origin,
    without the lever arm, they differ by 4 cm/s at touchdowns)."""
    simple = vsfs_cli.analyze(layout_logs["simple"], detector="fused")
    robot_ = vsfs_cli.analyze(layout_logs["robot"], detector="fused")
    a, b = simple.events, robot_.events
    assert len(a) >= 3
    assert list(b["leg"]) == list(a["leg"])
    np.testing.assert_allclose(b["start_s"], a["start_s"], atol=0.0031)
    np.testing.assert_allclose(b["end_s"], a["end_s"], atol=0.0031)
    columns = ["vel_left_x", "vel_left_y", "vel_right_x", "vel_right_y"]
    rows = simple.slip.index.intersection(robot_.slip.index)
    assert len(rows) > 0.9 * len(simple.slip)
    difference = (robot_.slip.loc[rows, columns] - simple.slip.loc[rows, columns]).abs().max().max()
    assert difference < 0.005


def test_the_paper_detector_finds_the_same_slips_in_either_layout(layout_logs: dict[str, Path]) -> None:
    """The paper's detector reads no kinematics, but the IMU's pose on TF still moves its acceleration
    to the base (the lever arm): the same events in either layout and the same slip forces to 1 N (read
    as the base's, the 17 cm lever's acceleration on the swaying trunk gave them 66 N apart)."""
    simple = vsfs_cli.analyze(layout_logs["simple"], detector="paper")
    robot_ = vsfs_cli.analyze(layout_logs["robot"], detector="paper")
    assert robot_.signals.imu_lever is not None
    assert robot_.signals.left_in_imu is None  # no kinematics: the lever alone
    columns = ["start_s", "end_s"]
    assert len(simple.events) >= 3
    assert list(robot_.events["leg"]) == list(simple.events["leg"])
    np.testing.assert_allclose(robot_.events[columns], simple.events[columns], atol=0.0011)
    forces = ["slip_left_x", "slip_left_y", "slip_right_x", "slip_right_y"]
    rows = simple.slip.index.intersection(robot_.slip.index)
    assert len(rows) > 0.9 * len(simple.slip)
    assert (robot_.slip.loc[rows, forces] - simple.slip.loc[rows, forces]).abs().max().max() < 1.0


def _samples() -> list[Path]:
    def is_log(p: Path) -> bool:
        return p.is_dir() or (p.suffix in {".mcap", ".bag", ".csv"} and ".truth" not in p.name)

    return sorted(p for p in SAMPLES.iterdir() if is_log(p))


def test_no_imu_frame_warning_on_the_projects_own_logs(layout_logs: dict[str, Path]) -> None:
    """Issue 21, item 11: the simulator publishes the IMU frame it uses (base_link -> imu_link, in both
    layouts), and no sample log warns about its IMU frame."""
    logs = [*layout_logs.values(), *_samples()]
    assert len(logs) > 6
    for log in logs:
        warnings = vsfs_cli.analyze(log, detector="fused").warnings
        assert not [w for w in warnings if "IMU" in w], (log.name, warnings)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tf-layout", "urdf"], "use one of simple, robot"),
        (["--tf-layout", "robot", "--tf-transforms", "5"], "at least 11"),
        (["--tf-layout", "robot", "--tf-transforms", "500"], "at most 122"),
    ],
)
def test_bad_layouts_are_refused_before_simulating(tmp_path: Path, args: list[str], message: str) -> None:
    result = runner.invoke(app, ["simulate", str(tmp_path / "x.mcap"), "--engine", "physics", *args])
    assert result.exit_code == 2
    assert message in result.output
    assert not list(tmp_path.iterdir())


def test_layouts_are_for_the_physics_engine(tmp_path: Path) -> None:
    result = runner.invoke(app, ["simulate", str(tmp_path / "x.mcap"), "--tf-layout", "robot"])
    assert result.exit_code == 2
    assert "for --engine physics" in result.output


def test_simulate_writes_the_robot_layout(tmp_path: Path) -> None:
    log = tmp_path / "walk.mcap"
    result = runner.invoke(app, ["simulate", str(log), "--engine", "physics", "--clean", "--steps", "1",
                                 "--tf-layout", "robot", "--tf-transforms", "20"])  # fmt: skip
    assert result.exit_code == 0, result.output
    raw = read_log(log, ChannelParams())
    assert raw.transforms is not None
    tf = raw.transforms
    dynamic = ~tf.static
    messages = len(np.unique(tf.log_ns[dynamic]))
    edges = set(zip(tf.parent[dynamic].tolist(), tf.child[dynamic].tolist(), strict=True))
    assert int(dynamic.sum()) == len(edges) * messages  # each message's kept transforms, every time
    children = set(tf.names(tf.child))
    assert {"imu_link", "l_ft", "r_ft", "l_sole", "r_sole", *(f"l_{j}_link" for j in JOINTS[:2])} <= children
    # the reader keeps only the chains the analysis may use: no arm, head or camera
    assert not {c for c in children if any(w in c for w in ("arm", "hand", "head", "neck", "camera"))}


@pytest.mark.slow
def test_a_whole_scenario_gives_the_same_slips_in_every_layout(tmp_path: Path) -> None:
    """patch_one (8 steps, the scenario's own noise but a noise-free gyro), as simple and as robot with
    11 and 30 transforms a message: the same events to 3 ms. The gyro's noise is left out because the
    offset IMU's lever arm is moved to the base with the gyro, noise and all (core/lever.py): with it the
    two layouts are not the same evidence, and an edge decided at the score's threshold may move (on
    sensor seeds 1-6 the largest edge difference was 1-20 ms, main and the vel_sd fix alike; RESULTS,
    velsd2). The smoother's knots for the two mounts: the next test."""
    import dataclasses

    from vsfs_cli.sim.physics import simulate_physics, write_physics
    from vsfs_cli.sim.physics.logs import with_layout
    from vsfs_cli.sim.physics.scenarios import load_scenarios

    scenario = dataclasses.replace(load_scenarios()["patch_one"], gyro_noise=0.0)
    simple = simulate_physics(scenario, "simple", tf_rate=500.0)
    events = {}
    for name, sim in (("simple", simple), ("robot", with_layout(simple, "robot", 11)),
                      ("robot30", with_layout(simple, "robot", 30))):  # fmt: skip
        log = write_physics(sim, tmp_path / name / "walk.mcap")[0]
        events[name] = vsfs_cli.analyze(log, detector="fused").events
    assert len(events["simple"]) >= 3
    for name in ("robot", "robot30"):
        assert list(events[name]["leg"]) == list(events["simple"]["leg"])
        np.testing.assert_allclose(events[name]["start_s"], events["simple"]["start_s"], atol=0.0031)
        np.testing.assert_allclose(events[name]["end_s"], events["simple"]["end_s"], atol=0.0031)


@pytest.mark.slow
def test_the_smoother_keeps_the_same_knots_from_either_imu_mount(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """patch_one with a noise-free gyro (the same MuJoCo run; the other sensors' noise kept), as simple
    (the IMU at the base's origin) and robot (turned upside down, 17 cm off): the IMU's acceleration
    moved to the base (core/lever.py) and the feet taken from the base's origin give the smoother the
    same evidence, so it uses the same knots (Motion.used), with the same posterior sd, the base's
    velocity the same to 1.5 mm/s (measured: 1.03 at most, 0.1 RMS) and the events the same to 1 ms.
    The scenario's own gyro noise (0.002 rad/s) is evidence only the offset IMU has: its lever arm is
    moved with the gyro, noise and all (0.2 mm/s RMS on the base's velocity there; RESULTS, velsd2)."""
    import dataclasses

    import vsfs_cli.core.fused as fused
    from vsfs_cli.core.motion import Motion
    from vsfs_cli.sim.physics import simulate_physics, write_physics
    from vsfs_cli.sim.physics.logs import with_layout
    from vsfs_cli.sim.physics.scenarios import load_scenarios

    motions: list[Motion] = []
    estimate = fused.estimate_motion

    def recorded(*args: object, **kwargs: object) -> Motion:
        motions.append(estimate(*args, **kwargs))  # type: ignore[arg-type]
        return motions[-1]

    monkeypatch.setattr(fused, "estimate_motion", recorded)
    scenario = dataclasses.replace(load_scenarios()["patch_one"], gyro_noise=0.0)
    simple = simulate_physics(scenario, "simple", tf_rate=500.0)
    events = {}
    for name, sim in (("simple", simple), ("robot", with_layout(simple, "robot", 11))):
        events[name] = vsfs_cli.analyze(
            write_physics(sim, tmp_path / name / "walk.mcap")[0], detector="fused"
        ).events
    base, turned = motions  # one segment each
    assert base.used.any(axis=1).mean() > 0.5  # a foot's odometry used on most rows
    assert (~base.used).any(axis=1).mean() > 0.2  # and not on many (a swing, a dropped slide)
    np.testing.assert_array_equal(turned.used, base.used)
    assert base.vel_sd is not None
    assert turned.vel_sd is not None
    np.testing.assert_allclose(turned.vel_sd, base.vel_sd, rtol=1e-6)
    assert float(np.abs(turned.base_vel - base.base_vel).max()) < 0.0015
    assert len(events["simple"]) >= 3
    assert list(events["robot"]["leg"]) == list(events["simple"]["leg"])
    for column in ("start_s", "end_s"):
        np.testing.assert_allclose(events["robot"][column], events["simple"][column], atol=0.0011)


@pytest.mark.slow
@pytest.mark.parametrize("fmt", sorted(set(LOG_FORMATS) - {"csv"}))
def test_every_ros_format_carries_the_robot_layout(
    layout_sims: dict[str, PhysicsSimulation], tmp_path: Path, fmt: str
) -> None:
    """The robot layout through every ROS writer of `vsfs simulate`: the analysis finds the same frames
    and warns of nothing (the CSV has no TF: its wrenches are in the world, as in the simple layout)."""
    from vsfs_cli.sim.physics import write_physics

    suffix = {"mcap": ".mcap", "mcap-ros1": ".mcap", "mcap-json": ".mcap", "db3": ".db3"}.get(fmt, "")
    suffix = ".bag" if fmt.startswith("bag") else suffix
    log = write_physics(layout_sims["robot"], tmp_path / f"walk{suffix}", fmt)[0]
    result = vsfs_cli.analyze(log, detector="fused")
    assert result.signals.kinematics == "base_link: imu imu_link, left l_ft, right r_ft"
    assert result.warnings == ()


def test_align_in_blocks_gives_one_pass_s_bits(
    layout_logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """align's lookups in blocks of rows (the feet's kinematics, the wrenches turned into the world, the
    ZMP: an hour's grid in pieces, for its peak memory) give every aligned array the bits of one pass."""
    from vsfs_cli.align import feet, kinematics
    from vsfs_cli.align.grid import to_grid

    def aligned() -> dict[str, np.ndarray]:
        raw = read_log(layout_logs["robot"], ChannelParams())
        sig = to_grid(raw, channels=ChannelParams(), ft_sensor_height=0.04, kinematics=True)
        return {k: v for k, v in vars(sig).items() if isinstance(v, np.ndarray)}

    whole = aligned()
    monkeypatch.setattr(kinematics, "_LEG_ROWS", 1000)
    monkeypatch.setattr(feet, "_ROWS", 777)
    blocks = aligned()
    assert len(whole["stamp_ns"]) > 3000  # several blocks
    assert set(blocks) == set(whole) >= {"left_in_imu", "right_rate_in_imu", "zmp", "left_force"}
    for name, want in whole.items():
        assert np.array_equal(blocks[name].view(np.uint8), want.view(np.uint8)), name
