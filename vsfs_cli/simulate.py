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
from vsfs_cli.signals import GRAVITY, GRID_PERIOD_NS, F64, I64, Bool, Channel, RawLog, SlipEvent

Leg = Literal["left", "right"]
LEGS: tuple[Leg, Leg] = ("left", "right")

# Where a simulation's channels go in a ROS log (simlogs uses these; readers auto-map them).
TOPICS = {"imu": "/imu/data", "left": "/left_foot/wrench", "right": "/right_foot/wrench", "zmp": "/zmp"}
MSGTYPES = {
    "imu": "sensor_msgs/msg/Imu",
    "left": "geometry_msgs/msg/WrenchStamped",
    "right": "geometry_msgs/msg/WrenchStamped",
    "zmp": "geometry_msgs/msg/PointStamped",
}

# Sensor resolutions (LSB). Far below the noise, so they cost no accuracy.
ACC_LSB = 2.0**-10  # m/s², ≈ 1 mm/s² (a 16-bit ±32 m/s² accelerometer)
QUAT_LSB = 2.0**-16  # ≈ 1.5e-5, ≈ 0.002°
FORCE_LSB = 2.0**-4  # N, 0.0625 N (a typical 6-axis F/T sensor)
ZMP_LSB = 2.0**-14  # m, ≈ 0.06 mm


@dataclass(frozen=True)
class InjectedSlip:
    """A slip on one leg: a friction deficit of `force_n` newtons for `duration_s` from `start_s`.

    `start_s` is from the start of the log. `direction_deg` is in the robot's heading frame
    (0 = forward, 90 = the robot's left). The deficit rises linearly over `rise_s` and falls over
    `rise_s` before the end, so it lies within [start_s, start_s + duration_s].
    """

    leg: Leg
    start_s: float
    duration_s: float
    force_n: float
    direction_deg: float = 0.0
    rise_s: float = 0.01

    def __post_init__(self) -> None:
        where = f"slip {self.describe()}"
        if self.leg not in LEGS:
            raise ConfigError(f"{where}: leg must be 'left' or 'right', not {self.leg!r}")
        values = (self.start_s, self.duration_s, self.force_n, self.direction_deg, self.rise_s)
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"{where}: all numbers must be finite")
        if self.start_s < 0:
            raise ConfigError(f"{where}: start must be >= 0 s (time from the log's start)")
        if self.force_n <= 0:
            raise ConfigError(f"{where}: force must be > 0 N (the direction gives its sign)")
        if self.rise_s < 0 or self.duration_s < 2 * self.rise_s or self.duration_s <= 0:
            raise ConfigError(
                f"{where}: duration must be > 0 and at least twice the rise time ({self.rise_s:g} s)"
            )

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def describe(self) -> str:
        return f"{self.leg}:{self.start_s:g}:{self.duration_s:g}:{self.force_n:g}:{self.direction_deg:g}"


def parse_slip(text: str) -> InjectedSlip:
    """Parse "leg:start_s:duration_s:force_n[:direction_deg]", e.g. "left:4.2:0.2:40:90"."""
    parts = [p.strip() for p in text.strip().split(":")]
    usage = "expected leg:start_s:duration_s:force_n[:direction_deg], e.g. left:4.2:0.2:40:90"
    if len(parts) not in (4, 5):
        raise ConfigError(f"bad slip {text!r}: {usage}")
    leg = parts[0].lower()
    if leg not in LEGS:
        raise ConfigError(f"bad slip {text!r}: leg must be 'left' or 'right'; {usage}")
    try:
        numbers = [float(p) for p in parts[1:]]
    except ValueError:
        raise ConfigError(f"bad slip {text!r}: not a number; {usage}") from None
    return InjectedSlip(leg, *numbers)  # type: ignore[arg-type]


