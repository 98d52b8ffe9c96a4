"""A synthetic walking biped: the project's own source of ground truth (numpy only, no file formats).

The gait is the linear inverted pendulum (LIPM) of the paper, eq. (1): c̈ = (g/z_c)(c − p).
From a footstep plan we build a piecewise-linear ZMP reference p (in the stance foot during single
support, moving between the feet during double support, standing still at both ends) and take the
CoM as the LIPM's exact bounded solution for it. Everything else follows from c and p:

Truth conventions (what `Simulation.truth` means):
- Total horizontal ground force on the robot: m·c̈. Vertical: m·g (constant CoM height).
- Vertical split by the lever rule along the foot-to-foot line: λ_L = ((p − r_R)·(r_L − r_R)) / |r_L − r_R|²,
  clipped to [0, 1]; F_z,L = λ_L·m·g, F_z,R = (1 − λ_L)·m·g. Single support: all on the stance foot.
  A foot out of contact carries nothing. Each foot's CoP is its sole centre, so the ZMP is exactly the
  F_z-weighted mean of the feet and the torques about the sole centres are zero (we write zero torques).
- Horizontal applied force per leg in proportion to the vertical forces: F_L = λ_L·m·c̈ (the core's
  `fz` split applies the same rule to measured forces; the paper's `alpha` split approximates it).
- A slip is a friction deficit: measured force = applied force − slip (horizontal, world frame). The
  CoM motion is not changed by it, just as the paper's eq. (15) assumes: F_slip = F̂ + F_inertia − F_meas.
- The IMU sits at the CoM. Its orientation q = yaw(heading) · pitch · roll, with a small trunk sway
  (roll with the lateral CoM offset, pitch with the forward acceleration; both zero when standing), and
  it measures the specific force f = R(q)ᵀ(a_world + [0, 0, g]) + bias + noise.

Timing: every channel samples on its own clock (rate, small start offset, stamp jitter); the value is the
truth at its header stamp. The log time is the header stamp plus a random transport delay, kept
increasing per channel (a FIFO transport). Values are quantised to power-of-two sensor resolutions
(ADC-like LSBs), which is realistic and lets zstd compress the logs well.

Noise and timing draws come from per-channel streams of one seed, so a gait with and one without slips
(same seed) differ only by the slips.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from vsfs_cli.errors import ConfigError
from vsfs_cli.model.signals import F64, GRAVITY, GRID_PERIOD_NS, Bool, Channel, RawLog, SlipEvent
from vsfs_cli.sim.clocks import quantise, sample_clock, truth_at
from vsfs_cli.sim.gait import (
    ACC_LSB,
    FORCE_LSB,
    LEGS,
    MSGTYPES,
    QUAT_LSB,
    TOPICS,
    ZMP_LSB,
    GaitSpec,
    InjectedSlip,
    Leg,
    Truth,
)
from vsfs_cli.sim.tf import foot_wrench, tf_channels, transforms


@dataclass(frozen=True)
class Simulation:
    """A simulated log: channels as sampled (role -> Channel, see signals.ROLE_FIELDS) and the truth."""

    spec: GaitSpec
    channels: dict[str, Channel]
    truth: Truth
    events: tuple[SlipEvent, ...]  # the injected slips; end_ns = start + duration
    stance: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)  # leg -> contact, s

    @property
    def metadata(self) -> dict[str, str]:
        """Robot parameters as a log would carry them (MCAP metadata "vsfs")."""
        return {"mass": f"{self.spec.mass:g}", "com_height": f"{self.spec.com_height:g}"}

    def raw_log(self, path: str = "<simulation>") -> RawLog:
        """The channels as a reader would hand them on, for running the pipeline without files."""
        chans = {r: c for r, c in self.channels.items() if r not in ("tf", "tf_static")}
        tf = transforms(self.spec, self.channels) if "tf" in self.channels else None
        return RawLog(path=path, channels=chans, metadata=self.metadata, transforms=tf)


# ---------------------------------------------------------------------------------------------
# The footstep plan


@dataclass(frozen=True)
class GaitPhase:
    """One phase of the walk, seconds from the log's start. kind: "stand" (both feet, ZMP still or
    shifting to the first stance foot), "double" (double support), "left"/"right" (single support on
    that foot). `step` is the step it belongs to (0 for the stands)."""

    kind: Literal["stand", "double", "left", "right"]
    start_s: float
    end_s: float
    step: int = 0


def gait_phases(spec: GaitSpec) -> tuple[GaitPhase, ...]:
    """The phases of `spec`'s walk in time order, e.g. to place slips in single support."""
    return _plan(spec).phases


