"""The shared vocabulary: decoded channels, signals on the grid, and results.

Times are int64 nanoseconds throughout; values are float64 arrays. Nothing here knows a file format.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
I32 = NDArray[np.int32]
Bool = NDArray[np.bool_]

GRID_PERIOD_NS = 1_000_000
GRAVITY = 9.806

Leg = Literal["left", "right"]
LEGS: tuple[Leg, Leg] = ("left", "right")

Role = Literal["imu", "left", "right", "zmp"]
ROLES: tuple[Role, ...] = ("imu", "left", "right", "zmp")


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
    fields:    field name (see roles.ROLE_FIELDS) -> values, shape (n,) each.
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

    Row i: the pose of frame frames[child[i]] in frame frames[parent[i]] at stamp_ns[i] (header or log
    time, as the reader was told): translation (n, 3) m, rotation (n, 4) w, x, y, z. static[i]: from
    /tf_static, valid at all times. Frame names (no leading slash) are stored once, in `frames`.
    """

    frames: tuple[str, ...]
    parent: I32
    child: I32
    stamp_ns: I64
    log_ns: I64
    translation: F64
    rotation: F64
    static: Bool

    def __len__(self) -> int:
        return len(self.stamp_ns)

    @classmethod
    def from_names(
        cls, parent: Sequence[str], child: Sequence[str], stamp_ns: I64, log_ns: I64, translation: F64,
        rotation: F64, static: Bool,
    ) -> Transforms:  # fmt: skip
        """The table from one parent and child name per row."""
        ids: dict[str, int] = {}
        p = np.array([ids.setdefault(f, len(ids)) for f in parent], dtype=np.int32)
        c = np.array([ids.setdefault(f, len(ids)) for f in child], dtype=np.int32)
        return cls(tuple(ids), p, c, stamp_ns, log_ns, translation, rotation, static)

    def names(self, ids: I32) -> list[str]:
        """The frame names of `ids` (e.g. `parent`, `child`)."""
        return [self.frames[i] for i in ids.tolist()]


@dataclass(frozen=True)
class Salvage:
    """What was recovered of a recording that was cut off mid-write (no index, summary or metadata).

    reason:        what was missing or cut, in a few words ("no index", "cut inside a chunk" ...).
    bytes_read:    bytes of the input, from its start, that the recovered records occupy.
    bytes_present: the input's size (a bag directory: its storage files together).
    messages:      messages recovered, every topic counted.
    last_good_ns:  log time of the last message recovered (0 if none).
    """

    reason: str
    bytes_read: int
    bytes_present: int
    messages: int
    last_good_ns: int

    def describe(self) -> str:
        """One line for people: what was read of what, and where the readable part ends."""
        share = self.bytes_read / self.bytes_present if self.bytes_present else 0.0
        return (
            f"salvaged ({self.reason}): {self.messages} messages from {self.bytes_read} of "
            f"{self.bytes_present} bytes ({share:.0%}); the readable part ends at byte {self.bytes_read}, "
            f"log time {format_stamp(self.last_good_ns)}"
        )