@dataclass(frozen=True)
class GaitSpec:
    """A slow LIPM walk like the paper's (SURALP, 114 kg). Lengths m, times s, rates Hz."""

    mass: float = 114.0
    com_height: float = 0.8
    steps: int = 4
    step_length: float = 0.15
    step_width: float = 0.18  # feet at ±step_width/2 from the walking line
    single_support: float = 0.6
    double_support: float = 0.9
    stand_start: float = 2.0
    stand_end: float = 1.5
    heading_deg: float = 0.0  # walking direction in the world, from x towards y
    origin: tuple[float, float] = (0.0, 0.0)  # world position of the walking line's start
    imu_rate: float = 1000.0
    ft_rate: float = 1000.0
    zmp_rate: float = 500.0
    imu_noise: float = 0.02  # m/s², std per axis
    force_noise: float = 0.5  # N, std, horizontal
    fz_noise: float = 2.0  # N, std
    zmp_noise: float = 0.001  # m, std
    imu_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s², IMU frame
    trunk_sway_deg: float = 1.0  # amplitude of roll and pitch
    slips: tuple[InjectedSlip, ...] = ()
    seed: int = 0
    start_ns: int = 1_765_000_000_000_000_000  # absolute epoch of the first truth row
    stamp_jitter_ns: int = 20_000  # std of the sampling clock jitter
    max_channel_offset_ns: int = 2_000_000  # each channel starts up to this much after start_ns
    transport_delay_ns: tuple[int, int] = (200_000, 2_000_000)  # log time − header stamp, uniform
    # Additive log options (defaults give the logs of earlier versions, byte for byte):
    publish_zmp: bool = True  # False: no ZMP channel; the ZMP must come from the feet
    publish_tf: bool = False  # /tf: world -> l_sole, r_sole (tf_rate); /tf_static: *_sole -> *_ft
    tf_rate: float = 100.0
    tf_base: bool = False  # /tf through base_link: world -> base_link (the CoM, IMU orientation) -> soles
    ft_height: float = 0.0  # m, F/T sensor origin above the sole: torques τ = (d·f_y, −d·f_x, 0)
    wrench_frame: Literal["world", "foot"] = "world"  # "foot": wrenches in l_ft / r_ft (foot yaw)

    def __post_init__(self) -> None:
        positive = {
            "mass": self.mass, "com_height": self.com_height, "step_width": self.step_width,
            "single_support": self.single_support, "double_support": self.double_support,
            "imu_rate": self.imu_rate, "ft_rate": self.ft_rate, "zmp_rate": self.zmp_rate,
        }  # fmt: skip
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"gait: {name} must be > 0, not {value!r}")
        if self.steps < 1:
            raise ConfigError(f"gait: steps must be >= 1, not {self.steps}")
        if self.stand_start < 0 or self.stand_end < 0:
            raise ConfigError("gait: stand_start and stand_end must be >= 0 s")
        if self.start_ns % GRID_PERIOD_NS:
            raise ConfigError(f"gait: start_ns must be a whole number of ms (the grid), not {self.start_ns}")
        if self.wrench_frame not in ("world", "foot"):
            raise ConfigError(f"gait: wrench_frame must be 'world' or 'foot', not {self.wrench_frame!r}")
        if not (math.isfinite(self.ft_height) and self.ft_height >= 0) or self.tf_rate <= 0:
            raise ConfigError("gait: ft_height must be >= 0 m and tf_rate > 0 Hz")
        if len(self.imu_bias) != 3:
            raise ConfigError(f"gait: imu_bias needs 3 values (ax, ay, az), got {len(self.imu_bias)}")

    @property
    def duration_s(self) -> float:
        """Length of the log: stand (ending with the weight shift), steps × (SS + DS), stand."""
        return self.stand_start + self.steps * (self.single_support + self.double_support) + self.stand_end


@dataclass(frozen=True)
class Truth:
    """The simulator's truth on the 1 ms grid. World frame; [:, 0] = x, [:, 1] = y; contact [left, right]."""

    stamp_ns: I64  # (N,)
    com: F64  # (N, 2) m
    com_vel: F64  # (N, 2) m/s
    com_acc: F64  # (N, 2) m/s², = (g/z_c)(com − zmp)
    zmp: F64  # (N, 2) m
    fz: F64  # (N, 2) N, vertical force per leg [left, right]
    applied_left: F64  # (N, 2) N, horizontal force the left leg must transmit
    applied_right: F64  # (N, 2) N
    slip_left: F64  # (N, 2) N, friction deficit; measured = applied − slip
    slip_right: F64  # (N, 2) N
    contact: Bool  # (N, 2)
    foot_left: F64  # (N, 2) m, sole centre
    foot_right: F64  # (N, 2) m
    imu_quat: F64  # (N, 4) w, x, y, z, IMU frame to world

    @property
    def time_s(self) -> F64:
        return (self.stamp_ns - self.stamp_ns[0]) / 1e9

    def __len__(self) -> int:
        return len(self.stamp_ns)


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
        from vsfs_cli.simtf import transforms  # the TF side of the simulation

        chans = {r: c for r, c in self.channels.items() if r not in ("tf", "tf_static")}
        tf = transforms(self) if "tf" in self.channels else None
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
    return p_heading @ _rot2(spec.heading_deg).T + np.asarray(spec.origin, dtype=float)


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
        from vsfs_cli.simtf import tf_channels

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