@dataclass(frozen=True)
class _Plan:
    """Knots in seconds (on the grid) and heading-frame positions; contact intervals per leg."""

    zmp_t: F64  # (K,)
    zmp_p: F64  # (K, 2)
    foot_t: dict[str, F64]  # leg -> (J,) knot times of the sole-centre path
    foot_p: dict[str, F64]  # leg -> (J, 2)
    contact: dict[str, tuple[tuple[float, float], ...]]  # leg -> [(t0, t1)] in contact
    phases: tuple[GaitPhase, ...]


def _on_grid(t: float) -> float:
    period = GRID_PERIOD_NS / 1e9
    return round(round(t / period) * period, 9)


def _plan(spec: GaitSpec) -> _Plan:
    """Stand; shift the weight onto the right foot in the last DS/2 of the stand; then `steps` steps,
    the first lifting the left foot at `stand_start`, each a single support followed by a double support,
    the last closing the feet side by side and bringing the ZMP back to the middle; stand.
    Heading frame: x forward, y left. Duration: stand_start + steps·(SS + DS) + stand_end."""
    half = spec.step_width / 2
    feet = {"left": np.array([0.0, half]), "right": np.array([0.0, -half])}
    zmp_t: list[float] = []
    zmp_p: list[F64] = []

    def knot(t: float, p: F64) -> None:
        if zmp_t and t <= zmp_t[-1]:  # a zero-length phase: the later position wins
            zmp_p[-1] = p.copy()
        else:
            zmp_t.append(t)
            zmp_p.append(p.copy())

    t = _on_grid(spec.stand_start)
    knot(0.0, (feet["left"] + feet["right"]) / 2)
    knot(_on_grid(t - min(spec.double_support / 2, t)), zmp_p[-1])
    knot(t, feet["right"])
    foot_t = {leg: [0.0] for leg in LEGS}
    foot_p = {leg: [feet[leg].copy()] for leg in LEGS}
    contact: dict[str, list[tuple[float, float]]] = {leg: [] for leg in LEGS}
    since = dict.fromkeys(LEGS, 0.0)
    phases = [GaitPhase("stand", 0.0, t)]
    for j in range(1, spec.steps + 1):
        swing: Leg = "left" if j % 2 else "right"
        stance: Leg = "right" if swing == "left" else "left"
        contact[swing].append((since[swing], t))
        t_land = _on_grid(t + spec.single_support)
        foot_t[swing] += [t, t_land]
        foot_p[swing].append(feet[swing].copy())
        feet[swing] = np.array([min(j, spec.steps - 1) * spec.step_length, feet[swing][1]])
        foot_p[swing].append(feet[swing].copy())
        knot(t_land, feet[stance])
        since[swing] = t_land
        phases.append(GaitPhase(stance, t, t_land, j))
        t = _on_grid(t_land + spec.double_support)
        phases.append(GaitPhase("double", t_land, t, j))
        knot(t, feet[swing] if j < spec.steps else (feet["left"] + feet["right"]) / 2)
    end = _on_grid(t + spec.stand_end)
    phases.append(GaitPhase("stand", t, end))
    knot(end, zmp_p[-1])
    for leg in LEGS:
        contact[leg].append((since[leg], end))
        foot_t[leg].append(end)
        foot_p[leg].append(feet[leg].copy())
    return _Plan(
        zmp_t=np.array(zmp_t),
        zmp_p=np.array(zmp_p),
        foot_t={leg: np.array(v) for leg, v in foot_t.items()},
        foot_p={leg: np.array(v) for leg, v in foot_p.items()},
        contact={leg: tuple(v) for leg, v in contact.items()},
        phases=tuple(p for p in phases if p.end_s > p.start_s),
    )


def _to_world(p_heading: F64, spec: GaitSpec) -> F64:
    """(..., 2) heading-frame positions to world: rotate by the heading, then translate."""
    world: F64 = p_heading @ _rot2(spec.heading_deg).T + np.asarray(spec.origin, dtype=float)
    return world