def format_stamp(ns: int) -> str:
    """An absolute time in ns as seconds and, if it looks like an epoch time, UTC."""
    import datetime

    text = f"{ns / 1e9:.3f} s"
    if ns > 10**17:  # after 1973: a wall-clock time, not time since boot
        utc = datetime.datetime.fromtimestamp(ns // 10**6 / 1e3, tz=datetime.UTC)
        text += f" ({utc:%Y-%m-%d %H:%M:%S}.{ns // 10**6 % 1000:03d} UTC)"
    return text


@dataclass(frozen=True)
class RawLog:
    """What a reader hands on: the channels chosen for each role, plus log metadata."""

    path: str
    channels: dict[str, Channel]  # role -> channel; "imu", "left", "right" and optionally "zmp"
    metadata: dict[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    transforms: Transforms | None = None  # every TF edge of the log's TF topics, if any were mapped
    salvage: Salvage | None = None  # set when the log was recovered from a cut-off recording
    # where the base -> foot kinematics came from, for `vsfs info` and the summary: "tf",
    # "joint_states+urdf (URDF from ...)" or "none: <why>" ('' when not decided: no TF or joints read)
    kinematics_source: str = ""
    # the /joint_states read for kinematics, decoded when called (readers/kinematics_source.py)
    joint_states: Callable[[], JointStates] | None = None
    robot_description: str | None = None  # the URDF text of /robot_description, if it was read


def kinematics_facts(source: str) -> dict[str, str] | None:
    """A kinematics source as readers/kinematics_source.py words it ("tf (/tf, /tf_static)",
    "joint_states+urdf (/joint_states, URDF from F): /tf has no foot frames", "none: <why>", "not
    known: <why>") as JSON facts for scripts: the source ("tf", "joint_states+urdf", "none", "not
    known"), the inputs it reads, why it was chosen, and the sentence itself. None for ''."""
    if not source:
        return None
    head, _, why = source.partition(": ")
    kind, _, inputs = head.partition(" (")
    if kind == "tf" and not why:
        why = "TF holds a frame of each foot"
    return {"source": kind, "inputs": inputs.removesuffix(")"), "why": why, "description": source}


@dataclass(frozen=True)
class JointStates:
    """sensor_msgs/JointState positions as logged: one column per joint name, message i in row i.

    position[i, j]: joint names[j] in message i (rad or m; NaN where message i did not name it).
    stamp_ns: header stamps (the log time where unset); log_ns: the log's times."""

    names: tuple[str, ...]
    stamp_ns: I64
    log_ns: I64
    position: F64

    def __len__(self) -> int:
        return len(self.stamp_ns)


@dataclass(frozen=True)
class SensorHeight:
    """A leg's F/T sensor frame, its origin `height_m` above the sole frame's as the log's TF gives it
    (align/sensor_height.py), for the check against [robot] ft_sensor_height."""

    leg: str
    sole: str
    sensor: str
    height_m: float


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
    imu_lever:  (3,) the base frame's origin in the IMU frame, m, when TF fixes the IMU to the base away
                from it, or None: the fused detector then estimates the velocity of the base's origin.
    tf_lag:     the TF stamps' lag behind the IMU's as align/lag.py found it: {"estimate_ms",
                "correlation", "applied"} (applied: the kinematics above are on the IMU's clock), or None
                when the log could not tell.
    kinematic_gaps: the holes in the kinematics' topic (align/kinematics.find_holes), whose rows have
                no contact point (NaN in left/right_in_imu and their rates): {"topic", "gaps", "over_s",
                "longest_s", "longest_at_s", "without_kinematics_s"}, or None when it has none. For the
                paper's detector: the holes above the feet's frames, across which their world poses,
                the wrenches' rotations and a ZMP computed from them are interpolated.
    ft_sensor_heights: per leg whose TF rigidly joins its sensor frame to a sole frame, that height.
    """

    stamp_ns: I64
    imu_acc: F64
    imu_quat: F64 | None
    left_force: F64
    right_force: F64
    zmp: F64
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
    imu_lever: F64 | None = None
    tf_lag: dict[str, float | bool] | None = None
    kinematic_gaps: dict[str, float | int | str] | None = None
    ft_sensor_heights: tuple[SensorHeight, ...] = ()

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

    def force(self, leg: str) -> F64:
        """One foot's ground reaction force (N, 3), world frame, N."""
        return _of_leg(leg, self.left_force, self.right_force)


def _of_leg(leg: str, left: F64, right: F64) -> F64:
    if leg == "left":
        return left
    if leg == "right":
        return right
    raise ValueError(f"leg must be 'left' or 'right', not {leg!r}")


# Support phase codes, one per row.
DOUBLE, LEFT, RIGHT, FLIGHT = 0, 1, 2, 3
PHASE_NAMES = {DOUBLE: "double", LEFT: "left", RIGHT: "right", FLIGHT: "flight"}


class LegForces(NamedTuple):
    """One leg's horizontal forces, world frame, N, each (N, 2): estimated applied, measured, slip."""

    est: F64
    meas: F64
    slip: F64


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

    def leg(self, leg: str) -> LegForces:
        """The forces of one leg, "left" or "right"."""
        return LegForces(
            _of_leg(leg, self.est_left, self.est_right),
            _of_leg(leg, self.meas_left, self.meas_right),
            _of_leg(leg, self.slip_left, self.slip_right),
        )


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
    noise_floors: dict[str, float] | None = None  # the floors measured and the thresholds used (fused)

    @property
    def from_score(self) -> bool:
        """True when the events came from the fused slip score with kinematic evidence, so views lead
        with the contact point's motion; else they came from |F_slip| against its threshold."""
        return self.detector == "fused" and "kinematic" in self.evidence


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
