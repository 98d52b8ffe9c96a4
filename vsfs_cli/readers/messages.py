"""ROS message -> role fields, format-neutral: MCAP, ROS 1 and ROS 2 bag readers all use it.

A decoded message is any object with the ROS field names as attributes (rosbags' generated classes,
or JSON objects turned into namespaces). Extraction works on a whole channel at once and returns numpy
arrays; the header stamp becomes `header_ns` (0 where a message has none), the caller supplies the log
time.

Every type is read through *field paths*: `force = "wrench.force"` says where the force vector is.
The known types have default paths (`DEFAULT_PATHS`); any other type works through paths in the config,
e.g. `[channels] left = { topic = "/robot/state", force = "feet[0].wrench.force" }`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from vsfs_cli.model.roles import ROLE_KEYS, VECTOR_KEYS, parse_path
from vsfs_cli.model.signals import F64, I64

IMU = "sensor_msgs/msg/Imu"
WRENCH = "geometry_msgs/msg/WrenchStamped"
WRENCH_UNSTAMPED = "geometry_msgs/msg/Wrench"
POINT = "geometry_msgs/msg/PointStamped"
VECTOR = "geometry_msgs/msg/Vector3Stamped"
POSE = "geometry_msgs/msg/PoseStamped"
TF = "tf2_msgs/msg/TFMessage"
JOINT_STATE = "sensor_msgs/msg/JointState"
STRING = "std_msgs/msg/String"

DEFAULT_PATHS: dict[str, dict[str, str]] = {
    IMU: {
        "stamp": "header.stamp",
        "acceleration": "linear_acceleration",
        "orientation": "orientation",
        "angular_velocity": "angular_velocity",
    },
    WRENCH: {"stamp": "header.stamp", "force": "wrench.force", "torque": "wrench.torque"},
    WRENCH_UNSTAMPED: {"force": "force", "torque": "torque"},
    POINT: {"stamp": "header.stamp", "point": "point"},
    VECTOR: {"stamp": "header.stamp", "point": "vector"},
    POSE: {"stamp": "header.stamp", "position": "pose.position", "orientation": "pose.orientation"},
}

EXTRACTORS = DEFAULT_PATHS  # the types vsfs reads without field paths (name kept for mcap_fast)

# Which message types can feed which role without field paths.
ROLE_TYPES: dict[str, tuple[str, ...]] = {
    "imu": (IMU,),
    "left": (WRENCH, WRENCH_UNSTAMPED),
    "right": (WRENCH, WRENCH_UNSTAMPED),
    "zmp": (POINT, VECTOR),
    "left_pose": (POSE,),
    "right_pose": (POSE,),
    "tf": (TF,),
    "tf_static": (TF,),
    "joint_states": (JOINT_STATE,),  # kinematics without /tf (readers/urdf.py)
    "robot_description": (STRING,),
}


def normalize_msgtype(name: str) -> str:
    """'sensor_msgs/Imu' (ROS 1) or 'sensor_msgs/msg/Imu' (ROS 2) -> 'sensor_msgs/msg/Imu'."""
    parts = name.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    return name.strip()


def stamps_ns(secs: ArrayLike, nsecs: ArrayLike) -> I64:
    return np.asarray(secs, dtype=np.int64) * 1_000_000_000 + np.asarray(nsecs, dtype=np.int64)


def getter(path: str) -> Callable[[Any], Any]:
    """A function obj -> the value at `path` (attributes, [index] into sequences)."""
    steps = parse_path(path)

    def get(obj: Any) -> Any:
        for step in steps:
            obj = obj[step] if isinstance(step, int) else getattr(obj, step)
        return obj

    return get


def _stamp_ns(stamp: Any) -> int:
    """A Time (sec + nanosec; JSON: nsec; ROS 1 style: secs/nsecs) or an int of ns -> ns."""
    if isinstance(stamp, int | np.integer):
        return int(stamp)
    sec = getattr(stamp, "sec", None)
    if sec is None:
        sec = stamp.secs
    nsec = getattr(stamp, "nanosec", None)
    if nsec is None:
        nsec = getattr(stamp, "nsec", None)
    if nsec is None:
        nsec = stamp.nsecs
    return int(sec) * 1_000_000_000 + int(nsec)


def resolve_paths(msgtype: str, role: str, custom: Mapping[str, str] | None) -> dict[str, str]:
    """The paths for one channel: custom ones over the type's defaults, only the role's keys.
    KeyError naming the missing key if a required one is unknown."""
    base = dict(DEFAULT_PATHS.get(normalize_msgtype(msgtype), {}))
    base.update(custom or {})
    required, optional = ROLE_KEYS[role]
    for key in required:
        if key not in base:
            raise KeyError(key)
    return {k: v for k, v in base.items() if k in required or k in optional}


def extract(msgs: Sequence[Any], paths: Mapping[str, str]) -> tuple[I64, dict[str, F64]]:
    """Decoded messages of one channel -> (header_ns (n,), {field: (n,)}).

    header_ns is 0 where the type has no stamp; see `fill_missing_stamps`. AttributeError, IndexError
    or TypeError if a path does not fit the messages.
    """
    n = len(msgs)
    fields: dict[str, F64] = {}
    header = np.zeros(n, dtype=np.int64)
    for key, path in paths.items():
        get = getter(path)
        if key == "stamp":
            header = np.fromiter((_stamp_ns(get(m)) for m in msgs), dtype=np.int64, count=n)
        elif key in VECTOR_KEYS:
            names = VECTOR_KEYS[key]
            axes = "xyz"[: len(names)]
            rows = np.array([[getattr(v, a) for a in axes] for v in map(get, msgs)], dtype=np.float64)
            rows = rows.reshape(n, len(names))
            fields.update({name: rows[:, i] for i, name in enumerate(names)})
        else:
            rows = np.array([(q.w, q.x, q.y, q.z) for q in map(get, msgs)], dtype=np.float64).reshape(n, 4)
            cov0 = _cov0(msgs, path)
            fields.update(orientation_fields(rows, cov0))
    return header, fields


def _cov0(msgs: Sequence[Any], orientation_path: str) -> F64:
    """orientation_covariance[0] beside the orientation (Imu), or zeros where there is none."""
    parent = orientation_path.rpartition(".")[0]
    get = getter(f"{parent}.orientation_covariance" if parent else "orientation_covariance")
    try:
        return np.fromiter((get(m)[0] for m in msgs), dtype=np.float64, count=len(msgs))
    except (AttributeError, IndexError, TypeError):
        return np.zeros(len(msgs))


def orientation_fields(quat: F64 | Sequence[F64], cov0: F64) -> dict[str, F64]:
    """qw..qz, with NaN where the orientation is invalid; {} when no sample has one.

    quat: (n, 4) rows w, x, y, z, or the four columns (the fast paths decode columns: no stacking).
    sensor_msgs/Imu says orientation_covariance[0] == -1 means "no orientation"; an all-zero
    quaternion is what drivers without an orientation estimate publish in practice.
    """
    cols = [quat[:, i] for i in range(4)] if isinstance(quat, np.ndarray) else list(quat)
    invalid = cov0 == -1.0
    invalid |= (cols[0] == 0.0) & (cols[1] == 0.0) & (cols[2] == 0.0) & (cols[3] == 0.0)
    if invalid.all():
        return {}
    if invalid.any():
        cols = [np.where(invalid, np.nan, c) for c in cols]  # new arrays: the input stays as it was
    return dict(zip(("qw", "qx", "qy", "qz"), cols, strict=True))


def frame_id(msg: Any) -> str:
    """The header's frame_id, or '' for types without a header."""
    header = getattr(msg, "header", None)
    return str(getattr(header, "frame_id", "") or "") if header is not None else ""


def fill_missing_stamps(header_ns: I64, log_ns: I64) -> tuple[I64, bool]:
    """Header stamps left at zero by the publisher -> the log time. Returns (stamps, any_filled)."""
    unset = header_ns == 0
    if not unset.any():
        return header_ns, False
    return np.where(unset, log_ns, header_ns), True
