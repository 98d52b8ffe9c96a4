"""The fused detector, and what both detectors report beyond the paper: slip speed and distance,
traction, scores, the step table and μ per foot.

Given the paper's results (contact, |F_slip|, its events), per foot and row:
- with kinematics: the contact point's world velocity and its uncertainty (motion.py), the score from
  kinematic, creep, friction and VSFS evidence (score.py), and events where the score stays above ½,
  extended on both sides down to the release score and on while the speed stays out of its noise band
  (offline: the slip's start is where the foot first moved, not where it reached the trigger's speed),
  one slide unless the foot was seen holding in between (`_score_events`);
- without: the paper's events, unchanged, and the VSFS score; there is nothing to fuse them with
  (the traction ratio alone does not say whether a foot slides).
`detector = "paper"` keeps the paper's events and skips the kinematics altogether.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from functools import partial
from typing import Literal, TypeVar

import numpy as np

from vsfs_cli.core.extent import level_across, on_ground, vertical_band, vertically_still
from vsfs_cli.core.friction import (
    LOADED_SHARE,
    STANCE_GAP_S,
    foot_friction,
    stance_steps,
    traction_ratio,
)
from vsfs_cli.core.lever import segment_lever
from vsfs_cli.core.motion import MotionParams, estimate_motion, relative_velocities, row_noise
from vsfs_cli.core.noise import (
    at_least_the_floor,
    force_floor,
    held_ranges,
    held_rows,
    kinematic_reach,
    measure_floors,
    median_range,
)
from vsfs_cli.core.runs import hold_last, runs
from vsfs_cli.core.score import (
    CREEP_COS,
    LEVELS,
    against_motion,
    creep_odds,
    friction_odds,
    kinematic_odds,
    slip_score,
    stance_peak,
    stance_traction,
    vsfs_odds,
)
from vsfs_cli.model.finite import all_finite
from vsfs_cli.model.params import DetectParams
from vsfs_cli.model.rotation import normalized
from vsfs_cli.model.signals import F64, GRAVITY, PHASE_NAMES, Bool, Friction, Signals, SlipEvent, Step

# The slip label's own definition (physically: what counts as a slip), not a tuned threshold; the
# distance a slip travels is DetectParams.min_slip_distance.
JOIN_GAP_S = 0.03  # sliding runs closer than this are one slip
_ODDS_ROWS = 2**18  # rows of the evidence's temporaries at a time (a dozen (N,) on an hour: 0.35 GB)
NOISE_SPEED = math.sqrt(math.pi / 2)  # a still foot's mean speed, in standard deviations per axis (Rayleigh)
TOUCH_SHARE = 0.02  # of m·g: a foot carrying this much touches the ground (its slips count)
# a slide within the kinematics' reach (core/noise.py) counts when the friction opposed its motion
# (Coulomb: cos(F_t, −v) >= CREEP_COS) on at least this share of the rows the score found
OPPOSED_SHARE = 0.5
LEGS: tuple[Literal["left", "right"], Literal["left", "right"]] = ("left", "right")
_T = TypeVar("_T")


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
    noise_floors: dict[str, float] | None = None  # core/noise.py: the floors and thresholds used


Velocities = tuple[F64, F64, F64, float]  # (N, 2, 2) horizontal, (N, 2) vertical, (N,) sd, noise m/s


@dataclass(frozen=True)
class ForceTerms:
    """What `fuse` reads of the forces and the paper's F_slip alone, before any velocity: the pipeline
    makes them on its thread while the velocities are made beside it (`force_terms`); without them
    fuse makes each where it is first needed. traction (N, 2); per foot (N,): mags |F_slip|, loaded
    (F_z at LOADED_SHARE of m·g), limit (the stance's 20-row mean traction, `stance_traction`), peaks
    (`stance_peak`); force_n: the F/T noise floor (noise.force_floor)."""

    traction: F64
    mags: list[F64]
    loaded: list[Bool]
    limit: list[F64]
    peaks: list[F64]
    force_n: float


def force_terms(sig: Signals, contact: Bool, slip: tuple[F64, F64], mass: float) -> ForceTerms:
    """fuse's force-only terms (ForceTerms) of the signals' world forces, contact (N, 2) and the
    paper's F_slip per leg (N, 2)."""
    forces = (sig.left_force, sig.right_force)
    traction, mags = _traction(forces, contact), _magnitudes(slip)
    loaded, limit, peaks = _stance_limits(traction, forces, contact, mass * GRAVITY)
    return ForceTerms(traction, mags, loaded, limit, peaks, force_floor(forces, contact))


def _traction(forces: tuple[F64, F64], contact: Bool) -> F64:
    """(N, 2): each foot's traction ratio (friction.traction_ratio)."""
    return np.column_stack([traction_ratio(forces[j], contact[:, j]) for j in range(2)])


def _magnitudes(slip: tuple[F64, F64]) -> list[F64]:
    """|F_slip| per leg (N,)."""
    return [np.hypot(s[:, 0], s[:, 1]) for s in slip]


def _stance_limits(
    traction: F64, forces: tuple[F64, F64], contact: Bool, weight: float
) -> tuple[list[Bool], list[F64], list[F64]]:
    """Per foot (N,): the loaded rows, the stance's mean traction over them and its peak (ForceTerms)."""
    loaded_fz = [f[:, 2] >= LOADED_SHARE * weight for f in forces]
    limit = [stance_traction(traction[:, j], loaded_fz[j]) for j in range(2)]
    peaks = [stance_peak(traction[:, j], loaded_fz[j], contact[:, j], mean=limit[j]) for j in range(2)]
    return loaded_fz, limit, peaks


def choose_detector(detect: DetectParams, sig: Signals) -> str:
    """The detector that runs (the rule: DetectParams.chosen_detector); without kinematics both give
    the same events."""
    return detect.chosen_detector(sig.has_kinematics)


def fuse(
    sig: Signals,
    acc_w: list[F64],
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
    velocities: list[Velocities] | None = None,
    made: ForceTerms | None = None,
    pool: Executor | None = None,
) -> Fused:
    """acc_w: the base's world acceleration (N, 3), gravity removed (core/lever.py moved it from the
    IMU's point), as the one item of a list the caller hands
    over: taken out, overwritten and let go once the velocities are made (a copy, or the caller's
    reference, would hold 86 MB more through the fused stage on an hour's log); bias (2,): the standing
    lock's; heading (N,) rad; slip: the paper's F_slip per leg (N, 2); paper_events/paper_slipping: its
    events, mask (N, 2). velocities: `contact_velocities`' result when the caller made them already,
    as the one item of a list it hands over (acc_w is then not read). made: `force_terms` of these
    signals when the caller made them already (None: made here, each where first needed: an hour's
    grid holds none of them through the velocities' making). pool: a thread beside this one for the held
    feet's motion (beside the noise floors) and the right foot's evidence, events and steps (beside the
    left's); None: one after the other."""
    n, T = len(sig), sig.period_s
    detector = choose_detector(detect, sig)
    weight = mass * GRAVITY
    forces = (sig.left_force, sig.right_force)
    traction = _traction(forces, contact) if made is None else made.traction
    mags = _magnitudes(slip) if made is None else made.mags
    kinematic = detector == "fused" and sig.has_kinematics
    noise: float | None = None
    if kinematic:
        given = velocities.pop() if velocities else contact_velocities(sig, acc_w, bias, contact, motion)
        vel, vz, speed_sd, noise = given
        del given  # each array is let go where it is used last
        force_n = None if made is None else made.force_n
        stance = None if made is None else (made.loaded, made.limit, made.peaks)
        del made  # fuse's own references only: each list is let go where it is used last
        # how far the kinematics move a held foot, and a held foot's vertical velocity (core/extent.py):
        # with the stance's limits made already and a pool, on its thread beside the noise floors (neither
        # reads the other); else after them, the limits made then (an hour's grid: not held through the
        # floors' temporaries, 0.08 GB of its peak)
        beside = None
        if stance is not None and pool is not None:
            beside = pool.submit(_held_motion, vel, vz, _held(stance, contact, detect.creep_share), T)
        speed = np.hypot(vel[:, :, 0], vel[:, :, 1])
        detect, floors = measure_floors(detect, speed, forces, contact, force_n)  # thresholds to the noise
        speed_sd = at_least_the_floor(speed_sd, floors["speed_mps"], detect.creep_z)
        loaded_fz, limit, peaks = stance or _stance_limits(traction, forces, contact, weight)
        del stance
        if beside is None:
            ranges, band_z = _held_motion(
                vel, vz, _held((loaded_fz, limit, peaks), contact, detect.creep_share), T
            )
        else:
            ranges, band_z = beside.result()
        floors["position_m"] = median_range(ranges)
        floors["kinematic_reach_m"] = kinematic_reach(ranges)
        del beside, ranges
        # a foot touches the ground while it carries TOUCH_SHARE of the weight: lower than the contact
        # trigger's level, since a foot that lands moving skids while it is still lightly loaded, and one
        # that lifts off drags its toe while it unloads (bouncing off for less than the debounce);
        # and off the stance, a toe that touches the ground again within the label's JOIN_GAP_S of it,
        # the contact point vertically still (the label makes its sliding one slip with the stance's)
        # and at the stance's height across the gap (not a flight coming down onto it)
        # events end where the foot leaves the ground, not where the sensor stops reading its inertia
        smear = (motion or MotionParams()).rate_rows  # the velocity's half-window: a kick's rise smeared
        rows = (max(1, round(detect.contact_debounce / T)), round(JOIN_GAP_S / T), smear)
        each = partial(_foot_evidence, forces, contact, (vel, speed, speed_sd, vz), mags, peaks, band_z,
                       floors["force_n"], weight, detect, rows)  # fmt: skip
        feet = _per_foot(pool, each)  # each foot's own
        del each, peaks, loaded_fz  # (N,) each per foot: on an hour's grid 29 MB apiece
        score: F64 = np.column_stack([foot[0] for foot in feet])
        touch: Bool = np.column_stack([foot[1] for foot in feet])
        ground: Bool = np.column_stack([foot[2] for foot in feet])
        del feet, vz
        with np.errstate(invalid="ignore", divide="ignore"):
            z = speed / speed_sd[:, None]
        reach = floors["kinematic_reach_m"]
        found = _per_foot(pool, lambda j: _score_events(sig, score, ground, mags, (vel, speed, z), limit,
                                                         detect, (forces, reach), legs=(j,)))  # fmt: skip
        events = found[0][0] + found[1][0]
        slipping = np.column_stack([found[0][1][:, 0], found[1][1][:, 1]])
        del found, z, limit, touch, speed_sd
        evidence: tuple[str, ...] = ("kinematic", "friction", "vsfs")
    else:
        floors = None
        vel = np.full((n, 2, 2), np.nan)
        alone = [vsfs_odds(m, detect.slip_threshold, detect.release(), bounded=False) for m in mags]
        score = np.column_stack([slip_score(alone[j], contact[:, j]) for j in range(2)])
        events, slipping = list(paper_events), paper_slipping
        evidence = ("vsfs",)
    speed_or_none = speed if kinematic else None
    ground_or_none = ground if kinematic else None
    loaded = np.column_stack([f[:, 2] >= LOADED_SHARE * weight for f in forces])

    def leg_results(j: int) -> tuple[list[SlipEvent], list[Step], Friction]:
        """Foot j's events described, its steps and its μ (foot_friction)."""
        leg = LEGS[j]
        described = [_describe(e, sig, vel, speed_or_none, phase, heading, ground_or_none)
                     for e in events if e.leg == leg]  # fmt: skip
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
        return described, leg_steps, foot_friction(traction[:, j], loaded[:, j], sliding, leg_steps)

    results = _per_foot(pool, leg_results)
    events = [e for r in results for e in r[0]]
    steps = [s for r in results for s in r[1]]
    friction: dict[str, Friction] = {leg: r[2] for leg, r in zip(LEGS, results, strict=True)}
    steps.sort(key=lambda s: (s.start_ns, s.leg))
    events.sort(key=lambda e: (e.start_ns, e.leg))
    return Fused(
        detector,
        evidence,
        tuple(events),
        slipping,
        vel,
        traction,
        score,
        tuple(steps),
        friction,
        noise,
        floors,
    )


def _held(stance: tuple[list[Bool], list[F64], list[F64]], contact: Bool, share: float) -> Bool:
    """(N, 2): the rows where each foot cannot slide (noise.held_rows) from its loaded rows, stance
    traction and peak (`_stance_limits`) and contact (N, 2)."""
    loaded_fz, limit, peaks = stance
    return np.column_stack(
        [held_rows(limit[j], peaks[j], loaded_fz[j] & contact[:, j], share) for j in (0, 1)]
    )


def _held_motion(vel: F64, vz: F64, held: Bool, T: float) -> tuple[F64, float]:
    """The held runs' apparent ranges (noise.held_ranges) and the held rows' vertical band
    (extent.vertical_band) of the contact points' velocity (N, 2, 2) and vertical velocity (N, 2)."""
    return held_ranges(vel, held, T), vertical_band(vz, held)


def _per_foot(pool: Executor | None, fn: Callable[[int], _T]) -> list[_T]:
    """[fn(0), fn(1)]: the left foot's and the right's, fn(1) on `pool`'s thread beside fn(0) here when
    given (numpy's loops let go of the GIL). fn reads what it shares with the other foot, never writes it."""
    right = None if pool is None else pool.submit(fn, 1)
    left = fn(0)
    return [left, fn(1) if right is None else right.result()]


def _foot_evidence(
    forces: tuple[F64, F64], contact: Bool, motion: tuple[F64, F64, F64, F64], mags: list[F64],
    peaks: list[F64], band_z: float, force_sd: float, weight: float, detect: DetectParams,
    rows: tuple[int, int, int], j: int,
) -> tuple[F64, Bool, Bool]:  # fmt: skip
    """Foot j's score (N,), touch mask (`_touching`) and rows on the ground (extent.on_ground), from its
    log-odds of slipping (kinematic, creep, friction and VSFS evidence, made in blocks of _ODDS_ROWS).
    motion: the contact points' velocity (N, 2, 2), speed (N, 2), its sd (N,) and vertical velocity
    (N, 2); rows: the contact debounce's, the label's JOIN_GAP_S and the velocity's half-window. Reads
    its arguments only: the two feet's may be made at once."""
    vel, speed, speed_sd, vz = motion
    bounce, near, smear = rows
    f, n = forces[j], len(speed)
    odds = np.zeros(n)
    for start in range(0, n, _ODDS_ROWS):  # each row its own: in blocks, the same bits
        r = slice(start, start + _ODDS_ROWS)
        terms = against_motion(f[r, :2], vel[r, j])  # read by both the creep and friction odds
        creep = creep_odds(
            speed[r, j], speed_sd[r], f[r, :2], vel[r, j], f[r, 2], peaks[j][r], weight,
            detect.creep_z, detect.creep_share, terms,
        )  # fmt: skip
        kin = kinematic_odds(speed[r, j], detect.slip_speed, detect.slip_speed_release)
        odds[r] = (
            np.maximum(kin, creep)
            + friction_odds(f[r, :2], vel[r, j], f[r, 2], weight, terms, speed[r, j])
            + vsfs_odds(mags[j][r], detect.slip_threshold, detect.release(), bounded=True)
        )
        _paper_where_unseen(odds[r], mags[j][r], detect)
    flat = vertically_still(vz[:, j], band_z, speed_sd, detect.creep_z)
    level = level_across(vz[:, j], band_z, speed_sd, detect.creep_z)
    touch = _touching(f[:, 2] > TOUCH_SHARE * weight, contact[:, j], bounce, near, flat, level)
    del flat
    score = slip_score(odds, touch)
    del odds
    ground = on_ground(touch, vz[:, j], f[:, 2], weight, smear, band_z, speed_sd, force_sd, detect.creep_z)
    return score, touch, ground


def contact_velocities(
    sig: Signals, acc_w: list[F64], bias: F64, contact: Bool, motion: MotionParams | None = None,
    relative: list[Relative] | None = None, rows_here: bool = True,
) -> Velocities:  # fmt: skip
    """The feet's contact-point velocities, their vertical part, their uncertainty and the largest
    leg-odometry noise (`_velocities`), from acc_w (N, 3): the one item of a list the caller hands
    over, taken out, its horizontal part less the standing lock's bias (2,), overwritten and let go.
    relative: `relative_motion`'s result when the caller made it already (handed over, its items
    taken out segment by segment); None: made here, a segment at a time. rows_here: as `_velocities`."""
    acc = acc_w.pop()  # handed over: overwritten, then freed (see fuse)
    acc[:, :2] -= bias
    handed_over = [acc]  # and on to _velocities, which lets it go after the last smoother
    del acc
    return _velocities(sig, handed_over, contact, sig.period_s, motion, relative, rows_here)


Relative = tuple[F64, Bool | None]  # a segment's u (n, 2, 3) and its rows whose velocity is known (None: all)


def relative_motion(sig: Signals, motion: MotionParams | None = None) -> list[Relative]:
    """Per segment, the feet's contact-point velocities relative to the IMU (`_segment_relative`). They
    need neither the world acceleration nor the contact states: the pipeline makes them first, beside
    the stages that make those (every segment's at once: only on a grid it keeps short, BESIDE_ROWS)."""
    p = motion or MotionParams()
    return [_segment_relative(sig, a, b, p) for a, b in sig.segment_ranges()]


def _segment_relative(sig: Signals, a: int, b: int, p: MotionParams) -> Relative:
    """Rows a:b's u (n, 2, 3), each foot's contact-point velocity relative to the IMU in the world
    frame (motion.relative_velocities; the feet from the point the base's acceleration is of,
    `segment_lever`), and (n, 2) the rows whose velocity is known (`_holes_filled`; None: every row)."""
    assert sig.imu_quat is not None
    assert sig.left_in_imu is not None
    assert sig.right_in_imu is not None
    quat = normalized(sig.imu_quat[a:b])
    gyro = None if sig.imu_gyro is None else sig.imu_gyro[a:b]
    lever = segment_lever(sig, a, b)
    shift = np.zeros(3) if lever is None else lever  # the feet from the point acc_w is of
    feet = [
        (r[a:b], None if rr is None else rr[a:b])
        for r, rr in ((sig.left_in_imu, sig.left_rate_in_imu), (sig.right_in_imu, sig.right_rate_in_imu))
    ]
    feet, seen = _holes_filled(feet, p.rate_rows)
    return relative_velocities(quat, gyro, feet, sig.period_s, p.rate_rows, shift), seen


def _paper_where_unseen(odds: F64, mag: F64, detect: DetectParams) -> None:
    """odds (N,) <- the VSFS evidence alone, as a log without kinematics has it, on the rows whose
    contact point is not known (NaN speed: a hole in the TF, align/kinematics.find_holes): the
    kinematics neither find a slip nor hold the foot there. Its events still need the contact point
    to travel (`_is_slip`): a slide the kinematics could not see is not reported from the force alone
    (the paper's events, beside the fused ones, are where a user finds those)."""
    unseen = np.isnan(odds)
    if unseen.any():
        odds[unseen] = vsfs_odds(mag[unseen], detect.slip_threshold, detect.release(), bounded=False)


def _touching(
    light: Bool, contact: Bool, bounce: int, near: int = 0, flat: Bool | None = None,
    level: Callable[[int, int], bool] | None = None,
) -> Bool:  # fmt: skip
    """Rows of the runs of `light` load that reach a contact run: the touch-down and lift-off around a stance.
    Runs fewer than `bounce` rows apart are one (a toe that drags as the foot lifts off bounces off the ground
    for a row or two: the contact trigger's own debounce). A light run that reaches no contact run touches on
    its rows where the contact point is vertically still (`flat` (N,): core/extent.vertically_still) when it
    is fewer than `near` rows from that touch, or from such a row, either way (`_retouches`), and back at that
    touch's height across the gap (`level(a, b)`: the gap of rows [a, b); core/extent.level_across; None: not
    asked): a toe that touches the ground again just after the foot left it, or just before it lands. A foot
    that reads light and still in the air and then comes down onto the ground is not touching before it (the
    leg slowing the swing foot to land: the sensor reads its inertia while the sole is still above the floor).
    Elsewhere such a run is the swing foot's own inertia on the sensor (the leg jerking the foot while its
    contact point rises or falls, or a foot flying far from its stance), not ground."""
    touching = light | contact
    starts, stops = runs(touching)
    short = starts[1:] - stops[:-1] < bounce
    for a, b in zip(stops[:-1][short].tolist(), starts[1:][short].tolist(), strict=True):
        touching[a:b] = True
    out = np.array(contact, dtype=bool)
    starts, stops = runs(touching)
    reach = _counts(contact, starts, stops) > 0  # the runs with a contact row, found at once
    for a, b in zip(starts[reach].tolist(), stops[reach].tolist(), strict=True):
        out[a:b] = True
    if near > 0 and flat is not None:
        out |= _retouches(light & flat & ~out, out, near, level)
    return out


def _retouches(rows: Bool, touch: Bool, near: int, level: Callable[[int, int], bool] | None = None) -> Bool:
    """The runs of `rows` (N,) chained to a run of `touch` (N,) through gaps of fewer than `near` rows
    across which `level(a, b)` holds (rows [a, b); None: every gap), forwards from a touch run's end and
    backwards from its start (a run so kept carries the chain on)."""
    across = level or (lambda a, b: True)
    out = np.zeros(len(rows), dtype=bool)
    c0, c1 = runs(rows)
    t0, t1 = runs(touch)
    if not len(c0) or not len(t0):
        return out
    keep = np.zeros(len(c0), dtype=bool)
    k = np.searchsorted(t1, c0, side="right") - 1  # the touch run that ends last before each run
    anchor = -near  # the end of the chain so far
    for i, (a, b) in enumerate(zip(c0.tolist(), c1.tolist(), strict=True)):
        anchor = max(anchor, int(t1[k[i]]) if k[i] >= 0 else -near)
        if a - anchor < near and across(max(anchor, 0), a):
            keep[i], anchor = True, b
    k = np.searchsorted(t0, c1, side="left")  # the touch run that starts first after each run
    anchor = len(rows) + near
    for i in range(len(c0) - 1, -1, -1):
        a, b = int(c0[i]), int(c1[i])
        anchor = min(anchor, int(t0[k[i]]) if k[i] < len(t0) else len(rows) + near)
        if anchor - b < near and across(b, min(anchor, len(rows))):
            keep[i], anchor = True, a
    for a, b in zip(c0[keep].tolist(), c1[keep].tolist(), strict=True):
        out[a:b] = True
    return out


def _velocities(
    sig: Signals, acc_w: list[F64], contact: Bool, T: float, motion: MotionParams | None,
    relative: list[Relative] | None = None, rows_here: bool = True,
) -> Velocities:  # fmt: skip
    """Horizontal contact-point velocities (N, 2, 2) and their vertical part (N, 2), segment by
    segment, from `acc_w`: the one item of a list the caller hands over, the base's world acceleration
    (N, 3) (the pipeline moved it there: the feet are then taken from the base's origin,
    `segment_lever`), overwritten by the smoother's integral and let go once the last segment's
    smoother has integrated it (86 MB on an hour's grid that the contact points' velocities and
    `row_noise` do not hold beside them); their uncertainty (N,), the
    standard deviation per axis of v_b + u (the smoother's posterior of v_b; for u the measured
    leg-odometry noise of a knot and the rows' noise beyond it, `row_noise`; both feet alike); and the
    largest measured leg-odometry noise (m/s). relative: each segment's `_segment_relative`, made
    already (handed over: each taken out for its segment); None: made here, one segment's at a time.
    rows_here False: the sd is left a variance without the rows' noise, for `with_row_noise`."""
    p = motion or MotionParams()
    # written segment by segment after its smoother: untouched until then, their pages are not yet
    # resident while it runs (an hour's 0.14 GB off the core's peak); rows in no segment are NaN
    vel = np.empty((len(sig), 2, 2))
    vz = np.empty((len(sig), 2))
    sd = np.empty(len(sig))
    for gap in _outside(sig.segment_ranges(), len(sig)):
        vel[gap], vz[gap], sd[gap] = np.nan, np.nan, np.nan
    noise = 0.0
    acc_all: F64 | None = acc_w.pop()
    segments = sig.segment_ranges()
    for k, (a, b) in enumerate(segments):  # segment by segment: the (N, 2, 3) temporaries only of one
        assert acc_all is not None  # let go only after the last segment
        acc = acc_all[a:b]
        u, seen = _segment_relative(sig, a, b, p) if relative is None else relative.pop(0)
        odometry = _odometry(contact[a:b], seen)  # no leg odometry from a hole
        m = estimate_motion(acc, u, odometry, T, p, overwrite=True)  # acc: fuse's own, handed over
        del acc
        if k == len(segments) - 1:
            acc_all = None  # the last segment's smoother has integrated it: let it go
        np.add(m.base_vel[:, None, :2], u[:, :, :2], out=vel[a:b])  # the contact points', horizontal
        np.add(m.base_vel[:, None, 2], u[:, :, 2], out=vz[a:b])  # and vertical (core/extent.py)
        if seen is not None:  # no contact point, no velocity of it
            vel[a:b][~seen], vz[a:b][~seen] = np.nan, np.nan
        base_sd = np.full(b - a, m.odometry_noise) if m.vel_sd is None else m.vel_sd
        odometry_noise = m.odometry_noise
        del m  # its base velocity is in vel now: not held through row_noise (86 MB on an hour)
        sd[a:b] = base_sd**2 + odometry_noise**2  # a variance until the rows' noise is in
        del base_sd
        if rows_here:
            _with_row_noise(sd[a:b], row_noise(u, odometry, p.knot_rows))
        noise = max(noise, odometry_noise)
        del u
    return vel, vz, sd, noise


def segment_row_noise(
    sig: Signals, relative: list[Relative], contact: Bool, motion: MotionParams | None = None
) -> list[float]:
    """Per segment, motion.row_noise of its relative velocities (`relative_motion`'s result, read, not
    taken) on its rows of leg odometry: what `_velocities(rows_here=False)` leaves out of the sd, made
    beside its smoother (it needs none of the smoother's results)."""
    p = motion or MotionParams()
    return [
        row_noise(u, _odometry(contact[a:b], seen), p.knot_rows)
        for (a, b), (u, seen) in zip(sig.segment_ranges(), relative, strict=True)
    ]


def with_row_noise(sig: Signals, made: Velocities, rows: list[float]) -> Velocities:
    """`_velocities(rows_here=False)`'s result with each segment's rows' noise (`segment_row_noise`) in
    its sd, in place: the values `_velocities` gives with rows_here."""
    for (a, b), r in zip(sig.segment_ranges(), rows, strict=True):
        _with_row_noise(made[2][a:b], r)
    return made


def _with_row_noise(var: F64, rows: float) -> None:
    """var (n,) <- sqrt(var + rows²): a row's sd from the smoother's and the odometry's variance and the
    rows' noise, in `np.sqrt(base_sd**2 + odometry_noise**2 + rows**2)`'s order (the same bits)."""
    var += rows**2
    np.sqrt(var, out=var)


def _odometry(contact: Bool, seen: Bool | None) -> Bool:
    """A segment's rows (n, 2) of leg odometry: in contact, and not by a hole in the TF (`seen`)."""
    return contact if seen is None else contact & seen


def _holes_filled(
    feet: list[tuple[F64, F64 | None]], h: int
) -> tuple[list[tuple[F64, F64 | None]], Bool | None]:
    """The feet's (r, ṙ) with the rows that have no contact point (NaN: a hole in the TF,
    align/kinematics.find_holes) zero, for the running means of `relative_velocities` (a NaN would
    reach every later row), and per foot (N, 2) the rows whose velocity is known: not within the
    means' ±h rows of such a row. None (and the feet as given) where every row is known."""
    if all(all_finite(r) and (rr is None or all_finite(rr)) for r, rr in feet):
        return feet, None  # the usual log: no hole, and no (N, 3) scan row by row for one
    unseen: list[Bool] = [np.asarray(~np.isfinite(r).all(axis=1)) for r, _ in feet]
    for u, (_, rr) in zip(unseen, feet, strict=True):
        if rr is not None:
            u |= ~np.isfinite(rr).all(axis=1)
    if not any(u.any() for u in unseen):
        return feet, None
    filled = [
        (np.where(u[:, None], 0.0, r), None if rr is None else np.where(u[:, None], 0.0, rr))
        for u, (r, rr) in zip(unseen, feet, strict=True)
    ]
    seen = np.column_stack([~_widened(u, h) for u in unseen])
    return filled, seen


def _widened(rows: Bool, h: int) -> Bool:
    """rows (N,) and the h rows either side of each."""
    c = np.concatenate(([0], np.cumsum(rows)))
    idx = np.arange(len(rows))
    out: Bool = (c[np.minimum(idx + h + 1, len(rows))] - c[np.maximum(idx - h, 0)]) > 0
    return out


def _outside(segments: tuple[tuple[int, int], ...], n: int) -> list[slice]:
    """The rows of 0..n in none of the (sorted, disjoint) segments, as slices."""
    out, at = [], 0
    for a, b in segments:
        if a > at:
            out.append(slice(at, a))
        at = max(at, b)
    return [*out, slice(at, n)] if at < n else out


def _against_motion(force_h: F64, vel_h: F64) -> Bool:
    """(N,): rows where the horizontal force on the robot (N, 2) opposes the contact point's horizontal
    velocity (N, 2) as Coulomb friction opposes a slide: cos(F_t, −v) >= CREEP_COS."""
    ft = np.hypot(force_h[:, 0], force_h[:, 1])
    sp = np.hypot(vel_h[:, 0], vel_h[:, 1])
    dot = -(force_h[:, 0] * vel_h[:, 0] + force_h[:, 1] * vel_h[:, 1])
    with np.errstate(invalid="ignore"):
        out: Bool = (ft > 0) & (sp > 0) & (dot >= CREEP_COS * ft * sp)
    return out


def _score_events(
    sig: Signals,
    score: F64,
    contact: Bool,
    mags: list[F64],
    motion: tuple[F64, F64, F64],
    at_limit: list[F64],
    detect: DetectParams,
    kinematic_floor: tuple[tuple[F64, F64], float],
    legs: tuple[int, ...] = (0, 1),
) -> tuple[list[SlipEvent], Bool]:
    """Events where the score reaches LEVELS.on, in contact (`contact`: the touch mask), extended both
    ways while it stays above LEVELS.off and then while the contact point's speed stays out of its
    noise band (z ≥ detect.slip_z_release: offline, a slide starts where the foot first moved, not
    where the evidence became sure); runs are one slip unless the foot was seen holding between them
    (`_join`: the label's own JOIN_GAP_S of rows still, a bounce off the ground saying nothing) or
    stayed at its friction limit there (`_held_at_limit`), and two slips of one stance are one unless
    the foot was seen still and off that limit between them (`_join_slides`); kept if they last
    min_slip_duration and the contact point travels min_slip_distance beyond its noise band
    (`_travel_out_of_noise`: a few mm/s of noise over tens of ms are no distance a slip needs). Peak:
    max |F_slip| in the event.
    A run whose net displacement is within the kinematics' reach (an encoder's play can fake it) counts
    only if the friction opposed its motion on OPPOSED_SHARE of the rows the score found (a foot that
    slides is braked by friction; a backlash's apparent motion is not); a run that travels too little
    beyond the speed's noise counts when it was braked so and its net displacement reaches
    min_slip_distance (`_is_slide`: a creep at a few deviations of a coarse estimate). motion: the
    contact points' velocity (N, 2, 2), speed (N, 2), and z (N, 2), the speed over its standard
    deviation; at_limit: per leg (N,) the 20-row mean traction over loaded rows (NaN elsewhere);
    kinematic_floor: the world forces on the feet (N, 3) and the kinematics' reach (m; NaN: not measured).
    legs: the feet (0: left, 1: right) whose events are made (slipping's other columns stay False)."""
    vel, speed, z = motion
    forces, reach = kinematic_floor
    events: list[SlipEvent] = []
    slipping = np.zeros(score.shape, dtype=bool)
    min_ns = round(detect.min_slip_duration * 1e9)
    gap = round(JOIN_GAP_S / sig.period_s)
    for a, b in sig.segment_ranges():
        stamps = sig.stamp_ns[a:b]
        for j in legs:
            leg = LEGS[j]
            s, off = score[a:b, j], ~contact[a:b, j]
            # the score's trigger both ways (schmitt's set and reset rows made once, latched each way)
            set_, decided = (s >= LEVELS.on) & ~off, (s < LEVELS.off) | off
            decided |= set_
            fwd = hold_last(decided, set_, initial=False)
            bwd = hold_last(decided[::-1], set_[::-1], initial=False)[::-1]
            core = fwd | bwd
            on = _grow(core, ~off & (z[a:b, j] >= detect.slip_z_release))
            still = ~off & (z[a:b, j] < detect.slip_z_release)
            travel = _travel_out_of_noise(speed[a:b, j], z[a:b, j], ~off)
            is_slip = partial(_is_slip, stamps, travel * sig.period_s, min_ns, detect.min_slip_distance)
            on = _join(on, gap, contact[a:b, j], still, at_limit[j][a:b], detect.join_share)
            on = _join_slides(on, gap, contact[a:b, j], still, at_limit[j][a:b], detect.join_share, is_slip)
            starts, stops = runs(on)
            for r0, r1 in zip(starts.tolist(), stops.tolist(), strict=True):
                if stamps[r1 - 1] - stamps[r0] < min_ns:
                    continue
                rows = slice(a + r0, a + r1)
                net = float(np.hypot(*_nansum_rows(vel[rows, j]))) * sig.period_s
                found = core[r0:r1]
                braked = partial(_braked, forces[j][rows, :2], vel[rows, j], found)
                loaded = np.isfinite(at_limit[j][rows])  # at LOADED_SHARE of m·g: its force is friction
                creeps = partial(_braked, forces[j][rows, :2], vel[rows, j], found, loaded)
                if not _is_slide(is_slip(r0, r1), net, reach, detect.min_slip_distance, braked, creeps):
                    continue
                slipping[a + r0 : a + r1, j] = True
                events.append(
                    SlipEvent(
                        leg, int(stamps[r0]), int(stamps[r1 - 1]), float(mags[j][a + r0 : a + r1].max())
                    )
                )
    return events, slipping


def _nansum_rows(v: F64) -> F64:
    """np.nansum(v, axis=0) of rows (L, k), the same bits: their plain sum where none is NaN (nansum
    sums a copy with the NaN zeroed, along the same axis in the same order), nansum's only where a sum
    is NaN. Called once per run (~1000 on a 5-minute log): nansum's copy and mask are most of its cost."""
    out: F64 = v.sum(axis=0)
    return np.nansum(v, axis=0) if np.isnan(out).any() else out


def _is_slip(stamps: np.ndarray, travel_m: F64, min_ns: int, min_distance: float, r0: int, r1: int) -> bool:
    """Whether rows r0:r1 last min_ns (stamps (N,) ns) and travel min_distance (travel_m (N,): m a row)."""
    return bool(stamps[r1 - 1] - stamps[r0] >= min_ns and float(travel_m[r0:r1].sum()) >= min_distance)


def _braked(force_h: F64, vel_h: F64, found: Bool, loaded: Bool | None = None) -> bool:
    """Did friction brake a run: the horizontal force on the robot (N, 2) against the contact point's
    velocity (N, 2) (`_against_motion`) on OPPOSED_SHARE of the rows the score found (`found` (N,))?
    With `loaded` (N,): only rows where the foot was loaded count as braked (a light foot's force is
    mostly its own inertia below the sensor: score.py's CREEP_LOAD)."""
    if not found.any():
        return False
    against = _against_motion(force_h[found], vel_h[found])
    if loaded is not None:
        against &= loaded[found]
    return float(against.mean()) >= OPPOSED_SHARE


def _is_slide(
    travelled: bool,
    net_m: float,
    reach_m: float,
    min_distance: float,
    braked: Callable[[], bool],
    creeps: Callable[[], bool],
) -> bool:
    """Whether a run that lasts a slip (min_slip_duration) is a slide. `travelled`: it travels
    min_distance beyond the speed's noise (`_is_slip`); net_m: its net displacement; reach_m: how far
    the kinematics can fake one (core/noise.py; NaN: not measured); braked(): friction opposed its
    motion (`_braked`); creeps(): it did so while loaded (a creep at its friction limit); both asked
    only when they decide.
    - Travelled beyond the reach: a slide.
    - Within the reach (an encoder's play can fake it): only when braked, as Coulomb friction brakes a
      real slide and no backlash.
    - Not travelled: a slide when braked while loaded (`creeps`) and its net displacement reaches
      min_distance. A creep at a few standard deviations of a coarse estimate loses most of its travel
      to the noise's mean speed (at z = 3, 58 % is kept), yet it keeps one direction: white noise adds
      up to next to no net displacement (the held feet's apparent travel without a load reversal:
      0.2-0.7 mm on 14-bit encoders), and the one fake of a net displacement, an encoder's play taken
      up, is not braked. Loaded: a light foot's force is mostly its own inertia below the sensor (a
      toe that drags as it lifts off, a heel that bounces at touch-down)."""
    if travelled:
        return not net_m < reach_m or braked()
    return net_m >= min_distance and creeps()


def _travel_out_of_noise(speed: F64, z: F64, touch: Bool) -> F64:
    """Per row (N,), m/s: the contact point's speed (N,) beyond the mean speed its noise alone gives
    (a still foot's speed is Rayleigh: NOISE_SPEED of its standard deviation per axis; z (N,): the
    speed over that deviation), where the foot touches the ground (`touch`), else 0. Summed over an
    event it is the distance the foot travelled beyond what the estimate's noise makes: a slide at
    many deviations loses little, a still foot's noise adds up to little, and the rows counted are
    every row of the event, not only those the score's hysteresis kept (a nudge of the score near its
    release level then changes no decision)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        beyond = speed * (1.0 - NOISE_SPEED / z)  # the speed less NOISE_SPEED deviations
    out: F64 = np.where(touch & (beyond > 0), beyond, 0.0)
    return out


def _grow(on: Bool, band: Bool) -> Bool:
    """`on` (N,) grown over the runs of `band` (N,) that touch it: each run of on | band with an on row."""
    starts, stops = runs(on | band)
    count = np.concatenate([[0], np.cumsum(on)])
    keep = count[stops] > count[starts]
    edges = np.zeros(len(on) + 1, dtype=np.int64)  # +1 where a kept run starts, -1 where it stops
    edges[starts[keep]] += 1
    edges[stops[keep]] -= 1
    out: Bool = np.cumsum(edges[:-1]) > 0
    return out


def _join(on: Bool, gap: int, contact: Bool, still: Bool, at_limit: F64, share: float) -> Bool:
    """`on` (N,) with the rows between two of its runs set when the foot was not seen holding between
    them: fewer than `gap` rows in contact with its speed inside the noise band (`still`), and fewer
    than STANCE_GAP_S off the ground (touch-down chatter: a bouncing foot says nothing); or when it
    stayed at its friction limit between them (`_held_at_limit`). Runs fewer than `gap` rows apart
    always are one slip, as in the label."""
    out = on.copy()
    starts, stops = runs(on)
    bounce = round(STANCE_GAP_S / JOIN_GAP_S * gap)
    if len(starts) < 2:
        return out
    g0s, g1s = stops[:-1], starts[1:]  # the gaps between runs
    # the still and the off-the-ground rows of every gap at once, from running counts (a sum per gap
    # was most of this function's time: ~800 gaps on a 5-minute log)
    n_still = _counts(still, g0s, g1s)
    n_off = _counts(~contact, g0s, g1s)
    joined = (g1s - g0s < gap) | ((n_still < gap) & (n_off < bounce))
    # `_held_at_limit` asks for contact on every row between: the gaps off the ground for a row (their
    # n_off, counted already) are not held, and need not be asked
    asked = ~joined & (n_off == 0)
    for k in np.flatnonzero(joined | asked).tolist():
        g0, g1 = int(g0s[k]), int(g1s[k])
        if joined[k] or _held_at_limit(at_limit, contact, (starts[k], g0), (g1, stops[k + 1]), share):
            out[g0:g1] = True
    return out


def _counts(mask: Bool, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The True rows of mask[lo[k]:hi[k]] for each k. The running count in int32 where it fits (an hour's
    grid: 14 MB beside the detector's peak, not 29)."""
    kind = np.int32 if len(mask) < 2**31 else np.int64
    seen = np.zeros(len(mask) + 1, dtype=kind)
    np.cumsum(mask, dtype=kind, out=seen[1:])
    out: np.ndarray = seen[hi] - seen[lo]
    return out


def _held_at_limit(
    at_limit: F64, contact: Bool, first: tuple[int, int], second: tuple[int, int], share: float
) -> bool:
    """Did the foot stay at its friction limit between two slips (row ranges) of one stance: in contact
    and loaded on every row between them, with its traction (a 20-row mean) at least `share` of the
    kinetic level the two slips held (the median of their traction)? Coulomb friction holds a foot at
    its kinetic level only while it slides, so that is one slide the speed estimate lost in between."""
    between = slice(first[1], second[0])
    u = at_limit[between]
    if not (contact[between].all() and np.isfinite(u).all()):
        return False
    slid = np.concatenate([at_limit[first[0] : first[1]], at_limit[second[0] : second[1]]])
    slid = slid[np.isfinite(slid)]
    return bool(len(slid)) and float(u.min()) >= share * float(np.median(slid))


def _join_slides(
    on: Bool,
    gap: int,
    contact: Bool,
    still: Bool,
    at_limit: F64,
    share: float,
    is_slip: Callable[[int, int], bool],
) -> Bool:
    """`on` (N,) with two of its runs that are slips on their own (`is_slip`: the row range lasts and
    travels enough) in one stance (in contact, `contact`, on every row between) made one unless the
    foot was seen holding between them: for `gap` rows with its speed inside the noise band (`still`)
    and its traction off its friction limit (`_off_the_limit`). Coulomb friction holds a sliding foot
    at its kinetic level, so a foot the speed estimate sees still but at that level is a slide the
    estimate lost, not a hold (`_held_at_limit` asks that of every row between; a speed estimate
    biased low for a while, both feet sliding, fails it by a few rows). Pieces too small to be slips
    are never joined by it: a still foot's noise is not made a slide by its traction."""
    out = on.copy()
    starts, stops = runs(on)
    for k in range(len(starts) - 1):
        first, second = (int(starts[k]), int(stops[k])), (int(starts[k + 1]), int(stops[k + 1]))
        g0, g1 = first[1], second[0]
        if not (contact[g0:g1].all() and is_slip(*first) and is_slip(*second)):
            continue
        if int((still[g0:g1] & _off_the_limit(at_limit, first, second, share)).sum()) < gap:
            out[g0:g1] = True
    return out


def _off_the_limit(at_limit: F64, first: tuple[int, int], second: tuple[int, int], share: float) -> Bool:
    """The rows between two slips (row ranges) whose traction (a 20-row mean over loaded rows, NaN
    elsewhere) is below `share` of the kinetic level the two slips held (the median of their traction):
    a foot there is not held at its limit by a slide. Every row when the slips' level is not known."""
    between = at_limit[first[1] : second[0]]
    slid = np.concatenate([at_limit[first[0] : first[1]], at_limit[second[0] : second[1]]])
    slid = slid[np.isfinite(slid)]
    if not len(slid):
        return np.ones(len(between), dtype=bool)
    with np.errstate(invalid="ignore"):
        out: Bool = ~(between >= share * float(np.median(slid)))
    return out


def _describe(
    ev: SlipEvent,
    sig: Signals,
    vel: F64,
    speed: F64 | None,
    phase: np.ndarray,
    heading: F64,
    ground: Bool | None = None,
) -> SlipEvent:
    """The event with its support phase, and with kinematics its distance, peak speed and direction,
    over the rows where the foot is on the ground (`ground` (N, 2), core/extent.py; None: every row):
    an event joined over a foot's short flight does not count the flight's speed as the slide's."""
    a = int(np.searchsorted(sig.stamp_ns, ev.start_ns))
    b = int(np.searchsorted(sig.stamp_ns, ev.end_ns)) + 1
    out = replace(ev, phase=PHASE_NAMES[int(phase[a])])
    if speed is None:
        return out
    j = LEGS.index(ev.leg)
    s = speed[a:b, j]
    if ground is not None and ground[a:b, j].any():
        s = np.where(ground[a:b, j], s, 0.0)
    k = a + int(np.argmax(s))
    v = vel[k, j]
    c, sn = np.cos(heading[k]), np.sin(heading[k])
    direction = float(np.degrees(np.arctan2(-sn * v[0] + c * v[1], c * v[0] + sn * v[1])))
    T = sig.period_s
    return replace(out, distance_m=float(s.sum() * T), peak_speed_mps=float(s.max()), direction_deg=direction)