def _rot2(deg: float) -> F64:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


# ---------------------------------------------------------------------------------------------
# The LIPM


def lipm_com(p: F64, period_s: float, omega: float) -> tuple[F64, F64]:
    """The exact bounded solution of c̈ = ω²(c − p) for p linear between samples, shape (N, ...).

    c = c⁺ + c⁻ with c⁺(t) = (ω/2)∫_{−∞}^t e^{−ω(t−s)} p(s) ds and c⁻ its mirror; p is held constant
    outside the samples. Both are exact one-step recursions for piecewise-linear p (forward for c⁺,
    backward for c⁻). ċ = ω(c⁻ − c⁺). Finally a homogeneous term A·e^{−ωt} + B·e^{−ω(T−t)} (itself an
    LIPM solution) makes c = p exactly at both ends, where the robot stands.
    """
    h = period_s
    e = math.exp(-omega * h)
    a = (1 - e) / 2  # weight of p over a step if p were constant
    b = ((1 - e) - (1 - e - omega * h * e) / (omega * h)) / 2  # weight of the slope part
    w0, w1 = a - b, b
    n = len(p)
    fwd = np.empty_like(p)
    bwd = np.empty_like(p)
    fwd[0] = p[0] / 2
    for k in range(n - 1):
        fwd[k + 1] = e * fwd[k] + w0 * p[k] + w1 * p[k + 1]
    bwd[-1] = p[-1] / 2
    for k in range(n - 2, -1, -1):
        bwd[k] = e * bwd[k + 1] + w0 * p[k + 1] + w1 * p[k]
    c = fwd + bwd
    cd = omega * (bwd - fwd)
    # Boundary terms: solve [1, E; E, 1]·[A, B] = [p0 − c0, pN − cN], E = e^{−ωT}.
    t = np.arange(n) * h
    big_e = math.exp(-omega * t[-1])
    d0, d1 = p[0] - c[0], p[-1] - c[-1]
    det = 1 - big_e**2
    coef_a = (d0 - big_e * d1) / det
    coef_b = (d1 - big_e * d0) / det
    decay0 = np.exp(-omega * t)
    decay1 = np.exp(-omega * (t[-1] - t))
    shape = (n,) + (1,) * (p.ndim - 1)
    c = c + coef_a * decay0.reshape(shape) + coef_b * decay1.reshape(shape)
    cd = cd - omega * coef_a * decay0.reshape(shape) + omega * coef_b * decay1.reshape(shape)
    return c, cd


# ---------------------------------------------------------------------------------------------
# Orientation helpers (w, x, y, z; IMU frame to world)


def quat_from_euler(roll: F64, pitch: F64, yaw: F64) -> F64:
    """q = yaw(z) · pitch(y) · roll(x), radians, shape (N, 4)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ],
        axis=-1,
    )


def quat_matrix(q: F64) -> F64:
    """Rotation matrices (N, 3, 3) of unit quaternions (N, 4) w, x, y, z: v_world = R @ v_imu."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=-2,
    )


# ---------------------------------------------------------------------------------------------
# Simulation


def simulate(spec: GaitSpec) -> Simulation:
    """Simulate the walk of `spec`: truth on the 1 ms grid and the sensor channels as sampled."""
    plan = _plan(spec)
    _check_slips(spec, plan)
    truth = _truth(spec, plan)
    streams = np.random.SeedSequence(spec.seed).spawn(5)
    channels = {
        "imu": _imu_channel(spec, truth, np.random.default_rng(streams[0])),
        "left": _wrench_channel(spec, truth, "left", np.random.default_rng(streams[1])),
        "right": _wrench_channel(spec, truth, "right", np.random.default_rng(streams[2])),
    }
    zmp = _zmp_channel(spec, truth, np.random.default_rng(streams[3]))
    if spec.publish_zmp:
        channels["zmp"] = zmp
    if spec.publish_tf:
        channels.update(tf_channels(spec, truth, np.random.default_rng(streams[4])))
    events = tuple(
        SlipEvent(
            leg=s.leg,
            start_ns=spec.start_ns + round(_on_grid(s.start_s) * 1e9),
            end_ns=spec.start_ns + round(_on_grid(s.end_s) * 1e9),
            peak_n=float(s.force_n),
        )
        for s in sorted(spec.slips, key=lambda s: s.start_s)
    )
    return Simulation(spec=spec, channels=channels, truth=truth, events=events, stance=plan.contact)


