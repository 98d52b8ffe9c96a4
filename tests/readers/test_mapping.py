"""Topic auto-mapping: names, types, overrides, and the errors that list candidates and flags."""

from __future__ import annotations

import pytest

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import TopicInfo
from vsfs_cli.readers.mapping import plan_mapping, side

IMU = "sensor_msgs/msg/Imu"
WRENCH = "geometry_msgs/msg/WrenchStamped"
POINT = "geometry_msgs/msg/PointStamped"


def topic(name: str, msgtype: str, count: int = 100) -> TopicInfo:
    return TopicInfo(name, msgtype, count, 0, 10**9)


def standard(**names: str) -> list[TopicInfo]:
    left, right = names.get("left", "/left_foot/wrench"), names.get("right", "/right_foot/wrench")
    zmp = names.get("zmp", "/zmp")
    return [topic("/imu/data", IMU), topic(left, WRENCH), topic(right, WRENCH), topic(zmp, POINT)]


def plan(topics: list[TopicInfo], **flags: str):
    return plan_mapping(topics, ChannelParams(**flags), "log.mcap")


def test_standard_names_map_every_role() -> None:
    result = plan([*standard(), topic("/joint_states", "sensor_msgs/msg/JointState")])
    assert result.require() == {
        "imu": "/imu/data",
        "left": "/left_foot/wrench",
        "right": "/right_foot/wrench",
        "zmp": "/zmp",
        "joint_states": "/joint_states",  # read only when TF lacks the feet (kinematics_source.py)
    }
    by_name = {t.topic: t for t in result.topics}
    assert by_name["/left_foot/wrench"].role == "left"
    assert by_name["/joint_states"].role == "joint_states"
    assert by_name["/joint_states"].reason == "auto: sensor_msgs/msg/JointState"
    assert by_name["/imu/data"].count == 100  # annotation keeps the inventory


@pytest.mark.parametrize(
    ("left", "right"),
    [
        ("/left_foot/wrench", "/right_foot/wrench"),
        ("/l_foot/ft", "/r_foot/ft"),
        ("/foot_l/wrench", "/foot_r/wrench"),
        ("/lf_wrench", "/rf_wrench"),
        ("/LeftFoot/wrench", "/RightFoot/wrench"),
        ("/ft_sensor/left", "/ft_sensor/right"),
        ("/lfoot_ft", "/rfoot_ft"),
        ("/robot/l_sole/wrench", "/robot/r_sole/wrench"),
        ("/leftAnkleFT", "/rightAnkleFT"),
        ("/wrench_l", "/wrench_r"),
    ],
)
def test_foot_name_variants(left: str, right: str) -> None:
    assert side(left) == "left"
    assert side(right) == "right"
    roles = plan(standard(left=left, right=right)).require()
    assert (roles["left"], roles["right"]) == (left, right)


@pytest.mark.parametrize(
    "name", ["/zmp", "/zmp_measured", "/measured/zmp", "/cop", "/center_of_pressure", "/ZMP"]
)
def test_zmp_name_variants(name: str) -> None:
    assert plan(standard(zmp=name)).require()["zmp"] == name


def test_ros1_type_names_map_too() -> None:
    topics = [
        topic("/imu", "sensor_msgs/Imu"),
        topic("/l_foot", "geometry_msgs/WrenchStamped"),
        topic("/r_foot", "geometry_msgs/WrenchStamped"),
        topic("/zmp", "geometry_msgs/PointStamped"),
    ]
    assert plan(topics).require()["imu"] == "/imu"


@pytest.mark.parametrize(
    ("extra", "msgtype", "reason"),
    [
        ("/left_hand/wrench", WRENCH, "arm or hand"),
        ("/l_wrist_ft", WRENCH, "arm or hand"),
        ("/left_foot/wrench_cmd", WRENCH, "reference"),
        ("/zmp_ref", POINT, "reference"),
        ("/desired_zmp", POINT, "reference"),
        ("/left_foot/cop", POINT, "per-foot CoP"),
        ("/ft_sensor_0", WRENCH, "neither left nor right"),
        ("/wrench/left_right", WRENCH, "both left and right"),
        ("/target_point", POINT, "not named like zmp"),
    ],
)
def test_lookalikes_are_not_mapped_and_say_why(extra: str, msgtype: str, reason: str) -> None:
    result = plan([*standard(), topic(extra, msgtype)])
    assert result.problems == ()
    info = next(t for t in result.topics if t.topic == extra)
    assert info.role is None
    assert reason in info.reason


def test_empty_topic_is_not_a_candidate() -> None:
    result = plan([*standard(), topic("/imu/raw", IMU, count=0)])
    assert result.require()["imu"] == "/imu/data"
    assert next(t for t in result.topics if t.topic == "/imu/raw").reason == "no messages"


def test_two_imus_are_ambiguous_listing_candidates_and_flag() -> None:
    result = plan([*standard(), topic("/imu/raw", IMU)])
    assert len(result.problems) == 1
    with pytest.raises(InputError) as err:
        result.require()
    msg = str(err.value)
    assert "log.mcap" in msg
    assert "/imu/data" in msg
    assert "/imu/raw" in msg
    assert "--imu TOPIC" in msg
    assert all(t.role != "imu" for t in result.topics)
    assert "ambiguous" in next(t for t in result.topics if t.topic == "/imu/raw").reason


