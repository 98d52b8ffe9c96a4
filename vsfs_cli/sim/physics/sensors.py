"""Imperfect sensors: what a real robot's encoders, TF clock, IMU and F/T sensors do to the physics
bench's clean readings (the scenario keys tf_rate, tf_jitter_ms, tf_offset_ms, encoder_bits,
backlash_deg, imu_rate, gyro_bias, force_drift; channels.py applies them).

- Encoders: the joint's output lags its motor within a dead band (backlash, the play operator), and
  the encoder reads that to 2π / 2^bits. The feet's TF, the leg odometry and /joint_states are then
  computed from the encoder readings (forward kinematics through robot.py's chain), as a robot's
  robot_state_publisher would.
- TF clock: messages at tf_rate with their sampling instants jittered (std tf_jitter_ms, clipped so
  that they stay in order) and their stamps tf_offset_ms behind the IMU's clock (a pose sampled at
  true time t is stamped t − offset).
- IMU rate: a slower IMU reads the mean of its signal over each output period (the decimation filter
  every MEMS IMU runs before its output rate; sampling the 1 kHz physics without it would alias the
  contact's vibration into the slow samples, which no real IMU does).
- F/T drift: an offset growing at force_drift N per minute, in a direction of its own per sensor.
Numpy only; the MuJoCo run is untouched (the walk is the parent scenario's).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, cast

import numpy as np

from vsfs_cli.sim.clocks import sample_clock
from vsfs_cli.sim.physics import robot
from vsfs_cli.sim.physics.model import ANKLE_HEIGHT, FT_HEIGHT, HIP_WIDTH, PREFIX
from vsfs_cli.sim.physics.run import Record

F64 = np.ndarray
JITTER_CAP = 0.45  # of the period: jittered instants never swap order (two caps stay under a period)


def band_limited(values: F64, rate: float, grid_rate: float = 1000.0) -> F64:
    """(N, 3) readings on the 1 kHz grid as an IMU of output `rate` Hz sees them: each row the mean over
    one output period centred on it (a boxcar; rates at or above the grid's: unchanged). Centred, so the
    filter adds no delay of its own (the scenario's clock offsets stay the only ones)."""
    width = round(grid_rate / rate)
    if width <= 1:
        return values
    pad = np.pad(values, ((width // 2, width - 1 - width // 2), (0, 0)), mode="edge")
    sums = np.cumsum(np.vstack([np.zeros((1, values.shape[1])), pad]), axis=0)
    out: F64 = (sums[width:] - sums[:-width]) / width
    return out


def quantize(angle: F64, bits: int) -> F64:
    """An absolute encoder's reading of `angle` (rad): steps of 2π / 2^bits (bits <= 0: exact)."""
    if bits <= 0:
        return angle
    step = 2 * math.pi / 2**bits
    out: F64 = np.round(angle / step) * step
    return out


def backlash(angle: F64, width: float) -> F64:
    """The play operator along the rows of `angle` (N, ...): the output follows the input only once it
    has crossed the dead band of `width` (rad) around it, then holds until the input turns back across
    it. Starts centred (the gears at rest mid-play)."""
    if width <= 0:
        return angle
    half = width / 2
    out = np.empty_like(angle)
    y = angle[0].copy()
    for k in range(len(angle)):
        y = np.clip(y, angle[k] - half, angle[k] + half)
        out[k] = y
    return out


def foot_sites(joints: F64, names: tuple[str, ...]) -> tuple[F64, F64]:
    """Forward kinematics: the feet's F/T sensor sites in base_link, positions (2, N, 3) and rotations
    (2, N, 4) w, x, y, z, from the joint angles (N, 12) in the order of `names` (robot.py's chain, one
    link per joint, as the MuJoCo model has them)."""
    angles = {name: joints[:, j] for j, name in enumerate(names)}
    t = np.zeros(len(joints))
    links = robot.moving_links(robot.FULL_LEGS)
    poses = robot.link_poses(links, angles, t)
    for leg, p in PREFIX.items():  # the fixed hips (robot layout's /tf_static) in base_link
        y = HIP_WIDTH if leg == "left" else -HIP_WIDTH
        poses[f"{p}hip"] = (np.tile([0.0, y, 0.0], (len(t), 1)), np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1)))
    parents = {link.child: link.parent for link in links} | {f"{p}hip": robot.UPPER for p in PREFIX.values()}
    pos, quat = np.zeros((2, len(t), 3)), np.zeros((2, len(t), 4))
    site = np.array([0.0, 0.0, -(ANKLE_HEIGHT - FT_HEIGHT)])
    for i, p in enumerate(PREFIX.values()):
        pf, qf = robot.pose_in(poses, parents, robot.UPPER, f"{p}foot_link")
        pos[i], quat[i] = pf + robot.quat_rotate(qf, np.broadcast_to(site, pf.shape)), qf
    return pos, quat


def with_encoders(rec: Record, bits: int, backlash_deg: float) -> Record:
    """The recording as the encoders read it: joints through backlash, then quantization, and the feet's
    kinematics (fk_pos, fk_quat) recomputed from those readings. rec.joints are read after each MuJoCo
    step and the poses before it, so row k's feet come from the angles of row k − 1."""
    if bits <= 0 and backlash_deg <= 0:
        return rec
    joints = quantize(backlash(rec.joints, math.radians(backlash_deg)), bits)
    before = np.concatenate([joints[:1], joints[:-1]])
    pos, quat = foot_sites(before, rec.joint_names)
    return replace(rec, joints=joints, fk_pos=pos, fk_quat=quat)


def tf_clock(spec: Any, grid: Any, rate: float, jitter_ns: float, offset_ns: int,
             rng: np.random.Generator) -> tuple[F64, F64, F64]:  # fmt: skip
    """(header stamps, log times, sampling instants) of a TF channel: at `rate` Hz, its sampling
    instants jittered by `jitter_ns` (std, clipped at JITTER_CAP of the period so that messages stay in
    order: at 200 Hz 2 ms becomes 1.5 ms; 0: the spec's own stamp jitter), the stamps `offset_ns`
    behind them (the TF clock behind the IMU's). spec, grid: as sim.clocks.sample_clock takes them."""
    cap = None
    if jitter_ns > 0:
        spec, cap = replace(spec, stamp_jitter_ns=round(jitter_ns)), round(JITTER_CAP * 1e9 / rate)
    instant, log = sample_clock(cast(Any, spec), cast(Any, grid), rate, rng, cap)
    header = instant - np.int64(offset_ns)
    return header, log, instant


def drift(t_s: F64, per_minute: float, rng: np.random.Generator) -> F64:
    """An F/T offset (N, 3), N, growing from 0 at `per_minute` N/min in a random direction; t_s (N,)."""
    if per_minute <= 0:
        return np.zeros((len(t_s), 3))
    d = rng.normal(size=3)
    out: F64 = np.outer(t_s / 60.0, d / np.linalg.norm(d) * per_minute)
    return out
