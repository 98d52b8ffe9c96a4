"""Auto-mapping of the kinematics-without-TF roles (issue 23): /joint_states and /robot_description."""

from __future__ import annotations

from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import TopicInfo
from vsfs_cli.readers.kinematics_source import first_read
from vsfs_cli.readers.mapping import plan_mapping

JS, STRING = "sensor_msgs/msg/JointState", "std_msgs/msg/String"


def topic(name: str, msgtype: str, count: int = 100) -> TopicInfo:
    return TopicInfo(name, msgtype, count, 0, 10**9)


WRENCH = "geometry_msgs/msg/WrenchStamped"
BASE = [topic("/imu/data", "sensor_msgs/msg/Imu"), topic("/left_foot/wrench", WRENCH),
        topic("/right_foot/wrench", WRENCH)]  # fmt: skip


def test_joints_and_the_urdf_stand_in_for_tf_and_zmp() -> None:
    plan = plan_mapping([*BASE, topic("/joint_states", JS), topic("/robot_description", STRING, 1),
                         topic("/rosout_text", STRING)], ChannelParams(), "log")  # fmt: skip
    roles = plan.require()  # no /zmp and no /tf: the feet come from the joints and the URDF
    assert roles["joint_states"] == "/joint_states"
    assert roles["robot_description"] == "/robot_description"
    assert {t.topic: t.role for t in plan.topics}["/rosout_text"] is None
    assert first_read(roles) == {k: v for k, v in roles.items() if k != "robot_description"}


def test_without_a_urdf_the_zmp_is_still_missing() -> None:
    plan = plan_mapping([*BASE, topic("/joint_states", JS)], ChannelParams(), "log")
    assert any("no ZMP" in p for p in plan.problems)
    assert not plan_mapping(
        [*BASE, topic("/joint_states", JS)], ChannelParams(urdf="robot.urdf"), "log"
    ).problems


def test_several_joint_state_topics() -> None:
    named = plan_mapping([*BASE, topic("/joint_states", JS), topic("/arm/joint_states_raw", JS),
                          topic("/tf", "tf2_msgs/msg/TFMessage")], ChannelParams(), "log")  # fmt: skip
    assert named.roles["joint_states"] == "/joint_states"
    assert first_read(named.roles).get("joint_states") is None  # TF first; the joints only if it lacks feet
    two = plan_mapping([*BASE, topic("/a/joint_states", JS), topic("/b/joint_states", JS),
                        topic("/tf", "tf2_msgs/msg/TFMessage")], ChannelParams(), "log")  # fmt: skip
    assert "joint_states" not in two.roles
    assert not two.problems  # TF may hold the feet: never an error by itself
    reason = {t.topic: t.reason for t in two.topics}["/a/joint_states"]
    assert reason == 'one of several joint states topics; choose with [channels] joint_states = "TOPIC"'
    flag = ChannelParams(joint_states="/b/joint_states")
    chosen = plan_mapping([*BASE, topic("/a/joint_states", JS), topic("/b/joint_states", JS),
                           topic("/tf", "tf2_msgs/msg/TFMessage")], flag, "log")  # fmt: skip
    assert chosen.roles["joint_states"] == "/b/joint_states"