def _clock(spec: GaitSpec, truth: Truth, rate: float, rng: np.random.Generator) -> tuple[I64, I64]:
    """Header stamps (sampling instants, with jitter) and log times (+ transport delay, FIFO order)."""
    period = round(1e9 / rate)
    offset = int(rng.integers(0, spec.max_channel_offset_ns + 1))
    span = int(truth.stamp_ns[-1] - truth.stamp_ns[0])
    jitter_cap = 3 * spec.stamp_jitter_ns
    count = (span - offset - jitter_cap) // period + 1
    k = np.arange(count, dtype=np.int64)
    jitter = np.clip(rng.normal(0.0, spec.stamp_jitter_ns, count), -jitter_cap, jitter_cap)
    header = spec.start_ns + offset + k * period + np.round(jitter).astype(np.int64)
    # The transport delay wanders (a random walk folded into [lo, hi]) rather than jumping, so the
    # log times keep the sampling order; the FIFO guard below only matters at very high rates.
    lo, hi = spec.transport_delay_ns
    width = max(hi - lo, 1)
    walk = rng.uniform(0, width) + np.cumsum(rng.normal(0.0, width / 60, count))
    folded = width - np.abs(np.mod(walk, 2 * width) - width)
    raw = header + lo + np.round(folded).astype(np.int64)
    step = 1_000  # ns; a FIFO transport delivers in order, at least 1 µs apart
    log = np.maximum.accumulate(raw - k * step) + k * step
    return header, log


def _at(truth: Truth, header: I64, values: F64) -> F64:
    """Truth values (N, ...) linearly interpolated at the header stamps."""
    x = (header - truth.stamp_ns[0]).astype(float)
    xp = (truth.stamp_ns - truth.stamp_ns[0]).astype(float)
    flat = values.reshape(len(values), -1)
    out = np.stack([np.interp(x, xp, flat[:, i]) for i in range(flat.shape[1])], axis=-1)
    return out.reshape((len(header),) + values.shape[1:])


def _quantise(x: F64, lsb: float) -> F64:
    return np.round(x / lsb) * lsb


def _imu_channel(spec: GaitSpec, truth: Truth, rng: np.random.Generator) -> Channel:
    header, log = _clock(spec, truth, spec.imu_rate, rng)
    acc = _at(truth, header, truth.com_acc)
    quat = _at(truth, header, truth.imu_quat)
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    a_world = np.column_stack([acc, np.full(len(header), GRAVITY)])  # constant height: a_z = 0
    f_imu = np.einsum("nji,nj->ni", quat_matrix(quat), a_world)  # Rᵀ·(a + g)
    f_imu += np.asarray(spec.imu_bias) + rng.normal(0.0, spec.imu_noise, f_imu.shape)
    f_imu = _quantise(f_imu, ACC_LSB)
    quat = _quantise(quat, QUAT_LSB)
    fields = {name: f_imu[:, i] for i, name in enumerate(("ax", "ay", "az"))}
    fields |= {name: quat[:, i] for i, name in enumerate(("qw", "qx", "qy", "qz"))}
    if spec.tf_base:  # the kinematic log: a gyro consistent with the trunk's sway, ω = 2 (q* ⊗ q̇)_xyz
        q = truth.imu_quat / np.linalg.norm(truth.imu_quat, axis=-1, keepdims=True)
        dq = np.gradient(q, GRID_PERIOD_NS / 1e9, axis=0)
        w, v = q[:, :1], q[:, 1:]
        dw, dv = dq[:, :1], dq[:, 1:]
        omega = 2.0 * (w * dv - dw * v - np.cross(v, dv))
        gyro = _at(truth, header, omega)
        fields |= {name: gyro[:, i] for i, name in enumerate(("gx", "gy", "gz"))}
    return Channel(TOPICS["imu"], MSGTYPES["imu"], header, log, fields)


def _wrench_channel(spec: GaitSpec, truth: Truth, leg: Leg, rng: np.random.Generator) -> Channel:
    header, log = _clock(spec, truth, spec.ft_rate, rng)
    applied = truth.applied_left if leg == "left" else truth.applied_right
    slip = truth.slip_left if leg == "left" else truth.slip_right
    fz = truth.fz[:, 0 if leg == "left" else 1]
    horiz = _at(truth, header, applied - slip) + rng.normal(0.0, spec.force_noise, (len(header), 2))
    vert = _at(truth, header, fz) + rng.normal(0.0, spec.fz_noise, len(header))
    zeros = np.zeros(len(header))
    fields = {
        "fx": _quantise(horiz[:, 0], FORCE_LSB),
        "fy": _quantise(horiz[:, 1], FORCE_LSB),
        "fz": _quantise(vert, FORCE_LSB),
        "tx": zeros,
        "ty": zeros.copy(),
        "tz": zeros.copy(),
    }
    frame = "world"
    if spec.wrench_frame == "foot" or spec.ft_height:
        from vsfs_cli.simtf import foot_wrench

        fields, frame = foot_wrench(spec, leg, fields)
    return Channel(TOPICS[leg], MSGTYPES[leg], header, log, fields, frame_id=frame)


def _zmp_channel(spec: GaitSpec, truth: Truth, rng: np.random.Generator) -> Channel:
    header, log = _clock(spec, truth, spec.zmp_rate, rng)
    p = _at(truth, header, truth.zmp) + rng.normal(0.0, spec.zmp_noise, (len(header), 2))
    p = _quantise(p, ZMP_LSB)
    return Channel(TOPICS["zmp"], MSGTYPES["zmp"], header, log, {"x": p[:, 0], "y": p[:, 1]})
