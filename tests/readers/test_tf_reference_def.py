"""readers/transforms.py's reference TransformStamped definition is written out (loading a rosbags
store imports every ROS 2 distribution's types, 0.2 s a read): pinned here to what the stores
generate, so a rosbags upgrade that changes it fails loudly; and `standard_tf` still tells the
standard TFMessage schema from others."""

from __future__ import annotations

import pytest
from rosbags.typesys import Stores, get_typestore

from vsfs_cli.readers.transforms import TRANSFORM_STAMPED_DEF, standard_tf
from vsfs_cli.sim.bags import _ros1_store


@pytest.mark.parametrize(("store", "ros_version"), [(Stores.ROS2_HUMBLE, 2), (Stores.ROS1_NOETIC, 1)])
def test_the_reference_is_the_stores_definition(store: Stores, ros_version: int) -> None:
    text, _ = get_typestore(store).generate_msgdef(
        "geometry_msgs/msg/TransformStamped", ros_version=ros_version
    )
    assert TRANSFORM_STAMPED_DEF[ros_version] == text


@pytest.mark.parametrize(
    ("store", "ros_version", "encoding"), [(Stores.ROS2_HUMBLE, 2, "cdr"), (Stores.ROS1_NOETIC, 1, "ros1")]
)
def test_the_stores_tfmessage_is_standard_and_a_changed_one_is_not(
    store: Stores, ros_version: int, encoding: str
) -> None:
    types = get_typestore(store) if ros_version == 2 else _ros1_store()  # Noetic's store lacks tf2_msgs
    text, _ = types.generate_msgdef("tf2_msgs/msg/TFMessage", ros_version=ros_version)
    schema = "ros2msg" if encoding == "cdr" else "ros1msg"
    assert standard_tf(encoding, schema, text.encode())
    assert not standard_tf(encoding, schema, text.replace("float64 w", "float32 w").encode())
    assert not standard_tf(encoding, schema, text.replace("string child_frame_id", "string child").encode())
    other = "ros1" if encoding == "cdr" else "cdr"
    assert not standard_tf(other, schema, text.encode())  # the schema's encoding must fit the messages'
