"""The fused detector, and what both detectors report beyond the paper: slip speed and distance,
traction, scores, the step table and μ per foot.

Given the paper's results (contact, |F_slip|, its events), per foot and row:
- with kinematics: the contact point's world velocity (motion.py), the score from kinematic, friction
  and VSFS evidence (score.py), and events where the score stays above ½, extended on both sides down
  to the release score (offline: the slip's start is where the speed left the label's 2 cm/s, not
  where it reached the trigger's speed);
- without: the paper's events, unchanged, and the VSFS score; there is nothing to fuse them with
  (the traction ratio alone does not say whether a foot slides).
`detector = "paper"` keeps the paper's events and skips the kinematics altogether.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from vsfs_cli.core.friction import LOADED_SHARE, foot_friction, stance_steps, traction_ratio
from vsfs_cli.core.motion import MotionParams, estimate_motion, relative_velocity
from vsfs_cli.core.runs import runs, schmitt
from vsfs_cli.core.score import (
    LEVELS,
    friction_odds,
    kinematic_odds,
    slip_score,
    vsfs_odds,
)
from vsfs_cli.model.params import DetectParams
from vsfs_cli.model.rotation import rotate
from vsfs_cli.model.signals import F64, GRAVITY, PHASE_NAMES, Bool, Friction, Signals, SlipEvent, Step

# The slip label's own definition (physically: what counts as a slip), not a tuned threshold.
JOIN_GAP_S = 0.03  # sliding runs closer than this are one slip
MIN_SLIP_DISTANCE_M = 0.003  # a slip travels at least 3 mm (touch-down chatter of < 1 mm does not)
TOUCH_SHARE = 0.02  # of m·g: a foot carrying this much touches the ground (its slips count)
LEGS: tuple[Literal["left", "right"], Literal["left", "right"]] = ("left", "right")


@dataclass(frozen=True)
class Fused:
    """What the fused stage adds to an Analysis. vel: (N, 2, 2) horizontal contact-point velocity
    [left, right] (NaN without kinematics); traction, score: (N, 2)."""

    detector: str
    evidence: tuple[str, ...]
    events: tuple[SlipEvent, ...]
    slipping: Bool
    vel: F64
    traction: F64
    score: F64
    steps: tuple[Step, ...]
    friction: dict[str, Friction]
    odometry_noise: float | None


def choose_detector(detect: DetectParams, sig: Signals) -> str:
    """auto: fused when the log has kinematics, else paper (then both give the same events)."""
    if detect.detector == "auto":
        return "fused" if sig.has_kinematics else "paper"
    return detect.detector


def fuse(
    sig: Signals,
    acc_w: F64,
    bias: F64,
    contact: Bool,
    phase: np.ndarray,
    heading: F64,
    slip: tuple[F64, F64],
    paper_events: tuple[SlipEvent, ...],
    paper_slipping: Bool,
    mass: float,
    detect: DetectParams,
    motion: MotionParams | None = None,
) -> Fused:
    """acc_w (N, 3): world acceleration, gravity removed; bias (2,): the standing lock's; heading (N,)
    rad; slip: the paper's F_slip per leg (N, 2); paper_events/paper_slipping: its events, mask (N, 2)."""
    n, T = len(sig), sig.period_s
    detector = choose_detector(detect, sig)
    weight = mass * GRAVITY
    forces = (sig.left_force, sig.right_force)
    traction = np.column_stack([traction_ratio(forces[j], contact[:, j]) for j in range(2)])
    mags = [np.hypot(s[:, 0], s[:, 1]) for s in slip]
    kinematic = detector == "fused" and sig.has_kinematics
    noise: float | None = None
    if kinematic:
        acc = acc_w.copy()
        acc[:, :2] -= bias
        vel, noise = _velocities(sig, acc, contact, T, motion)
        del acc
        speed = np.hypot(vel[:, :, 0], vel[:, :, 1])
        odds = np.zeros((n, 2))
        for j in range(2):
            odds[:, j] = (
                kinematic_odds(speed[:, j], detect.slip_speed, detect.slip_speed_release)
                + friction_odds(forces[j][:, :2], vel[:, j], forces[j][:, 2], weight)
                + vsfs_odds(mags[j], detect.slip_threshold, detect.release(), bounded=True)
            )
        # a foot touches the ground while it carries TOUCH_SHARE of the weight: lower than the contact
        # trigger's level, since a foot that lands moving skids while it is still lightly loaded
        touch = np.column_stack(
            [_touching(f[:, 2] > TOUCH_SHARE * weight, contact[:, j]) for j, f in enumerate(forces)]
        )
        score = np.column_stack([slip_score(odds[:, j], touch[:, j]) for j in range(2)])
        events, slipping = _score_events(sig, score, touch, mags, speed, detect.min_slip_duration)
        evidence: tuple[str, ...] = ("kinematic", "friction", "vsfs")
    else:
        vel = np.full((n, 2, 2), np.nan)
        alone = [vsfs_odds(m, detect.slip_threshold, detect.release(), bounded=False) for m in mags]
        score = np.column_stack([slip_score(alone[j], contact[:, j]) for j in range(2)])
        events, slipping = list(paper_events), paper_slipping
        evidence = ("vsfs",)
    speed_or_none = speed if kinematic else None
    events = [_describe(e, sig, vel, speed_or_none, phase, heading) for e in events]
    steps: list[Step] = []
    friction: dict[str, Friction] = {}
    loaded = np.column_stack([f[:, 2] >= LOADED_SHARE * weight for f in forces])
    for j, leg in enumerate(LEGS):
        leg_steps: list[Step] = []
        for a, b in sig.segment_ranges():
            leg_steps += stance_steps(
                leg, sig.stamp_ns[a:b], contact[a:b, j], forces[j][a:b, 2], traction[a:b, j], mags[j][a:b],
                slipping[a:b, j], None if speed_or_none is None else speed_or_none[a:b, j], weight,
                detect.slip_speed_release, T, first_step=len(leg_steps), v_slide=detect.slip_speed,
            )  # fmt: skip
        sliding = (
            slipping[:, j] & (speed_or_none[:, j] > detect.slip_speed)
            if speed_or_none is not None
            else np.zeros(n, dtype=bool)
        )
        friction[leg] = foot_friction(traction[:, j], loaded[:, j], sliding, leg_steps)
        steps += leg_steps
    steps.sort(key=lambda s: (s.start_ns, s.leg))
    events.sort(key=lambda e: (e.start_ns, e.leg))
    return Fused(
        detector, evidence, tuple(events), slipping, vel, traction, score, tuple(steps), friction, noise
    )


