"""The one table of roles and field paths: which keys (what a field path points at) each role takes,
and the fields each key fills. Readers, the config loader and the CSV reader all read it from here.
"""

from __future__ import annotations

import re

# Path keys: what each one points at, and the fields it fills.
VECTOR_KEYS: dict[str, tuple[str, ...]] = {
    "acceleration": ("ax", "ay", "az"),
    "force": ("fx", "fy", "fz"),
    "torque": ("tx", "ty", "tz"),
    "point": ("x", "y"),
    "position": ("x", "y", "z"),
}
QUAT_KEYS: dict[str, tuple[str, ...]] = {"orientation": ("qw", "qx", "qy", "qz")}
PATH_KEYS: tuple[str, ...] = ("stamp", *VECTOR_KEYS, *QUAT_KEYS)

# Which keys each role takes, the required ones first.
ROLE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "imu": (("acceleration",), ("orientation", "stamp")),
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
