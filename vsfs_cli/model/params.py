"""Parameters of the method: plain frozen dataclasses, shared by the core and the config loader."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from vsfs_cli.model.signals import GRAVITY
from vsfs_cli.model.window import Window

Split = Literal["alpha", "fz"]
Detector = Literal["auto", "paper", "fused"]

# The fused detector's slip score levels (core/score.py), here so that plots draw the lines it uses:
# an event starts where a foot's score reaches SCORE_ON and extends while it stays above SCORE_OFF, the
# score at the log-odds SCORE_RELEASE_ODDS.
SCORE_ON = 0.5
SCORE_RELEASE_ODDS = -2.0
SCORE_OFF = 0.5 * (1.0 + math.tanh(0.5 * SCORE_RELEASE_ODDS))  # sigmoid(SCORE_RELEASE_ODDS), 0.12


@dataclass(frozen=True)
class RobotParams:
    mass: float  # kg
    com_height: float  # z_c, m
    c_ymax: float | None = None  # m; None: recorded as |ĉ_lat| at each single-support start
    ft_sensor_height: float = 0.0  # m, F/T sensor origin above the sole (for a ZMP from the wrenches)


@dataclass(frozen=True)
class FilterParams:
    q: float = 1e-10  # Q = q·I4
    r: float = 1e-4  # R = r
    tau1: float = 1.0  # s, offset low-pass (τ1 > τ2)
    tau2: float = 0.05  # s, acceleration low-pass
    bias_lock: bool = True
    walking_line_window: float = 3.0  # s, centred window that defines the walking line and heading


@dataclass(frozen=True)
class DetectParams:
    slip_threshold: float = 15.0  # N, |F_slip| that starts an event
    slip_release: float | None = None  # N, |F_slip| that ends it; None: half the threshold
    min_slip_duration: float = 0.02  # s
    split: Split = "fz"
    contact_on: float | None = None  # N of F_z; None: 8 % of the robot's weight
    contact_off: float | None = None  # N of F_z; None: 4 % of the robot's weight
    contact_debounce: float = 0.005  # s
    # auto: fused when the log has kinematics (base -> foot TF and an IMU orientation), else paper;
    # the rule is the three methods below
    detector: Detector = "auto"
    slip_speed: float = 0.035  # m/s, contact-point speed that makes the kinematic score 0.5
    slip_speed_release: float = 0.02  # m/s, the slip label's own speed: an event extends down to it

    @property
    def tries_kinematics(self) -> bool:
        """Whether the aligner should look for the feet's kinematics: fused needs them, auto uses them
        when the log has them."""
        return self.detector != "paper"

    @property
    def quiet_without_kinematics(self) -> bool:
        """auto falls back to the paper's detector without a word when a log has no kinematics."""
        return self.detector == "auto"

    def chosen_detector(self, has_kinematics: bool) -> Literal["paper", "fused"]:
        """The detector that runs: auto is fused when the log has kinematics, else paper."""
        if self.detector == "auto":
            return "fused" if has_kinematics else "paper"
        return self.detector

    def release(self) -> float:
        return 0.5 * self.slip_threshold if self.slip_release is None else self.slip_release

    def contact_levels(self, mass: float) -> tuple[float, float]:
        weight = mass * GRAVITY
        on = 0.08 * weight if self.contact_on is None else self.contact_on
        off = 0.04 * weight if self.contact_off is None else self.contact_off
        return on, off


TimeSource = Literal["header", "log"]


@dataclass(frozen=True)
class ChannelParams:
    """Which log channel feeds each role. None: mapped automatically (README, Inputs)."""

    imu: str | None = None
    left: str | None = None
    right: str | None = None
    zmp: str | None = None
    time_source: TimeSource = "header"
    # CSV only: our column name (e.g. "left_fx") -> the file's column name.
    columns: tuple[tuple[str, str], ...] = ()
    max_gap: float = 0.02  # s; longer gaps split the log into segments
    # Foot positions when the log has no ZMP channel: pose topics, or TF frames (see feet.py).
    left_pose: str | None = None
    right_pose: str | None = None
    tf: str | None = None
    tf_static: str | None = None
    left_frame: str | None = None  # None: the frame_id of the foot's wrench, if TF knows it
    right_frame: str | None = None
    world_frame: str | None = None  # None: the root of the TF tree that holds the feet
    # The fused detector's kinematics (kinematics.py): None: found from the tree.
    base_frame: str | None = None
    imu_frame: str | None = None  # None: the IMU message's frame_id
    # role -> ((key, path), ...): where a custom message keeps its fields (messages.PATH_KEYS).
    paths: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = ()
    # role -> "header" | "log", overriding time_source for that channel.
    time_sources: tuple[tuple[str, str], ...] = ()
    # --start / --end (model/window.py `bound_value`: a bare number as the number, else the text): the
    # part of the log that is read; None: all of it.
    start: str | float | None = None
    end: str | float | None = None

    def window(self) -> Window:
        return Window.parse(self.start, self.end)

    def paths_of(self, role: str) -> dict[str, str]:
        return dict(dict(self.paths).get(role, ()))

    def time_source_of(self, role: str) -> TimeSource:
        chosen = dict(self.time_sources).get(role, self.time_source)
        return "log" if chosen == "log" else "header"
