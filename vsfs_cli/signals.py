"""The shared vocabulary: decoded channels, signals on the grid, and results.

Times are int64 nanoseconds throughout; values are float64 arrays. Nothing here knows a file format.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
Bool = NDArray[np.bool_]

GRID_PERIOD_NS = 1_000_000
GRAVITY = 9.806

Role = Literal["imu", "left", "right", "zmp"]
ROLES: tuple[Role, ...] = ("imu", "left", "right", "zmp")

# Field names a reader fills per role. Optional fields may be absent from Channel.fields.
ROLE_FIELDS: dict[str, tuple[str, ...]] = {
    "imu": ("ax", "ay", "az", "qw", "qx", "qy", "qz", "wx", "wy", "wz"),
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


@dataclass(frozen=True)
class TopicInfo:
    """One channel of a log as `vsfs info` lists it."""

    topic: str
    msgtype: str
    count: int
    start_ns: int
    end_ns: int
    role: str | None = None  # the role it was mapped to
    reason: str = ""  # why it was (not) mapped

    @property
    def rate_hz(self) -> float:
        span = (self.end_ns - self.start_ns) / 1e9
        return (self.count - 1) / span if self.count > 1 and span > 0 else 0.0


@dataclass(frozen=True)
class Channel:
    """One decoded channel, samples in the order read (not yet sorted or resampled).

    header_ns: the message's own stamp (equal to log_ns where the message has none), shape (n,).
    log_ns:    the time the log recorded it, shape (n,).
    fields:    field name (see ROLE_FIELDS) -> values, shape (n,) each.
    """

    topic: str
    msgtype: str
    header_ns: I64
    log_ns: I64
    fields: dict[str, F64]
    frame_id: str = ""  # the header's frame_id of the first message ('' if none)

    def __len__(self) -> int:
        return len(self.log_ns)


@dataclass(frozen=True)
class Transforms:
    """TF edges as logged (tf2_msgs/TFMessage), one row per transform, in the order read.

    Row i: the pose of frame child[i] in frame parent[i] at stamp_ns[i] (header or log time, as the
    reader was told): translation (n, 3) m, rotation (n, 4) w, x, y, z. static[i]: from /tf_static,
    valid at all times.
    """

    stamp_ns: I64
    log_ns: I64
    parent: tuple[str, ...]
    child: tuple[str, ...]
    translation: F64
    rotation: F64
    static: Bool

    def __len__(self) -> int:
        return len(self.stamp_ns)


@dataclass(frozen=True)
class RawLog:
    """What a reader hands on: the channels chosen for each role, plus log metadata."""

    path: str
    channels: dict[str, Channel]  # role -> channel; "imu", "left", "right" and optionally "zmp"
    metadata: dict[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    transforms: Transforms | None = None  # every TF edge of the log's TF topics, if any were mapped


@dataclass(frozen=True)
class Signals:
    """Inputs resampled onto the grid. Row k is at stamp_ns[k].

    Rows are contiguous within each segment; between segments lie gaps whose rows are absent.
    imu_acc:    (N, 3) specific force in the IMU frame, m/s², gravity included.
    imu_quat:   (N, 4) orientation w, x, y, z (IMU frame to world), or None if the log has none.
    left_force, right_force: (N, 3) ground reaction force on the robot, world frame, N.
    zmp:        (N, 2) measured ZMP, world frame, m.
    inertial_left, inertial_right: (N, 2) optional horizontal inertial forces (eq. 15), N.
    segments:   [start, stop) row ranges of contiguous data.
    imu_gyro:   (N, 3) angular velocity, IMU frame, rad/s, or None.
    left_in_imu, right_in_imu: (N, 3) each foot's contact point (its centre of pressure) in the IMU
                frame, m, from the encoders' TF (base -> foot), or None: the kinematic evidence.
    left_rate_in_imu, right_rate_in_imu: (N, 3) the velocity of the foot's material point there, IMU
                frame, m/s (ṙ of v = v_b + R(ω × r + ṙ)).
    kinematics: the TF frames they came from, as "base: imu, left, right" ('' when none).
    """

    stamp_ns: I64
    imu_acc: F64
    imu_quat: F64 | None
    left_force: F64
    right_force: F64
    zmp: F64
    left_torque: F64 | None = None
    right_torque: F64 | None = None
    inertial_left: F64 | None = None
    inertial_right: F64 | None = None
    segments: tuple[tuple[int, int], ...] = ()
    period_ns: int = GRID_PERIOD_NS
    warnings: tuple[str, ...] = ()
    imu_gyro: F64 | None = None
    left_in_imu: F64 | None = None
    right_in_imu: F64 | None = None
    left_rate_in_imu: F64 | None = None
    right_rate_in_imu: F64 | None = None
    kinematics: str = ""

    def __len__(self) -> int:
        return len(self.stamp_ns)

    @property
    def has_kinematics(self) -> bool:
        """Foot positions from TF and an IMU orientation: what the contact-point velocity needs."""
        return self.left_in_imu is not None and self.right_in_imu is not None and self.imu_quat is not None

    @property
    def period_s(self) -> float:
        return self.period_ns / 1e9

    def segment_ranges(self) -> tuple[tuple[int, int], ...]:
        return self.segments or ((0, len(self.stamp_ns)),)


# Support phase codes, one per row.
DOUBLE, LEFT, RIGHT, FLIGHT = 0, 1, 2, 3
PHASE_NAMES = {DOUBLE: "double", LEFT: "left", RIGHT: "right", FLIGHT: "flight"}


@dataclass(frozen=True)
class Estimate:
    """Per-row outputs of the VSFS pipeline, aligned with Signals.stamp_ns. All world frame.

    com: corrected CoM ĉ (N, 2); com_vel, com_acc: filter ċ, c̈ (N, 2); com_offset: Δc (N, 2);
    ext_force: m·Δc̈ (N, 2); zmp: measured ZMP (N, 2); alpha: (N,); contact: (N, 2) bool, [left, right];
    phase: (N,) int8 support phase codes; est_*, meas_*, slip_*: (N, 2) horizontal forces, N;
    slipping: (N, 2) bool, [left, right], inside a detected slip event.
    vel_left, vel_right: (N, 2) horizontal world velocity of the contact point, m/s (NaN: no kinematics);
    traction: (N, 2) |F_t|/F_n per foot (NaN out of contact); score: (N, 2) slip score in [0, 1].
    """

    stamp_ns: I64
    com: F64
    com_vel: F64
    com_acc: F64
    com_offset: F64
    ext_force: F64
    zmp: F64
    alpha: F64
    contact: Bool
    phase: NDArray[np.int8]
    est_left: F64
    est_right: F64
    meas_left: F64
    meas_right: F64
    slip_left: F64
    slip_right: F64
    slipping: Bool
    vel_left: F64 | None = None
    vel_right: F64 | None = None
    traction: F64 | None = None
    score: F64 | None = None


@dataclass(frozen=True)
class SlipEvent:
    """A slip on one leg, in contact, long enough; end_ns is the last row in it. The paper's detector:
    |F_slip| above threshold; the fused one: the slip score (core/score.py). peak_n: max |F_slip| in it.
    distance_m, peak_speed_mps: of the contact point (NaN without kinematics); direction_deg: of its
    velocity at the peak speed, in the heading frame (0 forward, 90 left); phase: support phase at start."""

    leg: Literal["left", "right"]
    start_ns: int
    end_ns: int
    peak_n: float
    distance_m: float = float("nan")
    peak_speed_mps: float = float("nan")
    direction_deg: float = float("nan")
    phase: str = ""

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9


@dataclass(frozen=True)
class Analysis:
    """Everything the writers need: per-row estimate, events, and facts for the summary."""

    estimate: Estimate
    events: tuple[SlipEvent, ...]
    bias: F64  # (2,) world-frame horizontal acceleration bias removed, m/s² (zeros if none)
    c_ymax: float | None
    warnings: tuple[str, ...] = ()
    detector: str = "paper"  # which detector made the events: paper | fused
    evidence: tuple[str, ...] = ("vsfs",)  # what the fused score used: kinematic, friction, vsfs
    steps: tuple[Step, ...] = ()
    friction: dict[str, Friction] = field(default_factory=dict)  # per leg
    odometry_noise: float | None = None  # m/s, leg-odometry noise measured in double support (fused)


@dataclass(frozen=True)
class Step:
    """One stance of one leg (a contact run). Traction over its loaded rows; slip values over its
    slipping rows (distance, speed: NaN without kinematics); mu_kinetic: median traction while the
    contact point slides (NaN if it does not, or without kinematics)."""

    leg: Literal["left", "right"]
    step: int  # per leg, from 0
    start_ns: int
    end_ns: int  # the last row in contact
    mean_fz_n: float
    peak_traction: float
    slipped: bool
    distance_m: float
    peak_speed_mps: float
    peak_slip_n: float
    mu_kinetic: float


@dataclass(frozen=True)
class Friction:
    """Per foot: kinetic μ (median traction while sliding) and the static-μ lower bound (largest
    traction held without slipping), each with a 1-sigma uncertainty; NaN where the log cannot tell."""

    mu_kinetic: float
    mu_kinetic_sd: float
    mu_kinetic_samples: int
    mu_static_min: float
    mu_static_min_sd: float