def _touching(light: Bool, contact: Bool) -> Bool:
    """Rows of the runs of `light` load that reach a contact run: the touch-down and lift-off around a
    stance. A run that never reaches contact is the swing foot's own inertia on the sensor, not ground."""
    out = np.array(contact, dtype=bool)
    starts, stops = runs(light | contact)
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        if contact[a:b].any():
            out[a:b] = True
    return out


def _velocities(
    sig: Signals, acc_w: F64, contact: Bool, T: float, motion: MotionParams | None
) -> tuple[F64, float]:
    """Horizontal contact-point velocities (N, 2, 2), segment by segment, and the largest measured
    leg-odometry noise (m/s)."""
    p = motion or MotionParams()
    assert sig.imu_quat is not None
    assert sig.left_in_imu is not None
    assert sig.right_in_imu is not None
    vel = np.full((len(sig), 2, 2), np.nan)
    noise = 0.0
    lever = sig.imu_lever if sig.imu_gyro is not None else None
    for a, b in sig.segment_ranges():  # segment by segment: the (N, 2, 3) temporaries only of one
        quat = sig.imu_quat[a:b] / np.linalg.norm(sig.imu_quat[a:b], axis=1, keepdims=True)
        gyro = None if sig.imu_gyro is None else sig.imu_gyro[a:b]
        acc, shift = acc_w[a:b], np.zeros(3)
        if lever is not None and gyro is not None and b - a > 1:
            acc, shift = acc + rotate(quat, _lever_acceleration(gyro, lever, T)), lever
        feet = ((sig.left_in_imu, sig.left_rate_in_imu), (sig.right_in_imu, sig.right_rate_in_imu))
        u = np.empty((b - a, 2, 3))
        for j, (r, rr) in enumerate(feet):
            u[:, j] = relative_velocity(
                quat, gyro, r[a:b] - shift, None if rr is None else rr[a:b], T, p.rate_rows
            )
        del quat
        m = estimate_motion(acc, u, contact[a:b], T, p)
        np.add(m.base_vel[:, None, :2], u[:, :, :2], out=vel[a:b])  # the contact points', horizontal
        noise = max(noise, m.odometry_noise)
        del m, u, acc
    return vel, noise


