"""readers/urdf.py: the URDF's kinematic tree, and the joints' TF rows against MuJoCo's own forward
kinematics of the same URDF (MuJoCo reads URDF; it is the physics bench's library) on random
configurations, for the biped and for a tree with rpy origins, turned axes and a prismatic joint."""

from __future__ import annotations

import re

import numpy as np
import pytest

from vsfs_cli.align.tftree import TfTree
from vsfs_cli.model.signals import JointStates
from vsfs_cli.readers.kinematics_source import roots
from vsfs_cli.readers.urdf import UrdfError, joint_transforms, parse_urdf, rpy_quat
from vsfs_cli.sim.physics.model import JOINTS, PREFIX
from vsfs_cli.sim.physics.urdf import biped_urdf, quat_rpy

# rpy origins, a non-unit turned axis, a prismatic joint, a fixed joint with rpy, a continuous joint
GENERIC = """<robot name="generic">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="l_tip_foot"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.7 1.1"/><axis xyz="1 2 -0.5"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.05 -0.4" rpy="-0.2 0.1 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="continuous"><parent link="b"/><child link="c"/>
    <origin xyz="0.02 0 -0.1"/><axis xyz="0 0 1"/></joint>
  <joint name="tip" type="fixed"><parent link="c"/><child link="l_tip_foot"/>
    <origin xyz="0.05 0.01 -0.07" rpy="3.0 0.4 -2.0"/></joint>
</robot>
"""
BIPED_JOINTS = [f"{p}{j}" for p in PREFIX.values() for j in JOINTS]


def _mujoco_poses(urdf: str, names: list[str], q: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every body's pose in the root link (fixed to MuJoCo's world) per row of q: MuJoCo's FK."""
    mujoco = pytest.importorskip("mujoco")
    # keep the fixed joints' links as bodies; links without inertia get a token mass
    compiler = '<mujoco><compiler fusestatic="false" boundmass="0.001" boundinertia="0.000001"/></mujoco>'
    text = re.sub(r"(<robot[^>]*>)", lambda m: m.group(1) + compiler, urdf, count=1)
    model = mujoco.MjModel.from_xml_string(text)
    data = mujoco.MjData(model)
    address = [model.jnt_qposadr[model.joint(n).id] for n in names]
    out = {model.body(i).name: (np.empty((len(q), 3)), np.empty((len(q), 4))) for i in range(1, model.nbody)}
    for k, row in enumerate(q):
        data.qpos[address] = row
        mujoco.mj_kinematics(model, data)
        for i in range(1, model.nbody):
            p, r = out[model.body(i).name]
            p[k], r[k] = data.xpos[i], data.xquat[i]
    return out


def _states(names: list[str], q: np.ndarray) -> JointStates:
    stamps = 1_000_000_000 + np.arange(len(q), dtype=np.int64) * 2_000_000
    return JointStates(tuple(names), stamps, stamps, q)


@pytest.mark.parametrize(
    ("urdf", "names", "root", "frames"),
    [
        (biped_urdf(), BIPED_JOINTS, "base_link", {"imu_link", "l_ft", "r_ft"}),
        (GENERIC, ["j1", "j2", "j3"], "base", {"l_tip_foot"}),
    ],
    ids=["biped", "generic"],
)
def test_the_joints_tf_is_mujocos_forward_kinematics(
    urdf: str, names: list[str], root: str, frames: set[str]
) -> None:
    q = np.random.default_rng(7).uniform(-1.5, 1.5, (64, len(names)))
    tf = joint_transforms(parse_urdf(urdf), _states(names, q), frames, "/joint_states")
    tree = TfTree(tf)
    want = _mujoco_poses(urdf, names, q)
    stamps = _states(names, q).stamp_ns
    links = [f for f in want if f != root and tree.has(f)]
    assert set(frames) <= set(links)  # and the links on the way that are kept (named like a foot)
    for link in links:
        p, r = tree.pose(root, link, stamps)
        np.testing.assert_allclose(p, want[link][0], atol=1e-9, err_msg=link)
        np.testing.assert_allclose(
            np.abs(np.einsum("ij,ij->i", r, want[link][1])), 1.0, atol=1e-9, err_msg=link
        )


def test_only_the_chains_to_the_feet_imu_and_sensors_are_kept() -> None:
    arm = GENERIC.replace("</robot>", '<link name="hand"/><joint name="wrist" type="revolute"><parent '
                          'link="a"/><child link="hand"/><axis xyz="0 1 0"/></joint></robot>')  # fmt: skip
    tf = joint_transforms(parse_urdf(arm), _states(["j1", "j2", "j3"], np.zeros((3, 3))), (), "/js")
    # no hand (and no need of "wrist"); a, b, c are looked up by nobody: one composed edge
    assert set(tf.names(tf.child)) == {"l_tip_foot"}
    assert tf.names(tf.parent) == ["base"] * 3