def _check_slips(spec: GaitSpec, plan: _Plan) -> None:
    for s in spec.slips:
        periods = plan.contact[s.leg]
        if not any(t0 <= _on_grid(s.start_s) and _on_grid(s.end_s) <= t1 for t0, t1 in periods):
            listed = ", ".join(f"{t0:.3f}–{t1:.3f}" for t0, t1 in periods)
            raise ConfigError(
                f"slip {s.describe()} ({s.start_s:.3f}–{s.end_s:.3f} s) is not within a stance of the "
                f"{s.leg} leg; {s.leg} stance periods (s): {listed}; move or shorten the slip"
            )


def _truth(spec: GaitSpec, plan: _Plan) -> Truth:
    n = round(plan.zmp_t[-1] * 1e9 / GRID_PERIOD_NS) + 1
    t = np.arange(n) * (GRID_PERIOD_NS / 1e9)
    stamp = spec.start_ns + np.arange(n, dtype=np.int64) * GRID_PERIOD_NS
    omega = math.sqrt(GRAVITY / spec.com_height)
    p_head = np.stack([np.interp(t, plan.zmp_t, plan.zmp_p[:, i]) for i in range(2)], axis=-1)
    zmp = _to_world(p_head, spec)
    com, com_vel = lipm_com(zmp, GRID_PERIOD_NS / 1e9, omega)
    com_acc = omega**2 * (com - zmp)

    contact = np.stack([_in_contact(t, plan.contact[leg]) for leg in LEGS], axis=-1)
    feet = {
        leg: _to_world(
            np.stack([np.interp(t, plan.foot_t[leg], plan.foot_p[leg][:, i]) for i in range(2)], -1), spec
        )
        for leg in LEGS
    }
    share_left = _lever_share(zmp, feet["left"], feet["right"], contact)
    weight = spec.mass * GRAVITY
    fz = np.stack([share_left * weight, (1 - share_left) * weight], axis=-1)
    force = spec.mass * com_acc
    slips = {leg: _slip_profile(t, [s for s in spec.slips if s.leg == leg], spec) for leg in LEGS}

    # Trunk sway: roll with the lateral CoM offset, pitch with the forward acceleration (heading frame).
    head = (com - np.asarray(spec.origin)) @ _rot2(spec.heading_deg)
    acc_head = com_acc @ _rot2(spec.heading_deg)
    amp = math.radians(spec.trunk_sway_deg)
    roll = amp * np.clip(head[:, 1] / (spec.step_width / 2), -1, 1)
    peak_fwd = float(np.max(np.abs(acc_head[:, 0]))) or 1.0
    pitch = amp * acc_head[:, 0] / peak_fwd
    quat = quat_from_euler(roll, pitch, np.full(n, math.radians(spec.heading_deg)))

    return Truth(
        stamp_ns=stamp,
        com=com,
        com_vel=com_vel,
        com_acc=com_acc,
        zmp=zmp,
        fz=fz,
        applied_left=force * share_left[:, None],
        applied_right=force * (1 - share_left)[:, None],
        slip_left=slips["left"],
        slip_right=slips["right"],
        contact=contact,
        foot_left=feet["left"],
        foot_right=feet["right"],
        imu_quat=quat,
    )


def _in_contact(t: F64, periods: tuple[tuple[float, float], ...]) -> Bool:
    eps = 1e-9
    out = np.zeros(len(t), dtype=bool)
    for t0, t1 in periods:
        out |= (t >= t0 - eps) & (t <= t1 + eps)
    return out


def _lever_share(zmp: F64, left: F64, right: F64, contact: Bool) -> F64:
    """Share of the weight on the left foot: the lever rule in double support, 1/0 in single support."""
    seg = left - right
    lam = np.einsum("ij,ij->i", zmp - right, seg) / np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-12)
    lam = np.clip(lam, 0.0, 1.0)
    return np.where(contact[:, 0] & contact[:, 1], lam, np.where(contact[:, 0], 1.0, 0.0))


