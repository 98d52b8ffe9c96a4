"""The one table of roles and their fields: the fields a reader fills per role (required and
optional), the CSV input's column names built from them, and for field paths which keys (what a path
points at) each role takes and the fields each key fills. Readers, the aligner, the config loader, the
CSV reader and the simulator all read them from here.
"""

from __future__ import annotations

import re

# The roles the estimator needs, and the fields a reader fills for each. Optional fields may be
# absent from Channel.fields.
SIGNAL_ROLES: tuple[str, ...] = ("imu", "left", "right", "zmp")
ROLE_FIELDS: dict[str, tuple[str, ...]] = {
    "imu": ("ax", "ay", "az", "qw", "qx", "qy", "qz"),
    "left": ("fx", "fy", "fz", "tx", "ty", "tz"),
    "right": ("fx", "fy", "fz", "tx", "ty", "tz"),
    "zmp": ("x", "y"),
}
REQUIRED_FIELDS: dict[str, tuple[str, ...]] = {
    "imu": ("ax", "ay", "az"),
    "left": ("fx", "fy", "fz"),
    "right": ("fx", "fy", "fz"),
    "zmp": ("x", "y"),
}
# all of a group or none: the IMU orientation, a foot's torques
OPTIONAL_FIELDS: dict[str, tuple[str, ...]] = {
    role: tuple(f for f in fields if f not in REQUIRED_FIELDS[role])
    for role, fields in ROLE_FIELDS.items()
    if len(fields) > len(REQUIRED_FIELDS[role])
}
POSE_FIELDS: tuple[str, ...] = ("x", "y", "z")  # left_pose, right_pose: a foot's position
# The IMU's angular velocity (rad/s, IMU frame), a group of its own: only the fused detector reads it.
GYRO_FIELDS: tuple[str, ...] = ("wx", "wy", "wz")

# The CSV input: one column per role field, named <role>_<field>, after the time column.
CSV_TIME_COLUMNS: tuple[str, ...] = ("time_s", "stamp_ns")
CSV_REQUIRED_COLUMNS: dict[str, tuple[str, ...]] = {
    role: tuple(f"{role}_{f}" for f in fields) for role, fields in REQUIRED_FIELDS.items()
}
CSV_OPTIONAL_COLUMNS: dict[str, tuple[str, ...]] = {
    role: tuple(f"{role}_{f}" for f in fields) for role, fields in OPTIONAL_FIELDS.items()
}
CSV_GYRO_COLUMNS: tuple[str, ...] = tuple(f"imu_{f}" for f in GYRO_FIELDS)
CSV_ROLE_COLUMNS: tuple[str, ...] = tuple(f"{r}_{f}" for r, fields in ROLE_FIELDS.items() for f in fields)

# Path keys: what each one points at, and the fields it fills.
VECTOR_KEYS: dict[str, tuple[str, ...]] = {
    "acceleration": ("ax", "ay", "az"),
    "force": ("fx", "fy", "fz"),
    "torque": ("tx", "ty", "tz"),
    "point": ("x", "y"),
    "position": ("x", "y", "z"),
    "angular_velocity": GYRO_FIELDS,
}
QUAT_KEYS: dict[str, tuple[str, ...]] = {"orientation": ("qw", "qx", "qy", "qz")}
PATH_KEYS: tuple[str, ...] = ("stamp", *VECTOR_KEYS, *QUAT_KEYS)

# Which keys each role takes, the required ones first.
ROLE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "imu": (("acceleration",), ("orientation", "angular_velocity", "stamp")),
    "left": (("force",), ("torque", "stamp")),
    "right": (("force",), ("torque", "stamp")),
    "zmp": (("point",), ("stamp",)),
    "left_pose": (("position",), ("orientation", "stamp")),
    "right_pose": (("position",), ("orientation", "stamp")),
}

_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def parse_path(path: str) -> tuple[str | int, ...]:
    """'feet[0].wrench.force' -> ('feet', 0, 'wrench', 'force'). ValueError if malformed."""
    steps: list[str | int] = []
    for part in path.strip().split("."):
        m = _STEP.fullmatch(part)
        if m is None:
            raise ValueError(f"bad step {part!r}: use names and [index], e.g. feet[0].wrench.force")
        steps.append(m.group(1))
        steps += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return tuple(steps)
