"""The robot layout of the physics log: the biped's frames as a real robot's robot_state_publisher and
drivers publish them (`vsfs simulate --engine physics --tf-layout robot`).

- /tf_static: base_link -> imu_link (the IMU mounted upside down, turned 90° about z and offset from
  the torso's origin), base_link -> l_hip, r_hip (the fixed hip frames), <leg>_foot_link -> <leg>_sole
  (the sole centres) and <leg>_foot_link -> <leg>_ft (the ankle F/T sensors, turned about z).
- /tf, one message per joint-state tick: odom -> base_link (the leg odometry) and every moving joint,
  each leg a chain of joint links from the encoders. With fewer than FULL_LEGS transforms a message
  the legs are the 3-link chain hip (yaw·roll·pitch, the axes intersect) -> knee -> ankle (pitch·roll),
  else one link per joint as in the MuJoCo model; then the arms and the head, which the MuJoCo model
  does not have (they swing with the gait, only to be published), and as many elbow, wrist, camera
  and finger links as make up the count.

A joint's transform is its origin in the parent link and the rotations about its axes, in order:
x_parent = p + R x_child (quaternions w, x, y, z). Numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vsfs_cli.model.rotation import conjugate, quat_mul
from vsfs_cli.sim.physics.model import ANKLE_HEIGHT, FT_HEIGHT, HIP_WIDTH, JOINTS, PREFIX, SHANK, THIGH

F64 = np.ndarray
MIN_TRANSFORMS = 11  # odom -> base, two 3-link legs, two arms, neck and head
FULL_LEGS = 17  # from here on, one link per leg joint: odom, 2 x 6, arms, neck, head
FINGERS = 100
MAX_TRANSFORMS = FULL_LEGS + 5 + FINGERS  # elbows, wrists, a camera and the fingers
IMU_OFFSET = (0.06, -0.04, 0.15)  # m, the IMU's origin in base_link
IMU_QUAT = (0.0, math.sqrt(0.5), -math.sqrt(0.5), 0.0)  # upside down (180° about x), then 90° about z
FT_YAW_DEG = {"left": 90.0, "right": -90.0}  # the F/T sensors' axes, turned about the ankle's z
ARM_SWING = 0.6  # shoulder pitch per rad of the other leg's hip pitch (arms swing against the legs)
UPPER = "base_link"
SENSOR = {leg: f"{PREFIX[leg]}ft" for leg in PREFIX}
SOLE = {leg: f"{PREFIX[leg]}sole" for leg in PREFIX}


@dataclass(frozen=True)
class Link:
    """One edge of the tree. Moving: its angles are `source` (a joint's name, or a synthetic motion
    of the arms, head and fingers: 'arm:<leg>', 'wave:<period s>:<amplitude rad>:<offset rad>')."""

    parent: str
    child: str
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axes: str = ""  # rotation axes in order, e.g. "zxy"; "" for a fixed link
    sources: tuple[str, ...] = ()
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # a fixed link's rotation


def _yaw(deg: float) -> tuple[float, float, float, float]:
    half = math.radians(deg) / 2
    return (math.cos(half), 0.0, 0.0, math.sin(half))


def static_links() -> tuple[Link, ...]:
    links = [Link(UPPER, "imu_link", IMU_OFFSET, quat=IMU_QUAT)]
    for leg, p in PREFIX.items():
        y = HIP_WIDTH if leg == "left" else -HIP_WIDTH
        links.append(Link(UPPER, f"{p}hip", (0.0, y, 0.0)))
    for leg, p in PREFIX.items():
        foot = f"{p}foot_link"
        links.append(Link(foot, SOLE[leg], (0.0, 0.0, -ANKLE_HEIGHT)))
        links.append(
            Link(foot, SENSOR[leg], (0.0, 0.0, -(ANKLE_HEIGHT - FT_HEIGHT)), quat=_yaw(FT_YAW_DEG[leg]))
        )
    return tuple(links)


def _leg(leg: str, full: bool) -> list[Link]:
    p = PREFIX[leg]
    j = [f"{p}{name}" for name in JOINTS]
    thigh, shank, foot = f"{p}thigh", f"{p}shank", f"{p}foot_link"
    if not full:
        return [Link(f"{p}hip", thigh, axes="zxy", sources=tuple(j[:3])),
                Link(thigh, shank, (0.0, 0.0, -THIGH), "y", (j[3],)),
                Link(shank, foot, (0.0, 0.0, -SHANK), "yx", tuple(j[4:]))]  # fmt: skip
    yaw, roll, ankle = f"{p}hip_yaw_link", f"{p}hip_roll_link", f"{p}ankle_link"
    return [
        Link(f"{p}hip", yaw, axes="z", sources=(j[0],)),
        Link(yaw, roll, axes="x", sources=(j[1],)),
        Link(roll, thigh, axes="y", sources=(j[2],)),
        Link(thigh, shank, (0.0, 0.0, -THIGH), "y", (j[3],)),
        Link(shank, ankle, (0.0, 0.0, -SHANK), "y", (j[4],)),
        Link(ankle, foot, axes="x", sources=(j[5],)),
    ]


def _extras() -> list[Link]:
    """Links beyond the minimum, in the order they are added: elbows, wrists, a camera, then fingers."""
    out = [
        Link(f"{p}upper_arm", f"{p}forearm", (0.0, 0.0, -0.25), "y", ("wave:0.9:0.2:-0.4",))
        for p in ("l_", "r_")
    ]
    out += [
        Link(f"{p}forearm", f"{p}hand", (0.0, 0.0, -0.22), "z", ("wave:1.8:0.1:0",)) for p in ("l_", "r_")
    ]
    out.append(Link("head_link", "camera_link", (0.08, 0.0, 0.05), "y", ("wave:4:0.02:0.2",)))
    for k in range(FINGERS):
        p = ("l_", "r_")[k % 2]
        out.append(Link(f"{p}hand", f"{p}finger{k // 2}_link", (0.02 * (k // 2 % 4), 0.0, -0.08), "y",
                        (f"wave:{1.1 + 0.1 * k:.1f}:0.3:0.4",)))  # fmt: skip
    return out


def moving_links(transforms: int) -> tuple[Link, ...]:
    """The links of one /tf message (odom -> base_link first, then `transforms` - 1 joints)."""
    if not MIN_TRANSFORMS <= transforms <= MAX_TRANSFORMS:
        raise ValueError(f"the robot layout has {MIN_TRANSFORMS} to {MAX_TRANSFORMS} transforms a message")
    full = transforms >= FULL_LEGS
    links = [Link("odom", UPPER, sources=("odom",))]
    links += _leg("left", full) + _leg("right", full)
    links += [Link(UPPER, "l_upper_arm", (0.0, 0.17, 0.36), "y", ("arm:right",)),
              Link(UPPER, "r_upper_arm", (0.0, -0.17, 0.36), "y", ("arm:left",)),
              Link(UPPER, "neck_link", (0.0, 0.0, 0.45), "z", ("wave:7:0.1:0",)),
              Link("neck_link", "head_link", (0.0, 0.0, 0.08), "y", ("wave:3:0.03:0.05",))]  # fmt: skip
    links += _extras()[: transforms - len(links)]
    return tuple(links)


def quat_rotate(q: F64, v: F64) -> F64:
    """R(q) v for (..., 4) unit quaternions and (..., 3) vectors. Not model.rotation.rotate: that one
    goes by the rotation matrix, which rounds otherwise (up to 2e-15), and the simulated logs must stay
    the bytes they were."""
    u, w = q[..., 1:], q[..., :1]
    t = 2.0 * np.cross(u, v)
    return np.asarray(v + w * t + np.cross(u, t))


def axis_quat(axis: str, angle: F64) -> F64:
    """(N, 4) rotations by `angle` (N,) about the body axis x, y or z."""
    q = np.zeros((len(angle), 4))
    q[:, 0] = np.cos(angle / 2)
    q[:, 1 + "xyz".index(axis)] = np.sin(angle / 2)
    return q


def _angle(source: str, joints: dict[str, F64], t: F64) -> F64:
    kind, _, rest = source.partition(":")
    if kind == "arm":  # the shoulder swings against the hip of the other leg
        return np.asarray(ARM_SWING * joints[f"{PREFIX[rest]}hip_pitch"])
    if kind == "wave":
        period, amplitude, offset = (float(v) for v in rest.split(":"))
        return np.asarray(offset + amplitude * np.sin(2 * np.pi * t / period))
    return joints[source]


def link_poses(
    links: tuple[Link, ...], joints: dict[str, F64], t: F64, odom: tuple[F64, F64] | None = None
) -> dict[str, tuple[F64, F64]]:
    """Per link's child: (translation (N, 3), rotation (N, 4)) in its parent, at the N rows of the joint
    angles `joints` (name -> (N,)) and times `t` (N,) s; odom: the base's (position, quaternion)."""
    n = len(t)
    out = {}
    for link in links:
        if link.sources == ("odom",):
            if odom is None:
                continue
            out[link.child] = (np.asarray(odom[0]), np.asarray(odom[1]))
            continue
        q = np.tile(np.asarray(link.quat, dtype=float), (n, 1))
        for axis, source in zip(link.axes, link.sources, strict=True):
            q = quat_mul(q, axis_quat(axis, _angle(source, joints, t)))
        out[link.child] = (np.tile(np.asarray(link.origin, dtype=float), (n, 1)), q)
    return out


