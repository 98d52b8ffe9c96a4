"""The walk a simulation follows: the gait specification, the injected slips, and the truth on the grid.

Shared by the simulators (lipm.py) and by the files written from them (tf.py, rosmsgs.py, logfiles.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from vsfs_cli.errors import ConfigError
from vsfs_cli.model.signals import F64, GRAVITY, GRID_PERIOD_NS, I64, Bool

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
    return InjectedSlip(leg, *numbers)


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


def default_slips(spec: GaitSpec) -> tuple[InjectedSlip, ...]:
    """The slips of `vsfs simulate` without --clean or --slip: one in each single-support phase of the
    first four steps (two per leg), alternating forward and sideways, 4 % of the robot's weight.

    Step j (1-based) swings the left foot when j is odd, so the right foot is the stance foot; its
    single support starts at stand_start + double_support + (j - 1)·(single_support + double_support).
    Times are rounded to the ms, as a `--slip` would give them.
    """
    force = float(max(30.0, round(0.04 * spec.mass * GRAVITY)))
    cycle = spec.single_support + spec.double_support
    duration = round(0.5 * spec.single_support, 3)
    slips = []
    for j in range(1, min(spec.steps, 4) + 1):
        start = spec.stand_start + spec.double_support + (j - 1) * cycle + 0.2 * spec.single_support
        leg: Leg = "right" if j % 2 else "left"
        slips.append(InjectedSlip(leg, round(start, 3), duration, force, 0.0 if j <= 2 else 90.0))
    return tuple(slips)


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
        seconds: F64 = (self.stamp_ns - self.stamp_ns[0]) / 1e9
        return seconds

    def __len__(self) -> int:
        return len(self.stamp_ns)

    def foot(self, leg: str) -> F64:
        """One sole centre (N, 2), m."""
        return self.foot_left if leg == "left" else self.foot_right
