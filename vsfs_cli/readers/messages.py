"""ROS message -> role fields, format-neutral: MCAP, ROS 1 and ROS 2 bag readers all use it.

A decoded message is any object with the ROS field names as attributes (rosbags' generated classes).
Extraction works on a whole channel at once and returns numpy arrays; the header stamp becomes
`header_ns`, the caller supplies the log time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from vsfs_cli.signals import F64, I64

IMU = "sensor_msgs/msg/Imu"
WRENCH = "geometry_msgs/msg/WrenchStamped"
POINT = "geometry_msgs/msg/PointStamped"


def normalize_msgtype(name: str) -> str:
    """'sensor_msgs/Imu' (ROS 1) or 'sensor_msgs/msg/Imu' (ROS 2) -> 'sensor_msgs/msg/Imu'."""
    parts = name.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    return name.strip()


def stamps_ns(secs: ArrayLike, nsecs: ArrayLike) -> I64:
    return np.asarray(secs, dtype=np.int64) * 1_000_000_000 + np.asarray(nsecs, dtype=np.int64)


def _stamp(msg: Any) -> tuple[int, int]:
    stamp = msg.header.stamp  # rosbags gives ROS 1 times the ROS 2 shape too: sec, nanosec
    return stamp.sec, stamp.nanosec


def _imu(msgs: Sequence[Any]) -> tuple[I64, dict[str, F64]]:
    rows = np.array(
        [
            (
                *_stamp(m),
                m.linear_acceleration.x,
                m.linear_acceleration.y,
                m.linear_acceleration.z,
                m.orientation.w,
                m.orientation.x,
                m.orientation.y,
                m.orientation.z,
                m.orientation_covariance[0],
            )
            for m in msgs
        ],
        dtype=np.float64,
    ).reshape(-1, 10)
    header = stamps_ns(rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64))
    fields = {"ax": rows[:, 2], "ay": rows[:, 3], "az": rows[:, 4]}
    fields.update(orientation_fields(rows[:, 5:9], rows[:, 9]))
    return header, fields


def orientation_fields(quat: F64, cov0: F64) -> dict[str, F64]:
    """qw..qz, with NaN where the orientation is invalid; {} when no sample has one.

    sensor_msgs/Imu says orientation_covariance[0] == -1 means "no orientation"; an all-zero
    quaternion is what drivers without an orientation estimate publish in practice.
    """
    invalid = (cov0 == -1.0) | ~np.any(quat != 0.0, axis=1)
    if invalid.all():
        return {}
    quat = quat.copy()
    quat[invalid] = np.nan
    return {"qw": quat[:, 0], "qx": quat[:, 1], "qy": quat[:, 2], "qz": quat[:, 3]}


def _wrench(msgs: Sequence[Any]) -> tuple[I64, dict[str, F64]]:
    rows = np.array(
        [
            (
                *_stamp(m),
                m.wrench.force.x,
                m.wrench.force.y,
                m.wrench.force.z,
                m.wrench.torque.x,
                m.wrench.torque.y,
                m.wrench.torque.z,
            )
            for m in msgs
        ],
        dtype=np.float64,
    ).reshape(-1, 8)
    header = stamps_ns(rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64))
    names = ("fx", "fy", "fz", "tx", "ty", "tz")
    return header, {name: rows[:, 2 + i] for i, name in enumerate(names)}


def _point(msgs: Sequence[Any]) -> tuple[I64, dict[str, F64]]:
    rows = np.array([(*_stamp(m), m.point.x, m.point.y) for m in msgs], dtype=np.float64).reshape(-1, 4)
    header = stamps_ns(rows[:, 0].astype(np.int64), rows[:, 1].astype(np.int64))
    return header, {"x": rows[:, 2], "y": rows[:, 3]}


Extractor = Callable[[Sequence[Any]], tuple[I64, dict[str, F64]]]

# msgtype -> extractor of (header_ns, fields). Adding a type (e.g. geometry_msgs/msg/Wrench) is one entry.
EXTRACTORS: dict[str, Extractor] = {IMU: _imu, WRENCH: _wrench, POINT: _point}

# Which message types can feed which role.
ROLE_TYPES: dict[str, tuple[str, ...]] = {
    "imu": (IMU,),
    "left": (WRENCH,),
    "right": (WRENCH,),
    "zmp": (POINT,),
}


def extract(msgtype: str, msgs: Sequence[Any]) -> tuple[I64, dict[str, F64]]:
    """Decoded messages of one channel -> (header_ns (n,), {field: (n,)}).

    header_ns is 0 where a message carries no stamp; see `fill_missing_stamps`.
    """
    return EXTRACTORS[normalize_msgtype(msgtype)](msgs)


def fill_missing_stamps(header_ns: I64, log_ns: I64) -> tuple[I64, bool]:
    """Header stamps left at zero by the publisher -> the log time. Returns (stamps, any_filled)."""
    unset = header_ns == 0
    if not unset.any():
        return header_ns, False
    return np.where(unset, log_ns, header_ns), True