def pose_in(
    poses: dict[str, tuple[F64, F64]], parents: dict[str, str], ancestor: str, frame: str
) -> tuple[F64, F64]:
    """The pose of `frame` in `ancestor`, composed from the link poses (child -> (p, q)) up the tree."""
    p, q = poses[frame]
    node = parents[frame]
    while node != ancestor:
        pe, qe = poses[node]
        p, q = quat_rotate(qe, p) + pe, quat_mul(qe, q)
        node = parents[node]
    return p, q


def lever_arm(acc: F64, gyro: F64, quat: F64) -> F64:
    """The specific force at the IMU's point, in the base's axes, from the base's `acc` and angular
    velocity `gyro` (N, 3, base axes) and its orientation `quat` (N, 4, base to world), 1 ms rows:
    a = a_base + α × r + ω × (ω × r), r = IMU_OFFSET. Taken as the rate of u = R (ω × r), the point's
    velocity relative to the base's origin, by central differences: centred on the gyro's samples, as
    a real IMU reads both at one instant (a forward difference, a half step later, put the touchdowns'
    jolts half a step away from the gyro's, which the analysis then saw as motion)."""
    r = np.asarray(IMU_OFFSET)
    u = quat_rotate(quat, np.cross(gyro, r))  # world
    du = np.gradient(u, 0.001, axis=0)
    inv = conjugate(quat)
    return np.asarray(acc + quat_rotate(inv, du))


def to_imu_axes(acc: F64, gyro: F64, quat: F64) -> tuple[F64, F64, F64]:
    """Readings in the base's axes (acc, gyro (N, 3); quat (N, 4) base to world) as the turned IMU gives
    them: in its own axes, and its own frame's orientation in the world."""
    q_bi = np.tile(np.asarray(IMU_QUAT), (len(acc), 1))
    inv = conjugate(q_bi)
    return quat_rotate(inv, acc), quat_rotate(inv, gyro), quat_mul(quat, q_bi)