def test_a_floating_world_joint_is_left_out() -> None:
    free = '<joint name="free" type="floating"><parent link="world"/><child link="base"/></joint>'
    floating = GENERIC.replace('<link name="base"/>', f'<link name="world"/><link name="base"/>{free}')
    states = _states(["j1", "j2", "j3"], np.zeros((3, 3)))
    tf = joint_transforms(parse_urdf(floating), states, {"l_tip_foot"}, "/js")
    assert "world" not in tf.names(tf.parent)
    assert len(tf) == len(joint_transforms(parse_urdf(GENERIC), states, {"l_tip_foot"}, "/js"))
    assert roots(parse_urdf(floating)) == ("base",)  # TF's edges above it are kept (odom -> base)


def test_a_mimic_joint_follows_its_joint() -> None:
    mimic = GENERIC.replace('<joint name="j3" type="continuous">', '<joint name="j3" type="continuous">'
                            '<mimic joint="j1" multiplier="-2" offset="0.25"/>')  # fmt: skip
    q = np.random.default_rng(3).uniform(-1, 1, (20, 2))
    got = TfTree(joint_transforms(parse_urdf(mimic), _states(["j1", "j2"], q), {"l_tip_foot"}, "/js"))
    full = np.column_stack([q, -2 * q[:, 0] + 0.25])
    ref = TfTree(
        joint_transforms(parse_urdf(GENERIC), _states(["j1", "j2", "j3"], full), {"l_tip_foot"}, "/js")
    )
    stamps = _states(["j1"], q).stamp_ns
    pairs = zip(got.pose("base", "l_tip_foot", stamps), ref.pose("base", "l_tip_foot", stamps), strict=True)
    for a, b in pairs:
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_a_message_without_a_joint_leaves_a_gap_not_a_zero() -> None:
    q = np.zeros((4, 3))
    q[2, 2] = np.nan  # message 2 did not name j3
    tf = joint_transforms(parse_urdf(GENERIC), _states(["j1", "j2", "j3"], q), {"l_tip_foot"}, "/js")
    # a -> b composed (the same samples), b -> c with its own three, c -> l_tip_foot composed into it
    assert int((tf.child == tf.frames.index("l_tip_foot")).sum()) == 3
    assert int((tf.child == tf.frames.index("b")).sum()) == 4


def test_the_parse_of_the_biped() -> None:
    urdf = parse_urdf(biped_urdf())
    moving = [j for j in urdf.joints if j.type == "revolute"]
    assert sorted(j.name for j in moving) == sorted(BIPED_JOINTS)
    knee = next(j for j in urdf.joints if j.name == "l_knee")
    assert (knee.parent, knee.child, knee.axis, knee.xyz) == (
        "l_thigh",
        "l_shank",
        (0.0, 1.0, 0.0),
        (0.0, 0.0, -0.35),
    )
    fixed = {j.child for j in urdf.joints if j.type == "fixed"}
    assert fixed == {"imu_link", "l_hip", "r_hip", "l_sole", "r_sole", "l_ft", "r_ft"}


def test_rpy_round_trips() -> None:
    for rpy in np.random.default_rng(1).uniform(-1.4, 1.4, (50, 3)):
        np.testing.assert_allclose(quat_rpy(rpy_quat(*rpy)), rpy, atol=1e-12)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<robot><link", "not valid XML"),
        ("<model/>", "root element is <model>"),
        ('<robot><link name="a"/><joint name="j" type="hinge"/></robot>', "type 'hinge'"),
        ('<robot><link name="a"/><joint name="j" type="fixed"><parent link="a"/></joint></robot>',
         "needs <parent link=...> and <child link=...>"),
        ('<robot><link name="a"/><joint name="j" type="fixed"><parent link="a"/><child link="b"/>'
         '</joint></robot>', "link 'b' is not a <link>"),
        ('<robot><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
         '<child link="b"/><axis xyz="0 0 0"/></joint></robot>', "the axis is zero"),
        ('<robot><link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/>'
         '<child link="b"/><origin xyz="1 2"/></joint></robot>', "is not 3 numbers"),
        ('<robot><link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/>'
         '<child link="b"/></joint><joint name="k" type="fixed"><parent link="b"/><child link="a"/>'
         '</joint></robot>', "cycle"),
        ('<robot><link name="a"/><link name="b"/><link name="c"/><joint name="j" type="fixed">'
         '<parent link="a"/><child link="c"/></joint><joint name="k" type="fixed"><parent link="b"/>'
         '<child link="c"/></joint></robot>', "child of two joints"),
        ('<robot><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
         '<child link="b"/><mimic joint="nope"/></joint></robot>', "mimics 'nope'"),
    ],
)  # fmt: skip
def test_a_bad_urdf_says_what_is_wrong(text: str, message: str) -> None:
    with pytest.raises(UrdfError, match=re.escape(message)):
        parse_urdf(text)


def test_a_joint_the_log_lacks_is_named() -> None:
    states = _states(["j1", "j3"], np.zeros((2, 2)))
    with pytest.raises(UrdfError) as err:
        joint_transforms(parse_urdf(GENERIC), states, {"l_tip_foot"}, "/joint_states")
    assert "joint 'j2' (a -> b)" in str(err.value)
    assert "/joint_states has no such joint (it has: j1, j3)" in str(err.value)
