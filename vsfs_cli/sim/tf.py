"""The TF side of the simulator (GaitSpec.publish_tf, ft_height, wrench_frame): foot frames and
foot-frame wrenches, so logs without a ZMP channel can be tested against the simulator's truth.

Frames: `world -> l_sole, r_sole` (dynamic, /tf: the sole centres, yawed by the heading, z = 0) and
`l_sole -> l_ft, r_sole -> r_ft` (static, /tf_static: the F/T sensors, ft_height above the soles).
A foot's CoP is its sole centre, so the torque about the sensor is τ = (p − r) × f = (d·f_y, −d·f_x, 0).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vsfs_cli.model.rotation import quat_mul, rotate
from vsfs_cli.model.signals import F64, Channel, Transforms
from vsfs_cli.sim.clocks import sample_clock, truth_at
from vsfs_cli.sim.gait import GaitSpec, Leg, Truth

TF_TYPE = "tf2_msgs/msg/TFMessage"
SOLE = {"left": "l_sole", "right": "r_sole"}
SENSOR = {"left": "l_ft", "right": "r_ft"}
TORQUE_LSB = 2.0**-8  # N·m


def foot_wrench(spec: GaitSpec, leg: Leg, fields: dict[str, F64]) -> tuple[dict[str, F64], str]:
    """The world-frame wrench fields as the foot's sensor reports them, and its frame id."""
    f = np.column_stack([fields["fx"], fields["fy"], fields["fz"]])
    frame = "world"
    if spec.wrench_frame == "foot":
        yaw = math.radians(spec.heading_deg)
        c, s = math.cos(yaw), math.sin(yaw)
        f = np.column_stack([c * f[:, 0] + s * f[:, 1], -s * f[:, 0] + c * f[:, 1], f[:, 2]])
        frame = SENSOR[leg]
    d = spec.ft_height
    q = np.round(np.column_stack([d * f[:, 1], -d * f[:, 0]]) / TORQUE_LSB) * TORQUE_LSB
    out = {"fx": f[:, 0], "fy": f[:, 1], "fz": f[:, 2], "tx": q[:, 0] + 0.0, "ty": q[:, 1] + 0.0}
    out["tz"] = np.zeros(len(f))
    return out, frame


def tf_channels(spec: GaitSpec, truth: Truth, rng: np.random.Generator) -> dict[str, Channel]:
    header, log = sample_clock(spec, truth, spec.tf_rate, rng)
    feet = {leg: truth_at(truth, header, truth.foot(leg)) for leg in ("left", "right")}
    fields = {"lx": feet["left"][:, 0], "ly": feet["left"][:, 1],
              "rx": feet["right"][:, 0], "ry": feet["right"][:, 1]}  # fmt: skip
    if spec.tf_base:  # base_link at the CoM, turned as the IMU: the soles as the encoders would see them
        com = truth_at(truth, header, truth.com)
        fields |= {"bx": com[:, 0], "by": com[:, 1]}
        quat = truth_at(truth, header, truth.imu_quat)
        fields |= {
            k: quat[:, i] / np.linalg.norm(quat, axis=1) for i, k in enumerate(("qw", "qx", "qy", "qz"))
        }
    static = {"ft_height": np.array([spec.ft_height])}
    return {
        "tf": Channel("/tf", TF_TYPE, header, log, fields, frame_id="world"),
        "tf_static": Channel("/tf_static", TF_TYPE, header[:1], log[:1], static, frame_id="world"),
    }


def _yaw_quat(spec: GaitSpec) -> tuple[float, float, float, float]:
    half = math.radians(spec.heading_deg) / 2
    return math.cos(half), 0.0, 0.0, math.sin(half)


def edges(
    spec: GaitSpec, channels: dict[str, Channel], role: str, i: int
) -> list[tuple[int, str, str, tuple[float, ...]]]:
    """(stamp_ns, parent, child, (x, y, z, qw, qx, qy, qz)) of message i of the tf / tf_static channel."""
    ch = channels[role]
    stamp = int(ch.header_ns[i])
    if role == "tf_static":
        d = float(ch.fields["ft_height"][0])
        return [(stamp, SOLE[leg], SENSOR[leg], (0.0, 0.0, d, 1.0, 0.0, 0.0, 0.0)) for leg in SOLE]
    q = _yaw_quat(spec)
    f = ch.fields
    if "bx" in f:
        return _base_edges(spec, f, stamp, i, q)
    return [
        (stamp, "world", SOLE["left"], (float(f["lx"][i]), float(f["ly"][i]), 0.0, *q)),
        (stamp, "world", SOLE["right"], (float(f["rx"][i]), float(f["ry"][i]), 0.0, *q)),
    ]


def _base_edges(
    spec: GaitSpec, f: dict[str, F64], stamp: int, i: int, yaw: tuple[float, float, float, float]
) -> list[tuple[int, str, str, tuple[float, ...]]]:
    """world -> base_link -> l_sole, r_sole: the soles in the base frame, R_baseᵀ (sole − base)."""
    qb = np.array([f[k][i] for k in ("qw", "qx", "qy", "qz")])
    base = np.array([f["bx"][i], f["by"][i], spec.com_height])
    inv = qb * np.array([1.0, -1.0, -1.0, -1.0])
    out = [(stamp, "world", "base_link", (*base.tolist(), *qb.tolist()))]
    q_sole = quat_mul(inv[None], np.array([yaw]))[0]
    for leg, (x, y) in (("left", (f["lx"][i], f["ly"][i])), ("right", (f["rx"][i], f["ry"][i]))):
        r = rotate(inv[None], (np.array([x, y, 0.0]) - base)[None])[0]
        out.append((stamp, "base_link", SOLE[leg], (*r.tolist(), *q_sole.tolist())))
    return out


def transforms(spec: GaitSpec, channels: dict[str, Channel]) -> Transforms:
    """Every TF edge of the simulation, as a reader hands them on."""
    rows = []
    for role in ("tf", "tf_static"):
        ch = channels[role]
        for i in range(len(ch)):
            rows += [(e, int(ch.log_ns[i]), role == "tf_static") for e in edges(spec, channels, role, i)]
    values = np.array([e[3] for e, _, _ in rows], dtype=np.float64)
    return Transforms.from_names(
        [e[1] for e, _, _ in rows],
        [e[2] for e, _, _ in rows],
        stamp_ns=np.array([e[0] for e, _, _ in rows], dtype=np.int64),
        log_ns=np.array([t for _, t, _ in rows], dtype=np.int64),
        translation=values[:, :3],
        rotation=values[:, 3:],
        static=np.array([s for _, _, s in rows], dtype=bool),
    )


def tf_message(
    spec: GaitSpec, channels: dict[str, Channel], store: Any, role: str, i: int, header: Any
) -> Any:
    """Message i of the tf / tf_static channel as a TFMessage of `store`; header(stamp, frame, seq)."""
    return edges_message(store, edges(spec, channels, role, i), i, header)


def edges_message(
    store: Any, rows: list[tuple[int, str, str, tuple[float, ...]]], i: int, header: Any
) -> Any:
    """A TFMessage of `store` from (stamp_ns, parent, child, (x, y, z, qw, qx, qy, qz)) rows."""
    types = store.types
    out = []
    for stamp, parent, child, (x, y, z, qw, qx, qy, qz) in rows:
        out.append(
            types["geometry_msgs/msg/TransformStamped"](
                header=header(stamp, parent, i),
                child_frame_id=child,
                transform=types["geometry_msgs/msg/Transform"](
                    translation=types["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                    rotation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
                ),
            )
        )
    return types[TF_TYPE](transforms=out)
