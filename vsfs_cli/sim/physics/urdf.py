"""The biped's URDF: the MuJoCo model's kinematic tree as robot_state_publisher would be given it.

Links and joints of the robot layout (robot.py) with one link per leg joint (the MuJoCo bodies:
hip yaw, roll, pitch, knee, ankle pitch, roll), and as fixed joints the frames robot.py puts on
/tf_static: the turned, offset IMU, the hip frames, the soles and the turned F/T sensor frames. No
inertia or geometry: the analysis reads only the kinematics. Numbers written to full precision, so a
log's joint-state kinematics give the poses its TF would have carried.
"""

from __future__ import annotations

import math

from vsfs_cli.sim.physics import robot
from vsfs_cli.sim.physics.model import JOINTS, PREFIX

AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}
JOINT_LIMIT = 3.0  # rad, generous: the gait stays far inside


def quat_rpy(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """A w, x, y, z quaternion as URDF's roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    w, x, y, z = q
    r20 = 2 * (x * z - w * y)
    r21, r22 = 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    r10, r00 = 2 * (x * y + w * z), 1 - 2 * (y * y + z * z)
    return math.atan2(r21, r22), math.asin(max(-1.0, min(1.0, -r20))), math.atan2(r10, r00)


def _num(v: float) -> str:
    return repr(float(v) + 0.0)  # full precision, no -0.0


def _origin(xyz: tuple[float, ...], q: tuple[float, float, float, float]) -> str:
    rpy = quat_rpy(q)
    return f'<origin xyz="{" ".join(map(_num, xyz))}" rpy="{" ".join(map(_num, rpy))}"/>'


def biped_urdf(name: str = "vsfs_biped") -> str:
    """The URDF text of the simulated biped (the robot layout's frame names)."""
    joint_names = {f"{p}{j}" for p in PREFIX.values() for j in JOINTS}
    legs = [link for link in robot.moving_links(robot.FULL_LEGS) if set(link.sources) <= joint_names]
    fixed = robot.static_links()
    links = dict.fromkeys([robot.UPPER] + [n for link in (*fixed, *legs) for n in (link.parent, link.child)])
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    lines += [f'  <link name="{link}"/>' for link in links]
    for link in fixed:
        lines += [f'  <joint name="{link.child}_joint" type="fixed">', f'    <parent link="{link.parent}"/>',
                  f'    <child link="{link.child}"/>', f"    {_origin(link.origin, link.quat)}",
                  "  </joint>"]  # fmt: skip
    for link in legs:
        (joint,), axis = link.sources, link.axes
        lines += [f'  <joint name="{joint}" type="revolute">', f'    <parent link="{link.parent}"/>',
                  f'    <child link="{link.child}"/>', f"    {_origin(link.origin, link.quat)}",
                  f'    <axis xyz="{AXES[axis]}"/>',
                  f'    <limit lower="{-JOINT_LIMIT}" upper="{JOINT_LIMIT}" effort="300" velocity="20"/>',
                  "  </joint>"]  # fmt: skip
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
