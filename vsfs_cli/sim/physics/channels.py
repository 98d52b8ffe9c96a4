"""What the robot logs, built from the recording: every channel on its own clock, with noise.

Two TF layouts (LogSpec.tf_layout). `simple`, the default:
- /imu/data (sensor_msgs/Imu, 1 kHz): specific force (+ bias + noise), gyro (+ noise), orientation
  (+ noise), frame imu_link (aligned with base_link, at its origin: /tf_static says so).
- /left_foot/wrench, /right_foot/wrench (WrenchStamped, 1 kHz): the ankle F/T sensors, in their own
  frames l_foot / r_foot.
- /zmp (PointStamped, 500 Hz, optional): the CoP the robot computes from its F/T sensors and its own
  kinematics (odometry), as a robot's balance controller would.
- /tf (100 Hz... here 200 Hz): odom -> base_link from leg odometry (below), base_link -> l_foot, r_foot
  from the joint encoders (forward kinematics, as robot_state_publisher would publish them).
- /tf_static: base_link -> imu_link (identity).
- /joint_states (200 Hz): positions, velocities, efforts.
`joints`: the robot layout as a robot that records no robot_state_publisher output logs it: /joint_states
and /robot_description (the URDF, sim/physics/urdf.py), /tf with the odometry's odom -> base_link only,
no /tf_static.
`robot` (robot.py): the frames as a real robot publishes them: the IMU turned and offset (its readings
in its own axes, the specific force at its point), each leg a chain of joint links on /tf (with arms
and a head, LogSpec.tf_transforms a message, one message per /joint_states tick, LogSpec.tf_rate), the
hip, sole and turned F/T frames on /tf_static, the wrenches in the F/T frames l_ft / r_ft.

Leg odometry, the robot's own state estimator: the stance foot (the one carrying more measured force,
switching with hysteresis) is assumed not to move; base = stance foot − R·r_stance, with R from the
IMU's orientation and r from the encoders. It starts at the true pose (odom = world at t = 0) and is
fooled by exactly the slips the bench is about.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from vsfs_cli.model.signals import Channel
from vsfs_cli.sim.clocks import sample_clock, truth_at
from vsfs_cli.sim.gait import ACC_LSB, FORCE_LSB, MSGTYPES, QUAT_LSB, TOPICS, ZMP_LSB
from vsfs_cli.sim.lipm import quat_matrix
from vsfs_cli.sim.physics import robot, sensors
from vsfs_cli.sim.physics.model import FT_HEIGHT
from vsfs_cli.sim.physics.run import Record
from vsfs_cli.sim.physics.spec import TF_LAYOUTS

F64 = np.ndarray
FRAMES = {"left": "l_foot", "right": "r_foot"}
TF_TYPE = "tf2_msgs/msg/TFMessage"
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
RATES = {"imu": 1000.0, "ft": 1000.0, "zmp": 500.0, "tf": 200.0, "joints": 200.0}
TORQUE_LSB = 2.0**-8
STANCE_SWITCH = 0.6  # the other foot becomes the stance foot when it carries this share of the force
CONTACT_N = 10.0  # N, a foot's force counts in the CoP above this
STRING_TYPE = "std_msgs/msg/String"
IMU_FRAME, UPPER_FRAME = "imu_link", "base_link"
ROBOT_TF_LAG_NS = 150_000  # robot_state_publisher's /tf is logged this long after its /joint_states
STATIC_LAG_NS = 1_000_000  # /tf_static logged 1 ms after the first stamp


@dataclass(frozen=True)
class LogSpec:
    """The log's settings, in the names the project's writers and sensor clocks read."""

    mass: float
    com_height: float
    imu_noise: float
    gyro_noise: float
    force_noise: float
    imu_bias: tuple[float, float, float]
    heading_deg: float
    seed: int
    publish_zmp: bool
    slips: tuple[()] = ()  # no injected slips: they come from the physics
    wrench_frame: str = "foot"
    start_ns: int = 1_765_000_000_000_000_000
    stamp_jitter_ns: int = 20_000
    max_channel_offset_ns: int = 2_000_000
    transport_delay_ns: tuple[int, int] = (200_000, 2_000_000)
    tf_layout: str = "simple"  # or "robot" (robot.py)
    tf_transforms: int = robot.MIN_TRANSFORMS  # robot layout: transforms a /tf message
    tf_rate: float = RATES["tf"]  # Hz; the robot layout's /joint_states too
    # imperfect sensors (sensors.py; the scenario keys of the same names)
    imu_rate: float = RATES["imu"]
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s, IMU frame
    force_drift: float = 0.0  # N/min
    tf_jitter_ns: int = 0  # std of the TF sampling instants (0: stamp_jitter_ns)
    tf_offset_ns: int = 0  # TF stamps behind the IMU's clock
    encoder_bits: int = 0
    backlash_deg: float = 0.0


@dataclass(frozen=True)
class Grid:
    """The recording's time base, as _clock and _at expect it."""

    stamp_ns: F64


