"""Issue 23, item 2: a log with /joint_states and /robot_description instead of the joints' TF gives
the analysis the same kinematics, and so the same events, as the TF version of the same walk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip("mujoco")

import vsfs_cli
from vsfs_cli.cli.app import app
from vsfs_cli.config.loading import load_config
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers import read_log
from vsfs_cli.sim.physics import PhysicsSimulation, robot

runner = CliRunner()


@pytest.fixture(scope="module")
def joint_logs(
    layout_sims: dict[str, PhysicsSimulation],
    layout_logs: dict[str, Path],
    tmp_path_factory: pytest.TempPathFactory,
) -> dict[str, Path]:
    """The robot layouts (11 transforms a /tf message: the session's MCAP of tests/sim/conftest.py, and
    17: one link per leg joint, as the URDF has them) and the joints layout, as MCAP, and the joints
    layout as a ROS 1 and a ROS 2 bag."""
    from vsfs_cli.sim.physics import write_physics
    from vsfs_cli.sim.physics.logs import with_layout

    root = tmp_path_factory.mktemp("joints")
    sims = {"joints": layout_sims["joints"],
            "robot17": with_layout(layout_sims["simple"], "robot", robot.FULL_LEGS)}  # fmt: skip
    logs = {name: write_physics(sim, root / name / "walk.mcap")[0] for name, sim in sims.items()}
    logs["robot"] = layout_logs["robot"]  # only read here
    logs["joints_bag"] = write_physics(layout_sims["joints"], root / "joints_bag" / "walk.bag")[0]
    logs["joints_ros2"] = write_physics(
        layout_sims["joints"], root / "joints_ros2" / "walk", "rosbag2-sqlite3"
    )[0]
    return logs


def test_the_joints_layout_has_no_joint_tf(layout_sims: dict[str, PhysicsSimulation]) -> None:
    sim = layout_sims["joints"]
    assert "tf_static" not in sim.channels
    assert [child for _, _, child, _ in sim.tf_edges("tf", 0)] == ["base_link"]  # odom -> base_link only
    assert sim.channels["robot_description"].msgtype == "std_msgs/msg/String"
    assert '<robot name="vsfs_biped">' in sim.robot_description


def test_the_log_s_own_urdf_rebuilds_the_tf_the_robot_layout_logs(
    joint_logs: dict[str, Path], layout_sims: dict[str, PhysicsSimulation]
) -> None:
    """Read back, the joints' TF rows and the robot layout's /tf give odom -> every frame the analysis
    uses, at every joint-state stamp, to rounding (the same angles); between them, on the IMU's 1 kHz
    stamps, to 0.1 mm (each TF edge is interpolated, and the joints' edges are composed chains)."""
    from vsfs_cli.align.tftree import TfTree

    tf_raw = read_log(joint_logs["robot17"], ChannelParams())
    js_raw = read_log(joint_logs["joints"], ChannelParams())
    assert tf_raw.kinematics_source == "tf (/tf, /tf_static)"
    assert js_raw.kinematics_source == ("joint_states+urdf (/joint_states, URDF from /robot_description): "
                                        "/tf has no foot frames")  # fmt: skip
    assert tf_raw.transforms is not None
    assert js_raw.transforms is not None
    a, b = TfTree(tf_raw.transforms), TfTree(js_raw.transforms)
    samples = layout_sims["joints"].channels["joint_states"].header_ns
    for stamps, atol in ((samples, 1e-12), (js_raw.channels["imu"].header_ns, 1e-4)):
        for frame in ("l_ft", "r_ft", "l_sole", "r_sole", "imu_link", "base_link"):
            pa, qa = a.pose("odom", frame, stamps)
            pb, qb = b.pose("odom", frame, stamps)
            np.testing.assert_allclose(pb, pa, atol=atol, err_msg=frame)
            np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", qa, qb)), 1.0, atol=atol, err_msg=frame)


def test_the_same_events_as_the_tf_version(joint_logs: dict[str, Path]) -> None:
    """Against the robot layouts' /tf (one link per leg joint, robot17, and hip and ankle as one link
    each, robot): the same events, their values to 0.1 N and 0.1 mm, and the slip table to 5 mN and
    5 mm/s. Not to the last bit: between the joint samples the grid interpolates each TF edge, and
    the joints' edges are composed along the chains (readers/urdf.py `_collapse`)."""
    js = vsfs_cli.analyze(joint_logs["joints"], detector="fused")
    tf17 = vsfs_cli.analyze(joint_logs["robot17"], detector="fused")
    tf11 = vsfs_cli.analyze(joint_logs["robot"], detector="fused")
    assert len(js.events) >= 3
    assert js.signals.kinematics == tf17.signals.kinematics
    assert js.signals.kinematics == "base_link: imu imu_link, left l_ft, right r_ft"
    close = {"peak_slip_n": 0.1, "distance_m": 1e-4, "peak_speed_mps": 1e-3, "direction_deg": 0.1}
    for tf in (tf17, tf11):
        assert list(js.events["leg"]) == list(tf.events["leg"])
        assert list(js.events["phase"]) == list(tf.events["phase"])
        for col in ("start_stamp_ns", "end_stamp_ns"):
            np.testing.assert_array_equal(js.events[col], tf.events[col])
        for col, atol in close.items():
            np.testing.assert_allclose(js.events[col], tf.events[col], atol=atol, err_msg=col)
        slip = js.slip.select_dtypes("number")
        np.testing.assert_allclose(slip, tf.slip.select_dtypes("number"), rtol=0, atol=5e-3)


@pytest.mark.parametrize("fmt", ["joints_bag", "joints_ros2"])
def test_every_ros_format_reads_the_joints(joint_logs: dict[str, Path], fmt: str) -> None:
    mcap = vsfs_cli.analyze(joint_logs["joints"], detector="fused")
    other = vsfs_cli.analyze(joint_logs[fmt], detector="fused")
    assert other.signals.kinematics == mcap.signals.kinematics
    np.testing.assert_array_equal(other.events["start_stamp_ns"], mcap.events["start_stamp_ns"])
    np.testing.assert_allclose(other.events["distance_m"], mcap.events["distance_m"], atol=1e-9)


def test_urdf_from_a_file_and_from_the_config(joint_logs: dict[str, Path], tmp_path: Path) -> None:
    """--urdf FILE (and [channels] urdf, relative to the vsfs.toml's folder) stand in for a log without
    /robot_description, and outrank the log's own."""
    log = joint_logs["joints"]
    urdf = log.with_suffix(".urdf")
    assert urdf.is_file()  # written beside the log
    given = vsfs_cli.analyze(log, urdf=str(urdf), detector="fused")
    own = vsfs_cli.analyze(log, detector="fused")
    assert given.events.equals(own.events)
    assert not [w for w in given.warnings if "URDF" in w]  # the log's own robot: nothing to warn about
    # a URDF that moves the feet differently wins over the log's: its shank is 2 cm longer
    longer = tmp_path / "longer.urdf"
    longer.write_text(urdf.read_text().replace('xyz="0.0 0.0 -0.35"', 'xyz="0.0 0.0 -0.37"'))
    config = tmp_path / "vsfs.toml"
    config.write_text((log.parent / "vsfs.toml").read_text() + '\n[channels]\nurdf = "longer.urdf"\n')
    raw_own = read_log(log, ChannelParams())
    raw_cfg = read_log(log, load_config(config).channels)
    assert f"URDF from {longer}" in raw_cfg.kinematics_source
    [warning] = [w for w in raw_cfg.warnings if "URDF" in w]  # issue 20: which robot, and which is used
    assert warning.startswith(
        f"the URDF {longer} disagrees with the log's /robot_description (joints that differ: "
    )
    assert warning.endswith(f"the analysis uses {longer}")
    assert not [w for w in raw_own.warnings if "URDF" in w]
    from vsfs_cli.align.tftree import TfTree

    stamps = raw_own.channels["imu"].header_ns[:50]
    p_own, _ = TfTree(raw_own.transforms).pose("base_link", "l_sole", stamps)  # type: ignore[arg-type]
    p_cfg, _ = TfTree(raw_cfg.transforms).pose("base_link", "l_sole", stamps)  # type: ignore[arg-type]
    assert np.all(np.linalg.norm(p_cfg - p_own, axis=1) > 0.01)


def test_info_says_which_kinematics_and_why(joint_logs: dict[str, Path]) -> None:
    def line(*args: str) -> str:
        result = runner.invoke(app, ["info", *args])
        assert result.exit_code == 0, result.output
        return next(row for row in result.output.splitlines() if row.startswith("kinematics:"))

    log = joint_logs["joints"]
    want = "joint_states+urdf (/joint_states, URDF from /robot_description): /tf has no foot frames"
    assert line(str(log)) == f"kinematics:   {want}"
    urdf = str(log.with_suffix(".urdf"))
    assert f"URDF from {urdf}" in line(str(log), "--urdf", urdf)
    assert line(str(joint_logs["robot"])) == "kinematics:   tf (/tf, /tf_static)"


def test_a_bad_urdf_file_is_one_error_line(joint_logs: dict[str, Path], tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='hinge'/></robot>")
    for urdf, code, message in ((bad, 2, "type 'hinge'"), (tmp_path / "none.urdf", 2, "cannot read it")):
        result = runner.invoke(app, ["analyze", str(joint_logs["joints"]), "--out", str(tmp_path / "out"),
                                     "--urdf", str(urdf), "--format", "csv"])  # fmt: skip
        assert result.exit_code == code, result.output
        lines = result.output.strip().splitlines()
        assert len(lines) == 1
        assert lines[0].startswith("vsfs: error: --urdf ")
        assert message in lines[0]
    assert not (tmp_path / "out").exists()


def test_a_joint_missing_from_the_log_is_one_error_line(joint_logs: dict[str, Path], tmp_path: Path) -> None:
    urdf = tmp_path / "renamed.urdf"
    urdf.write_text(
        joint_logs["joints"].with_suffix(".urdf").read_text().replace('"l_knee"', '"l_knee_joint"')
    )
    result = runner.invoke(app, ["analyze", str(joint_logs["joints"]), "--out", str(tmp_path / "out"),
                                 "--urdf", str(urdf), "--format", "csv"])  # fmt: skip
    assert result.exit_code == 3, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1
    assert "joint 'l_knee_joint'" in lines[0]
    assert "/joint_states has no such joint" in lines[0]


@pytest.mark.parametrize("fmt", ["joints", "joints_bag", "joints_ros2"])
def test_the_walk_gathers_the_joints_the_generic_reader_reads(joint_logs: dict[str, Path], fmt: str) -> None:
    """MCAP, ROS 1 and ROS 2 sqlite3: /joint_states decoded batch by batch in the fast chunk walk (the
    sqlite3 rows' batches) is what the generic reader reads."""
    from vsfs_cli.readers.mcap_reader import McapLog
    from vsfs_cli.readers.rosbag1_reader import Rosbag1Log
    from vsfs_cli.readers.rosbag2_reader import open_rosbag2

    got = []
    for fast in (True, False):
        if fmt == "joints_ros2":
            log = open_rosbag2(joint_logs[fmt], ChannelParams())
            log.fast = fast
        else:
            log = (McapLog if fmt == "joints" else Rosbag1Log)(joint_logs[fmt], ChannelParams(), fast=fast)
        try:
            decode = log.read({"joint_states": "/joint_states"}).joint_states
        finally:
            log.close()
        assert decode is not None
        got.append(decode())
    assert got[0].names == got[1].names
    assert len(got[0]) > 1000
    np.testing.assert_array_equal(got[0].log_ns, got[1].log_ns)
    np.testing.assert_array_equal(got[0].stamp_ns, got[1].stamp_ns)
    np.testing.assert_array_equal(got[0].position, got[1].position)