def _lever_acceleration(gyro: F64, r: F64, T: float) -> F64:
    """α × r + ω × (ω × r), (N, 3) IMU frame: how much more than the IMU a point r (3,) of its rigid
    body accelerates (the base's origin: the velocity estimated is then that of the base, wherever the
    IMU sits). α by central differences: its integral telescopes, so the gyro's noise does not add up
    in the velocity, and a touchdown's jolt cancels where the IMU felt it."""
    alpha = np.gradient(gyro, T, axis=0)
    out: F64 = np.cross(alpha, r) + np.cross(gyro, np.cross(gyro, r))
    return out


def _score_events(
    sig: Signals, score: F64, contact: Bool, mags: list[F64], speed: F64, min_duration_s: float
) -> tuple[list[SlipEvent], Bool]:
    """Events where the score reaches LEVELS.on, extended both ways while it stays above LEVELS.off,
    in contact; runs less than JOIN_GAP_S apart are one slip; kept if they last min_duration_s and the
    contact point travels MIN_SLIP_DISTANCE_M. Peak: max |F_slip| in the event."""
    events: list[SlipEvent] = []
    slipping = np.zeros(score.shape, dtype=bool)
    min_ns = round(min_duration_s * 1e9)
    gap = round(JOIN_GAP_S / sig.period_s)
    for a, b in sig.segment_ranges():
        stamps = sig.stamp_ns[a:b]
        for j, leg in enumerate(LEGS):
            s, off = score[a:b, j], ~contact[a:b, j]
            fwd = schmitt(s, LEVELS.on, LEVELS.off, initial=False, force_off=off)
            bwd = schmitt(s[::-1], LEVELS.on, LEVELS.off, initial=False, force_off=off[::-1])[::-1]
            on = fwd | bwd
            starts, stops = runs(on)
            short = np.flatnonzero(starts[1:] - stops[:-1] < gap)
            for k in short:  # join: the rows between are the same slip
                on[stops[k] : starts[k + 1]] = True
            starts, stops = runs(on)
            for r0, r1 in zip(starts.tolist(), stops.tolist(), strict=True):
                travelled = float(speed[a + r0 : a + r1, j].sum() * sig.period_s)
                if stamps[r1 - 1] - stamps[r0] < min_ns or travelled < MIN_SLIP_DISTANCE_M:
                    continue
                slipping[a + r0 : a + r1, j] = True
                events.append(
                    SlipEvent(
                        leg, int(stamps[r0]), int(stamps[r1 - 1]), float(mags[j][a + r0 : a + r1].max())
                    )
                )
    return events, slipping


def _describe(
    ev: SlipEvent, sig: Signals, vel: F64, speed: F64 | None, phase: np.ndarray, heading: F64
) -> SlipEvent:
    """The event with its support phase, and with kinematics its distance, peak speed and direction."""
    a = int(np.searchsorted(sig.stamp_ns, ev.start_ns))
    b = int(np.searchsorted(sig.stamp_ns, ev.end_ns)) + 1
    out = replace(ev, phase=PHASE_NAMES[int(phase[a])])
    if speed is None:
        return out
    j = LEGS.index(ev.leg)
    s = speed[a:b, j]
    k = a + int(np.argmax(s))
    v = vel[k, j]
    c, sn = np.cos(heading[k]), np.sin(heading[k])
    direction = float(np.degrees(np.arctan2(-sn * v[0] + c * v[1], c * v[0] + sn * v[1])))
    T = sig.period_s
    return replace(out, distance_m=float(s.sum() * T), peak_speed_mps=float(s.max()), direction_deg=direction)