def _sampled(spec: LogSpec, grid: Grid, rate: float, rng: np.random.Generator) -> tuple[F64, F64]:
    """Header stamps and log times of a channel: the LIPM simulator's sensor clock (it reads only the
    timing fields of the spec and the grid's stamps)."""
    return sample_clock(cast(Any, spec), cast(Any, grid), rate, rng)


def _value(grid: Grid, header: F64, values: F64) -> F64:
    return truth_at(cast(Any, grid), header, values)


def _q(x: F64, lsb: float) -> F64:
    return np.round(x / lsb) * lsb + 0.0


def _mat2quat(r: F64) -> F64:
    """(N, 3, 3) rotation matrices to (N, 4) w, x, y, z (Shepperd's method, w >= 0 branch first)."""
    w = np.sqrt(np.maximum(1 + r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2], 1e-12)) / 2
    q = np.column_stack(
        [
            w,
            (r[:, 2, 1] - r[:, 1, 2]) / (4 * w),
            (r[:, 0, 2] - r[:, 2, 0]) / (4 * w),
            (r[:, 1, 0] - r[:, 0, 1]) / (4 * w),
        ]
    )
    return np.asarray(q / np.linalg.norm(q, axis=1, keepdims=True))


def _nquat(q: F64) -> F64:
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[:, :1] < 0, -q, q)


def leg_odometry(rec: Record, quat: F64, fz: F64) -> tuple[F64, F64]:
    """Base position (N, 3) and the stance foot (N,) 0/1, from orientation `quat` (N, 4), the encoders
    and the measured vertical forces `fz` (2, N)."""
    rot = quat_matrix(quat)
    n = len(rec)
    base = np.zeros((n, 3))
    stance = np.zeros(n, dtype=int)
    s = 0 if fz[0, 0] >= fz[1, 0] else 1
    anchor = rec.base_pos[0] + rot[0] @ rec.fk_pos[s, 0]
    for k in range(n):
        total = fz[0, k] + fz[1, k]
        other = 1 - s
        if total > 0 and fz[other, k] > STANCE_SWITCH * total:
            anchor = base[k - 1] + rot[k] @ rec.fk_pos[other, k] if k else anchor
            s = other
        base[k] = anchor - rot[k] @ rec.fk_pos[s, k]
        stance[k] = s
    return base, stance


