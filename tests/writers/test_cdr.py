"""The vectorized CDR layouts match rosbags' reference serializer byte for byte."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.writers import cdr
from vsfs_cli.writers.mcap_writer import CONTACT_TYPE, typestore

STORE = typestore()
T = STORE.types
STAMPS = np.array([1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789, -1_500_000_000], dtype=np.int64)
FRAMES = ["", "w", "world", "abcdefg", "abcdefgh", "base_link_frame"]


def header(ns: int, frame: str):
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame
    )


def vec(cls: str, v) -> object:
    return T[cls](*map(float, v))


@pytest.mark.parametrize("frame", FRAMES)
def test_wrench_matches_rosbags(frame: str) -> None:
    rng = np.random.default_rng(1)
    force, torque = rng.normal(size=(len(STAMPS), 3)), rng.normal(size=(len(STAMPS), 3))
    msgs = cdr.stamped(STAMPS, frame, cdr.WRENCH_BODY)
    msgs["force"], msgs["torque"] = force, torque
    for k, row in enumerate(cdr.as_bytes(msgs)):
        ref = T["geometry_msgs/msg/WrenchStamped"](
            header=header(STAMPS[k], frame),
            wrench=T["geometry_msgs/msg/Wrench"](
                force=vec("geometry_msgs/msg/Vector3", force[k]),
                torque=vec("geometry_msgs/msg/Vector3", torque[k]),
            ),
        )
        assert row.tobytes() == bytes(STORE.serialize_cdr(ref, "geometry_msgs/msg/WrenchStamped"))


@pytest.mark.parametrize("frame", FRAMES)
def test_point_matches_rosbags(frame: str) -> None:
    p = np.random.default_rng(2).normal(size=(len(STAMPS), 3))
    for k, row in enumerate(cdr.as_bytes(cdr.point(STAMPS, frame, p))):
        ref = T["geometry_msgs/msg/PointStamped"](
            header=header(STAMPS[k], frame), point=vec("geometry_msgs/msg/Point", p[k])
        )
        assert row.tobytes() == bytes(STORE.serialize_cdr(ref, "geometry_msgs/msg/PointStamped"))


@pytest.mark.parametrize("frame", FRAMES)
def test_imu_matches_rosbags(frame: str) -> None:
    rng = np.random.default_rng(3)
    msgs = cdr.stamped(STAMPS, frame, cdr.IMU_BODY)
    vals = {name: rng.normal(size=(len(STAMPS), count)) for name, _, count in cdr.IMU_BODY}
    for name, v in vals.items():
        msgs[name] = v
    for k, row in enumerate(cdr.as_bytes(msgs)):
        ref = T["sensor_msgs/msg/Imu"](
            header=header(STAMPS[k], frame),
            orientation=vec("geometry_msgs/msg/Quaternion", vals["orientation"][k]),
            orientation_covariance=vals["orientation_covariance"][k],
            angular_velocity=vec("geometry_msgs/msg/Vector3", vals["angular_velocity"][k]),
            angular_velocity_covariance=vals["angular_velocity_covariance"][k],
            linear_acceleration=vec("geometry_msgs/msg/Vector3", vals["linear_acceleration"][k]),
            linear_acceleration_covariance=vals["linear_acceleration_covariance"][k],
        )
        assert row.tobytes() == bytes(STORE.serialize_cdr(ref, "sensor_msgs/msg/Imu"))


@pytest.mark.parametrize("frame", FRAMES)
def test_contact_matches_rosbags(frame: str) -> None:
    n = len(STAMPS)
    flags = np.arange(n * 4).reshape(n, 4) % 3 == 0
    phase = (np.arange(n) % 4).astype(np.uint8)
    alpha = np.linspace(-1, 1, n)
    msgs = cdr.stamped(STAMPS, frame, cdr.CONTACT_BODY)
    msgs["left"], msgs["right"], msgs["slip_left"], msgs["slip_right"] = flags.T
    msgs["phase"], msgs["alpha"] = phase, alpha
    for k, row in enumerate(cdr.as_bytes(msgs)):
        ref = T[CONTACT_TYPE](
            header=header(STAMPS[k], frame),
            left=bool(flags[k, 0]),
            right=bool(flags[k, 1]),
            phase=int(phase[k]),
            slip_left=bool(flags[k, 2]),
            slip_right=bool(flags[k, 3]),
            alpha=float(alpha[k]),
        )
        assert row.tobytes() == bytes(STORE.serialize_cdr(ref, CONTACT_TYPE))


def test_stamp_out_of_int32_range_is_refused() -> None:
    with pytest.raises(ValueError, match="int32"):
        cdr.stamped(np.array([2**31 * 1_000_000_000], dtype=np.int64), "world", cdr.POINT_BODY)