def test_override_resolves_ambiguity() -> None:
    result = plan([*standard(), topic("/imu/raw", IMU)], imu="/imu/raw")
    assert result.require()["imu"] == "/imu/raw"
    by_name = {t.topic: t for t in result.topics}
    assert by_name["/imu/raw"].reason == "--imu"
    assert by_name["/imu/data"].role is None
    assert "--imu" in by_name["/imu/data"].reason


def test_overrides_for_unnamed_feet() -> None:
    topics = standard(left="/ft0", right="/ft1")
    with pytest.raises(InputError, match=r"--left TOPIC.*--right TOPIC"):
        plan(topics).require()
    assert plan(topics, left="/ft1", right="/ft0").require()["left"] == "/ft1"


def test_one_override_leaves_the_other_foot_auto() -> None:
    topics = standard(left="/ft_a", right="/r_foot")
    assert plan(topics, left="/ft_a").require() == {
        "imu": "/imu/data", "left": "/ft_a", "right": "/r_foot", "zmp": "/zmp"
    }  # fmt: skip


def test_missing_zmp_names_role_topics_and_flag() -> None:
    with pytest.raises(InputError) as err:
        plan(standard()[:3]).require()
    msg = str(err.value)
    assert msg.startswith("log.mcap: no ZMP (geometry_msgs/msg/PointStamped named like zmp/cop)")
    assert "/imu/data [sensor_msgs/msg/Imu]" in msg
    assert "--zmp TOPIC" in msg


def test_missing_foot_lists_wrench_topics() -> None:
    topics = [topic("/imu", IMU), topic("/left_foot", WRENCH), topic("/ft_x", WRENCH), topic("/zmp", POINT)]
    with pytest.raises(InputError) as err:
        plan(topics).require()
    msg = str(err.value)
    assert "no right-foot wrench" in msg
    assert "WrenchStamped topics seen: /left_foot" in msg
    assert "/ft_x" in msg
    assert "--right TOPIC" in msg


def test_all_problems_in_one_message() -> None:
    with pytest.raises(InputError) as err:
        plan([topic("/joint_states", "sensor_msgs/msg/JointState")]).require()
    msg = str(err.value)
    for flag in ("--imu", "--left", "--right", "--zmp"):
        assert flag in msg
    assert "\n" not in msg


def test_override_errors() -> None:
    with pytest.raises(InputError, match=r"--imu '/nope': no such topic in log.mcap; topics seen: /imu/data"):
        plan(standard(), imu="/nope").require()
    with pytest.raises(InputError, match=r"--zmp '/imu/data' is sensor_msgs/msg/Imu, the ZMP needs"):
        plan(standard(), zmp="/imu/data").require()
    with pytest.raises(InputError, match=r"--right and --left both name '/left_foot/wrench'"):
        plan(standard(), left="/left_foot/wrench", right="/left_foot/wrench").require()


def test_long_topic_lists_are_shortened() -> None:
    many = [topic(f"/joint_{k}", "std_msgs/msg/Float64") for k in range(40)]
    with pytest.raises(InputError, match=r"\(28 more\)"):
        plan(many).require()


POSE = "geometry_msgs/msg/PoseStamped"


def test_config_only_roles_name_the_config_key_not_a_flag() -> None:
    """left_pose, right_pose, tf, tf_static have no flag: the fix is a vsfs.toml line."""
    topics = [*standard(), topic("/lf/pose", POSE)]
    msg = plan(topics, left_pose="/nope").problems[0]
    assert msg.startswith("[channels] left_pose '/nope': no such topic in log.mcap")
    msg = plan(topics, right_pose="/imu/data").problems[0]
    assert msg.startswith(
        "[channels] right_pose '/imu/data' is sensor_msgs/msg/Imu, the right-foot pose needs"
    )
    assert '[channels] right_pose = { topic = "/imu/data", ... }' in msg
    msg = plan(topics, tf="/zmp").problems[0]
    assert (
        msg == "[channels] tf '/zmp' is geometry_msgs/msg/PointStamped, the TF needs tf2_msgs/msg/TFMessage"
    )
    two = [*standard(), topic("/left_foot/pose", POSE), topic("/l_foot/pose", POSE)]
    msg = plan(two).problems[0]
    assert msg.endswith('choose one with [channels] left_pose = "TOPIC"')
    result = plan(two, left_pose="/l_foot/pose")
    why = {t.topic: t.reason for t in result.topics}
    assert why["/l_foot/pose"] == "[channels] left_pose"
    assert why["/left_foot/pose"] == "left_pose chosen by [channels] left_pose"
    for problem in (*plan(topics, left_pose="/nope").problems, *plan(two).problems):
        assert "--left_pose" not in problem
        assert "--tf" not in problem


def test_one_topic_feeds_several_roles_through_field_paths() -> None:
    state = topic("/robot/state", "my_robot_msgs/msg/State")
    paths = (("left", (("force", "feet[0].wrench.force"),)), ("right", (("force", "feet[1].wrench.force"),)))
    topics = [topic("/imu/data", IMU), state, topic("/zmp", POINT)]
    result = plan_mapping(topics, ChannelParams(left="/robot/state", right="/robot/state", paths=paths), "x")
    assert result.require() == {
        "left": "/robot/state",
        "right": "/robot/state",
        "imu": "/imu/data",
        "zmp": "/zmp",
    }
    assert {t.topic: t.reason for t in result.topics}["/robot/state"] == "--left + --right (field paths)"
    one = ChannelParams(left="/left_foot/wrench", right="/left_foot/wrench", paths=paths[:1])
    with pytest.raises(
        InputError, match="both name '/left_foot/wrench'; each role needs its own topic, unless"
    ):
        plan_mapping(standard(), one, "x").require()
