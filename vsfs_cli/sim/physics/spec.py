"""What a physics scenario is: the robot, the gait, the ground, the pushes and the sensors (one table of
scenarios.toml; scenarios.py reads the file)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from vsfs_cli.errors import ConfigError

# how a log publishes the kinematics (channels.py): simple (base -> feet on /tf), robot (joint chains, as
# robot_state_publisher), joints (/joint_states and /robot_description, no joint TF)
TF_LAYOUTS = ("simple", "robot", "joints")


@dataclass(frozen=True)
class PatchSpec:
    """A low-μ patch under the planned footstep number `stance` (1 = the first step's landing; 0 and -1
    = the left and right feet where they stand at the start), or at world (x, y) when both are given."""

    mu: float
    stance: int | None = None
    x: float | None = None
    y: float | None = None
    length: float = 0.30  # m, along the walking line
    width: float = 0.14  # m, across it (the sole is 0.22 x 0.12)

    def __post_init__(self) -> None:
        if not (0 < self.mu <= 2):
            raise ConfigError(f"patch: mu must be in (0, 2], not {self.mu!r}")
        if (self.stance is None) == (self.x is None or self.y is None):
            raise ConfigError("patch: give either stance = N or both x and y (m, world)")
        if self.length <= 0 or self.width <= 0:
            raise ConfigError("patch: length and width must be > 0 m")


@dataclass(frozen=True)
class PushSpec:
    """A force on the torso, N, in the heading frame (x forward, y left), for `duration_s` from `start_s`."""

    start_s: float
    duration_s: float
    fx: float = 0.0
    fy: float = 0.0

    def __post_init__(self) -> None:
        if self.start_s < 0 or self.duration_s <= 0:
            raise ConfigError("push: start_s must be >= 0 s and duration_s > 0 s")


@dataclass(frozen=True)
class Scenario:
    name: str = "clean"
    description: str = ""
    mass: float = 60.0  # kg
    mu: float = 0.8  # floor
    steps: int = 8
    step_length: float = 0.15
    step_width: float = 0.18
    single_support: float = 0.6
    double_support: float = 0.3
    stand_start: float = 3.0  # s standing first: the analysis locks the IMU bias there (the LIPM's
    # weight shift starts growing ~e^{ωt} well before the first step; 2 s left it above the lock's tolerance)
    stand_end: float = 1.0
    heading_deg: float = 0.0
    lift: float = 0.05  # m, swing foot height at mid-swing
    patches: tuple[PatchSpec, ...] = ()
    pushes: tuple[PushSpec, ...] = ()
    imu_noise: float = 0.02  # m/s², std per axis
    gyro_noise: float = 0.002  # rad/s
    imu_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s², IMU frame
    force_noise: float = 0.5  # N
    # imperfect sensors (sensors.py): they change the log, never the MuJoCo run (SENSOR_FIELDS)
    tf_rate: float | None = None  # Hz of /tf (and the robot layout's /joint_states); None: 200 Hz
    tf_jitter_ms: float = 0.0  # std of the TF sampling instants (0: the other channels' 20 µs)
    tf_offset_ms: float = 0.0  # TF stamps this far behind the IMU's clock
    encoder_bits: int = 0  # absolute encoders' resolution, 2π / 2^bits (0: exact)
    backlash_deg: float = 0.0  # the joints' dead band, °
    imu_rate: float = 1000.0  # Hz
    gyro_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s, IMU frame
    force_drift: float = 0.0  # N per minute, each F/T sensor's offset
    publish_zmp: bool = True  # False: no /zmp, the analysis must build the CoP from TF and the wrenches
    tf_layout: str = "simple"  # TF_LAYOUTS: the log's kinematics (`vsfs simulate --tf-layout` outranks it)
    seed: int = 0
    expect_slip: bool = True  # does the scenario mean to make a foot slide (the tests check it does)
    tags: tuple[str, ...] = field(
        default_factory=tuple
    )  # "micro": a micro-slip scenario (bench_fused's goals)
    # another scenario of the file whose detected events this one must reproduce (e.g. its copy logged as
    # /joint_states + URDF instead of /tf); bench_fused compares the two
    same_events_as: str = ""

    def __post_init__(self) -> None:
        for name in ("mass", "mu", "step_width", "single_support", "double_support", "lift"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"scenario {self.name}: {name} must be > 0, not {value!r}")
        if self.steps < 1:
            raise ConfigError(f"scenario {self.name}: steps must be >= 1")
        for patch in self.patches:  # footstep k >= 1 is the k-th step's landing: the walk must reach it
            k = patch.stance
            if k is not None and not -1 <= k <= self.steps:
                fix = f"give --steps {k} or more, or" if k > self.steps else "instead"
                raise ConfigError(
                    f"scenario {self.name}: a patch lies under footstep {k}, which a walk of {self.steps} "
                    f"steps never reaches (its footsteps: -1 and 0, the starting feet, and 1..{self.steps}, "
                    f"the landings); {fix} put the patch under one of those"
                )
        if self.duration_s > 20.0:
            raise ConfigError(
                f"scenario {self.name}: {self.duration_s:.1f} s simulated, more than 20 s; use fewer steps"
            )
        for name in ("imu_bias", "gyro_bias"):
            if len(getattr(self, name)) != 3:
                raise ConfigError(f"scenario {self.name}: {name} needs 3 values")
        for name in ("tf_jitter_ms", "tf_offset_ms", "backlash_deg", "force_drift", "encoder_bits"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"scenario {self.name}: {name} must be >= 0")
        if self.tf_layout not in TF_LAYOUTS:
            raise ConfigError(f"scenario {self.name}: tf_layout {self.tf_layout!r}: use one of "
                              f"{', '.join(TF_LAYOUTS)}")  # fmt: skip
        for name in ("imu_rate", "tf_rate"):
            rate = getattr(self, name)
            if rate is not None and not 0 < rate <= 1000:
                raise ConfigError(f"scenario {self.name}: {name} must be in (0, 1000] Hz, not {rate!r}")

    @property
    def physics(self) -> Scenario:
        """The scenario with every sensor setting at its default: what the MuJoCo run depends on. Two
        scenarios with equal `physics` walk the same walk (run.run simulates it once)."""
        defaults: dict[str, Any] = {
            f.name: f.default for f in dataclasses.fields(Scenario) if f.name in SENSOR_FIELDS
        }
        # the bench's own keys (name, goal group, twin) shape neither the walk nor the log
        bench: dict[str, Any] = {"name": "", "description": "", "expect_slip": True, "tags": (),
                                 "same_events_as": ""}  # fmt: skip
        return dataclasses.replace(self, **bench, **defaults)

    @property
    def duration_s(self) -> float:
        return self.stand_start + self.steps * (self.single_support + self.double_support) + self.stand_end


# the keys that shape the log, not the walk (the noise's seed among them)
SENSOR_FIELDS = frozenset({
    "imu_noise", "gyro_noise", "imu_bias", "force_noise", "publish_zmp", "seed", "tf_rate", "tf_jitter_ms",
    "tf_offset_ms", "encoder_bits", "backlash_deg", "imu_rate", "gyro_bias", "force_drift", "tf_layout",
})  # fmt: skip