def build_channels(rec: Record, spec: LogSpec) -> tuple[dict[str, Channel], dict[str, Channel], F64]:
    """(channels of the ROS logs, the CSV's channels: world-frame wrenches and a ZMP, odom base (N, 3))."""
    if spec.tf_layout not in TF_LAYOUTS:
        raise ValueError(f"TF layout {spec.tf_layout!r}: use one of {', '.join(TF_LAYOUTS)}")
    grid = Grid(spec.start_ns + np.arange(len(rec), dtype=np.int64) * 1_000_000)
    # children 0-7 as before the imperfect sensors (spawned children do not depend on the count)
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(spec.seed).spawn(10)]
    rec = sensors.with_encoders(rec, spec.encoder_bits, spec.backlash_deg)  # the robot sees its encoders
    # The robot's own orientation estimate of its base, on the grid.
    quat = _nquat(rec.quat + streams[0].normal(0.0, 5e-4, rec.quat.shape))
    turned = spec.tf_layout in ("robot", "joints")
    imu = _imu(rec, spec, grid, quat, turned, streams[1])
    # the F/T sensors' axes in the foot sensor site's (the robot layout's are turned about z)
    sensor = [_yaw_quat(robot.FT_YAW_DEG[leg] if turned else 0.0, len(rec)) for leg in ("left", "right")]
    feet = {leg: _wrench(rec, spec, grid, i, leg, sensor[i], streams[2 + i], streams[8 + i])
            for i, leg in enumerate(("left", "right"))}  # fmt: skip
    fz = rec.force[:, :, 2] + streams[4].normal(0.0, 2.0, (2, len(rec)))
    base, _ = leg_odometry(rec, quat, fz)
    foot_rot = [quat_matrix(quat) @ quat_matrix(rec.fk_quat[i]) for i in (0, 1)]
    foot_pos = [base + np.einsum("nij,nj->ni", quat_matrix(quat), rec.fk_pos[i]) for i in (0, 1)]
    zmp = _zmp(rec, spec, grid, foot_pos, foot_rot, streams[5])
    channels: dict[str, Channel] = {"imu": imu, **feet}
    if spec.publish_zmp:
        channels["zmp"] = zmp
    if turned:  # one TF message per joint-state tick, on the clock the simple layout's /tf has
        channels["tf"] = _robot_tf(rec, spec, grid, base, quat, streams[6])
        channels["joint_states"] = _joints(rec, spec, grid, streams[7], channels["tf"])
    else:
        channels["tf"] = _tf(rec, spec, grid, base, quat, streams[6])
        channels["joint_states"] = _joints(rec, spec, grid, streams[7])
    if spec.tf_layout == "joints":  # the joints and the URDF instead: /tf keeps the odometry alone
        tf = channels["tf"]
        odom = {k: v for k, v in tf.fields.items() if k.startswith(f"{UPPER_FRAME}_")}
        channels["tf"] = Channel(tf.topic, tf.msgtype, tf.header_ns, tf.log_ns, odom, tf.frame_id)
        t0 = grid.stamp_ns[:1]
        channels["robot_description"] = Channel("/robot_description", STRING_TYPE, t0, t0 + STATIC_LAG_NS, {})
    else:
        channels["tf_static"] = _tf_static(spec, grid)
    world = {leg: _to_world(ch, foot_rot[i] @ quat_matrix(sensor[i]), grid)
             for i, (leg, ch) in enumerate(feet.items())}  # fmt: skip
    return channels, {"imu": imu, **world, "zmp": zmp}, base


def _yaw_quat(deg: float, n: int) -> F64:
    return np.tile([np.cos(np.radians(deg) / 2), 0.0, 0.0, np.sin(np.radians(deg) / 2)], (n, 1))


def _imu(
    rec: Record, spec: LogSpec, grid: Grid, quat: F64, turned: bool, rng: np.random.Generator
) -> Channel:
    """quat (N, 4): the robot's estimate of its base's orientation on the grid. The noise is drawn in the
    base's axes in either layout (the same draws: the layouts differ only in how they are published);
    `turned`: the robot layout's IMU (robot.IMU_QUAT, IMU_OFFSET), the specific force at its point."""
    header, log = _sampled(spec, grid, spec.imu_rate, rng)
    acc, gyro = rec.acc, rec.gyro
    if turned:
        acc = robot.lever_arm(acc, gyro, rec.quat)
    acc, gyro = sensors.band_limited(acc, spec.imu_rate), sensors.band_limited(gyro, spec.imu_rate)
    acc = _value(grid, header, acc) + rng.normal(0, spec.imu_noise, (len(header), 3))
    gyro = _value(grid, header, gyro) + rng.normal(0, spec.gyro_noise, (len(header), 3))
    q = _nquat(_value(grid, header, quat))
    if turned:
        acc, gyro, q = robot.to_imu_axes(acc, gyro, q)
    acc = _q(acc + np.asarray(spec.imu_bias), ACC_LSB)  # the biases are the sensor's: in its own axes
    gyro = gyro + np.asarray(spec.gyro_bias)
    q = _q(q, QUAT_LSB)
    fields = {k: acc[:, j] for j, k in enumerate(("ax", "ay", "az"))}
    fields |= {k: q[:, j] for j, k in enumerate(("qw", "qx", "qy", "qz"))}
    fields |= {k: _q(gyro[:, j], 2.0**-14) for j, k in enumerate(("gx", "gy", "gz"))}
    return Channel(TOPICS["imu"], MSGTYPES["imu"], header, log, fields, frame_id=IMU_FRAME)