def _slip_profile(t: F64, slips: list[InjectedSlip], spec: GaitSpec) -> F64:
    """(N, 2) world-frame slip force of one leg: trapezoids along each slip's direction."""
    out = np.zeros((len(t), 2))
    for s in slips:
        t0, t1 = _on_grid(s.start_s), _on_grid(s.end_s)
        rise = min(s.rise_s, (t1 - t0) / 2)
        env = np.interp(t, [t0, t0 + rise, t1 - rise, t1], [0.0, 1.0, 1.0, 0.0], left=0.0, right=0.0)
        ang = math.radians(spec.heading_deg + s.direction_deg)
        out += s.force_n * env[:, None] * np.array([math.cos(ang), math.sin(ang)])
    return out


# ---------------------------------------------------------------------------------------------
# Sensor channels


def _imu_channel(spec: GaitSpec, truth: Truth, rng: np.random.Generator) -> Channel:
    header, log = sample_clock(spec, truth, spec.imu_rate, rng)
    acc = truth_at(truth, header, truth.com_acc)
    quat = truth_at(truth, header, truth.imu_quat)
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    a_world = np.column_stack([acc, np.full(len(header), GRAVITY)])  # constant height: a_z = 0
    f_imu = np.einsum("nji,nj->ni", quat_matrix(quat), a_world)  # Rᵀ·(a + g)
    f_imu += np.asarray(spec.imu_bias) + rng.normal(0.0, spec.imu_noise, f_imu.shape)
    f_imu = quantise(f_imu, ACC_LSB)
    quat = quantise(quat, QUAT_LSB)
    fields = {name: f_imu[:, i] for i, name in enumerate(("ax", "ay", "az"))}
    fields |= {name: quat[:, i] for i, name in enumerate(("qw", "qx", "qy", "qz"))}
    if spec.tf_base:  # the kinematic log: a gyro consistent with the trunk's sway, ω = 2 (q* ⊗ q̇)_xyz
        q = truth.imu_quat / np.linalg.norm(truth.imu_quat, axis=-1, keepdims=True)
        dq = np.gradient(q, GRID_PERIOD_NS / 1e9, axis=0)
        w, v = q[:, :1], q[:, 1:]
        dw, dv = dq[:, :1], dq[:, 1:]
        omega = 2.0 * (w * dv - dw * v - np.cross(v, dv))
        gyro = truth_at(truth, header, omega)
        fields |= {name: gyro[:, i] for i, name in enumerate(("gx", "gy", "gz"))}
    return Channel(TOPICS["imu"], MSGTYPES["imu"], header, log, fields)


def _wrench_channel(spec: GaitSpec, truth: Truth, leg: Leg, rng: np.random.Generator) -> Channel:
    header, log = sample_clock(spec, truth, spec.ft_rate, rng)
    applied = truth.applied_left if leg == "left" else truth.applied_right
    slip = truth.slip_left if leg == "left" else truth.slip_right
    fz = truth.fz[:, 0 if leg == "left" else 1]
    horiz = truth_at(truth, header, applied - slip) + rng.normal(0.0, spec.force_noise, (len(header), 2))
    vert = truth_at(truth, header, fz) + rng.normal(0.0, spec.fz_noise, len(header))
    zeros = np.zeros(len(header))
    fields = {
        "fx": quantise(horiz[:, 0], FORCE_LSB),
        "fy": quantise(horiz[:, 1], FORCE_LSB),
        "fz": quantise(vert, FORCE_LSB),
        "tx": zeros,
        "ty": zeros.copy(),
        "tz": zeros.copy(),
    }
    frame = "world"
    if spec.wrench_frame == "foot" or spec.ft_height:
        fields, frame = foot_wrench(spec, leg, fields)
    return Channel(TOPICS[leg], MSGTYPES[leg], header, log, fields, frame_id=frame)


def _zmp_channel(spec: GaitSpec, truth: Truth, rng: np.random.Generator) -> Channel:
    header, log = sample_clock(spec, truth, spec.zmp_rate, rng)
    p = truth_at(truth, header, truth.zmp) + rng.normal(0.0, spec.zmp_noise, (len(header), 2))
    p = quantise(p, ZMP_LSB)
    return Channel(TOPICS["zmp"], MSGTYPES["zmp"], header, log, {"x": p[:, 0], "y": p[:, 1]})