def _wrench(
    rec: Record, spec: LogSpec, grid: Grid, i: int, leg: str, sensor: F64, rng: np.random.Generator,
    drift_rng: np.random.Generator,
) -> Channel:  # fmt: skip
    """The F/T sensor's wrench in its axes `sensor` ((N, 4), constant: its mounting in the foot sensor
    site's axes), about its origin; the noise (and drift) drawn in the site's axes in either layout."""
    header, log = _sampled(spec, grid, RATES["ft"], rng)
    f = _value(grid, header, rec.force[i]) + rng.normal(0, spec.force_noise, (len(header), 3))
    f += sensors.drift((header - grid.stamp_ns[0]) / 1e9, spec.force_drift, drift_rng)
    t = _value(grid, header, rec.torque[i]) + rng.normal(0, 0.05, (len(header), 3))
    inv = np.tile(sensor[0] * np.array([1.0, -1.0, -1.0, -1.0]), (len(header), 1))  # the same draws
    f, t = _q(robot.quat_rotate(inv, f), FORCE_LSB), _q(robot.quat_rotate(inv, t), TORQUE_LSB)
    fields = {k: f[:, j] for j, k in enumerate(("fx", "fy", "fz"))} | {
        k: t[:, j] for j, k in enumerate(("tx", "ty", "tz"))
    }
    frame = robot.SENSOR[leg] if spec.tf_layout in ("robot", "joints") else FRAMES[leg]
    return Channel(TOPICS[leg], MSGTYPES[leg], header, log, fields, frame_id=frame)


def _nearest(grid: Grid, header: F64) -> F64:
    return np.asarray(
        np.clip(np.round((header - grid.stamp_ns[0]) / 1e6).astype(int), 0, len(grid.stamp_ns) - 1)
    )


def _to_world(ch: Channel, rot: F64, grid: Grid) -> Channel:
    """The wrench rotated into the world by the robot's own estimate of the foot's orientation."""
    r = rot[_nearest(grid, ch.header_ns)]
    f = np.einsum("nij,nj->ni", r, np.column_stack([ch.fields[k] for k in ("fx", "fy", "fz")]))
    t = np.einsum("nij,nj->ni", r, np.column_stack([ch.fields[k] for k in ("tx", "ty", "tz")]))
    fields = {k: f[:, j] for j, k in enumerate(("fx", "fy", "fz"))} | {
        k: t[:, j] for j, k in enumerate(("tx", "ty", "tz"))
    }
    return Channel(ch.topic, ch.msgtype, ch.header_ns, ch.log_ns, fields, frame_id="world")


def _zmp(
    rec: Record, spec: LogSpec, grid: Grid, pos: list[F64], rot: list[F64], rng: np.random.Generator
) -> Channel:
    """CoP of the feet in contact, from the (noise-free) F/T readings and the robot's kinematics."""
    num, den = np.zeros((len(rec), 2)), np.zeros(len(rec))
    for i in (0, 1):
        f = np.einsum("nij,nj->ni", rot[i], rec.force[i])
        t = np.einsum("nij,nj->ni", rot[i], rec.torque[i])
        fz = np.maximum(f[:, 2], 1e-9)
        cop = pos[i][:, :2] + np.column_stack(
            [(-t[:, 1] - FT_HEIGHT * f[:, 0]) / fz, (t[:, 0] - FT_HEIGHT * f[:, 1]) / fz]
        )
        w = np.where(f[:, 2] > CONTACT_N, f[:, 2], 0.0)
        num += cop * w[:, None]
        den += w
    zmp = num / np.maximum(den, 1e-9)[:, None]
    header, log = _sampled(spec, grid, RATES["zmp"], rng)
    p = _q(_value(grid, header, zmp) + rng.normal(0, 0.001, (len(header), 2)), ZMP_LSB)
    return Channel(TOPICS["zmp"], MSGTYPES["zmp"], header, log, {"x": p[:, 0], "y": p[:, 1]}, frame_id="odom")


def _tf_clock(spec: LogSpec, grid: Grid, rng: np.random.Generator) -> tuple[F64, F64, F64]:
    """(header stamps, log times, sampling instants) of /tf: its rate, jitter and clock offset."""
    return sensors.tf_clock(spec, grid, spec.tf_rate, spec.tf_jitter_ns, spec.tf_offset_ns, rng)


def _tf(rec: Record, spec: LogSpec, grid: Grid, base: F64, quat: F64, rng: np.random.Generator) -> Channel:
    header, log, instant = _tf_clock(spec, grid, rng)
    k = _nearest(grid, instant)
    fields: dict[str, F64] = {}
    for name, p, q in (
        ("base", base, quat),
        ("l", rec.fk_pos[0], rec.fk_quat[0]),
        ("r", rec.fk_pos[1], rec.fk_quat[1]),
    ):
        _put(fields, name, p[k], q[k])
    return Channel("/tf", TF_TYPE, header, log, fields, frame_id="odom")


def _put(fields: dict[str, F64], name: str, p: F64, q: F64) -> None:
    qn = _nquat(q)
    for j, axis in enumerate("xyz"):
        fields[f"{name}_{axis}"] = p[:, j]
    for j, axis in enumerate(("qw", "qx", "qy", "qz")):
        fields[f"{name}_{axis}"] = qn[:, j]


def _robot_tf(
    rec: Record, spec: LogSpec, grid: Grid, base: F64, quat: F64, rng: np.random.Generator
) -> Channel:
    """The robot layout's /tf: at each /joint_states tick, odom -> base_link and every moving joint."""
    header, log, instant = _tf_clock(spec, grid, rng)
    k = _nearest(grid, instant)
    # rec.joints are read after each MuJoCo step, the poses (fk_pos, base, IMU) before it: the angles of
    # the row before are the ones of this row's poses (the chain then gives fk_pos exactly)
    before = np.maximum(k - 1, 0)
    angles = {name: rec.joints[before, j] for j, name in enumerate(rec.joint_names)}
    t = (instant - grid.stamp_ns[0]) / 1e9
    poses = robot.link_poses(robot.moving_links(spec.tf_transforms), angles, t, (base[k], quat[k]))
    fields: dict[str, F64] = {}
    for child, (p, q) in poses.items():
        _put(fields, child, p, q)
    return Channel("/tf", TF_TYPE, header, log, fields, frame_id="odom")


def _tf_static(spec: LogSpec, grid: Grid) -> Channel:
    """/tf_static: one message at the log's start (latched)."""
    fields: dict[str, F64] = {}
    for name, _, _, origin, q in _static_edges(spec):
        _put(fields, name, np.array([origin]), np.array([q]))
    t0 = grid.stamp_ns[:1]
    return Channel("/tf_static", TF_TYPE, t0, t0 + STATIC_LAG_NS, fields, frame_id=UPPER_FRAME)


def _static_edges(
    spec: LogSpec,
) -> list[tuple[str, str, str, tuple[float, float, float], tuple[float, float, float, float]]]:
    if spec.tf_layout == "robot":
        return [
            (link.child, link.parent, link.child, link.origin, link.quat) for link in robot.static_links()
        ]
    return [("imu", UPPER_FRAME, IMU_FRAME, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))]


def edge_names(spec: LogSpec, role: str) -> list[tuple[str, str, str]]:
    """(field name, parent, child) of every transform in a message of the tf / tf_static channel."""
    if role == "tf_static":
        return [(name, parent, child) for name, parent, child, _, _ in _static_edges(spec)]
    if spec.tf_layout == "joints":
        return [(UPPER_FRAME, "odom", UPPER_FRAME)]
    if spec.tf_layout == "robot":
        return [(link.child, link.parent, link.child) for link in robot.moving_links(spec.tf_transforms)]
    return list(SIMPLE_TF_EDGES)


SIMPLE_TF_EDGES = (
    ("base", "odom", UPPER_FRAME),
    ("l", UPPER_FRAME, FRAMES["left"]),
    ("r", UPPER_FRAME, FRAMES["right"]),
)


def tf_edges(spec: LogSpec, ch: Channel, role: str, i: int) -> list[tuple[int, str, str, tuple[float, ...]]]:
    """(stamp_ns, parent, child, (x, y, z, qw, qx, qy, qz)) of message i of the tf / tf_static channel."""
    f, stamp = ch.fields, int(ch.header_ns[i])
    keys = ("x", "y", "z", "qw", "qx", "qy", "qz")
    return [
        (stamp, parent, child, tuple(float(f[f"{name}_{k}"][i]) for k in keys))
        for name, parent, child in edge_names(spec, role)
    ]


def _joints(
    rec: Record, spec: LogSpec, grid: Grid, rng: np.random.Generator, tf: Channel | None = None
) -> Channel:
    if tf is None:  # the encoders' clock: the TF's offset from the IMU's
        instant, log = _sampled(spec, grid, RATES["joints"], rng)
        header = instant - np.int64(spec.tf_offset_ns)
    else:  # the joint states robot_state_publisher turned into `tf`, logged just before it
        header, log = tf.header_ns, tf.log_ns - ROBOT_TF_LAG_NS
        instant = header + np.int64(spec.tf_offset_ns)
    k = _nearest(grid, instant)
    if tf is not None:  # the angles `tf`'s poses were made of (see _robot_tf)
        k = np.maximum(k - 1, 0)
    fields: dict[str, F64] = {}
    for kind, values in (("position", rec.joints), ("velocity", rec.joint_vel), ("effort", rec.joint_effort)):
        for j, name in enumerate(rec.joint_names):
            fields[f"{kind}:{name}"] = values[k, j]
    return Channel("/joint_states", JOINT_STATE_TYPE, header, log, fields, frame_id="")
