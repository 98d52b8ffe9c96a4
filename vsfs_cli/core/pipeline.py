"""The core's one entry point: Signals on the grid in, Analysis out.

frames → contact → bias lock → the IMU's acceleration moved to the base (core/lever.py) → Kalman
filter → observer → forces → events, each segment on its own (the filter, the latches and the moving
averages restart after every gap).
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from typing import Literal

import numpy as np

from vsfs_cli.core import frames
from vsfs_cli.core.bias import standing_bias
from vsfs_cli.core.contact import contact_states, single_support_starts, support_phase
from vsfs_cli.core.events import slip_events
from vsfs_cli.core.forces import alpha, applied_forces, recorded_c_ymax, shares_alpha, shares_fz, slip_force
from vsfs_cli.core.fused import (
    Relative,
    Velocities,
    choose_detector,
    contact_velocities,
    force_terms,
    fuse,
    relative_motion,
    segment_row_noise,
    with_row_noise,
)
from vsfs_cli.core.kalman import filter_fast
from vsfs_cli.core.lever import to_base
from vsfs_cli.core.observer import observe
from vsfs_cli.errors import InputError
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams
from vsfs_cli.model.signals import F64, Analysis, Estimate, Signals, SlipEvent

# The velocities beside the filter hold both stages' temporaries at once: 65 bytes a row more at the
# core's peak (0.23 GB on the 1-hour robot log, measured, past its 2.5 GB bound). A grid longer than
# this (35 min at 1 kHz) runs them one after the other: there memory is the limit, not the 3-5 %.
BESIDE_ROWS = 2**21


def analyze_signals(sig: Signals, robot: RobotParams, filt: FilterParams, detect: DetectParams) -> Analysis:
    """Run the VSFS on aligned signals. Returns one Estimate row per Signals row, the slip events, the
    bias removed, the c_ymax used (the given one, or the latest recorded) and the core's warnings
    (Signals.warnings are not repeated)."""
    _check(sig, robot, filt, detect)
    with ThreadPoolExecutor(max_workers=1) as pool:
        return _analyze(sig, robot, filt, detect, pool)


def _analyze(
    sig: Signals, robot: RobotParams, filt: FilterParams, detect: DetectParams, pool: ThreadPoolExecutor
) -> Analysis:
    """analyze_signals with `pool`'s one thread beside this one. On a grid up to BESIDE_ROWS the fused
    detector's contact-point velocities relative to the IMU (fused.relative_motion: they need neither
    the world acceleration nor the contact states) start on it at once, beside the world acceleration,
    the contact states and the bias lock here; the smoother follows them there (`_estimate`)."""
    n, T, segs = len(sig), sig.period_s, sig.segment_ranges()
    beside = choose_detector(detect, sig) == "fused" and sig.has_kinematics and n <= BESIDE_ROWS
    relative = pool.submit(relative_motion, sig) if beside else None
    warnings: list[str] = []

    acc_w, w = frames.world_acceleration(sig.imu_acc, sig.imu_quat)
    warnings += w
    contact = np.zeros((n, 2), dtype=bool)
    on, off = detect.contact_levels(robot.mass)
    for a, b in segs:
        contact[a:b] = contact_states(
            sig.left_force[a:b, 2], sig.right_force[a:b, 2], on, off, round(detect.contact_debounce / T)
        )

    bias = np.zeros(2)
    if filt.bias_lock:  # the log's start; a bias is the sensor's, so it holds for every segment
        a, b = segs[0]
        lock = standing_bias(acc_w[a:b, :2], contact[a:b], T)
        bias = lock.bias
        if not lock.locked:
            warnings.append(lock.reason)
    # then the IMU's point to the base's, once, for the filter and fuse alike: an IMU off the base reads
    # the lever arm's α × r + ω × (ω × r) on a rotating trunk, which is no CoM acceleration. Not before
    # the lock: standing still that term is nought, but its α (the gyro's central differences) carries
    # the gyro's noise times 1/T (0.002 rad/s, 17 cm: ~0.2 m/s²), past the lock's stillness test
    to_base(acc_w, sig)
    handed_over = [acc_w]  # taken out by contact_velocities, or by fuse: none of it is held here
    del acc_w
    return _estimate(sig, robot, filt, detect, handed_over, bias, contact, warnings, pool, relative)


def _estimate(
    sig: Signals, robot: RobotParams, filt: FilterParams, detect: DetectParams, acc_w: list[F64],
    bias: F64, contact: np.ndarray, warnings: list[str], pool: ThreadPoolExecutor,
    relative: Future[list[Relative]] | None,
) -> Analysis:  # fmt: skip
    """analyze_signals from the base's world acceleration on (acc_w: its one item, handed over). The
    fused detector's contact-point velocities (its smoother, fused-only and the costliest of its
    stages) run on `pool`'s thread, after the relative velocities `relative` it is making there, while
    the paper's filter, observer and events run here, then the rows' noise of the relative velocities
    and fuse's force-only terms (fused.force_terms): numpy's and LAPACK's loops let go of the GIL, so
    the two share the machine's cores. fuse is then handed the pool (the right foot's evidence, events
    and steps there beside the left's). None: past BESIDE_ROWS (memory: two stages' temporaries at
    once) the velocities are made in fuse, after the filter, and its feet one after the other."""
    n, T, segs = len(sig), sig.period_s, sig.segment_ranges()
    horizontal = acc_w[0][:, :2]  # the filter's input (less the bias, segment by segment)
    velocities: Future[Velocities] | None = None
    if relative is not None:
        horizontal = horizontal.copy()  # the velocities overwrite acc_w
        velocities = pool.submit(_velocities_after, relative, sig, acc_w, bias, contact)
    # the heading and the support phase after that: the smoother needs neither
    yaw = np.zeros(n)
    for a, b in segs:
        yaw[a:b] = frames.heading_yaw(None if sig.imu_quat is None else sig.imu_quat[a:b], b - a)
    phase = support_phase(contact)
    # Each grid-sized array is 29 MB an axis on an hour's log: the loops below keep only one
    # segment's temporaries alive, and arrays are freed once used (the peak memory is the core's).
    com, vel, acc, offset, ext_force = (np.zeros((n, 2)) for _ in range(5))  # zeros: rows in no segment
    c_lat = np.zeros(n)
    window = max(1, round(filt.walking_line_window / T))
    for a, b in segs:
        for ax in range(2):
            acc_h = horizontal[a:b, ax] - bias[ax]
            s = filter_fast(sig.zmp[a:b, ax], acc_h, T, robot.com_height, filt.q, filt.r)
            o = observe(s, robot.com_height, T, filt.tau1, filt.tau2)
            com[a:b, ax], vel[a:b, ax], acc[a:b, ax] = o.com, s.cd, s.cdd
            offset[a:b, ax], ext_force[a:b, ax] = o.com_offset, o.acc_error
            del acc_h, s, o
        c_lat[a:b] = frames.lateral_offset(com[a:b], yaw[a:b], window)
        yaw[a:b] = frames.moving_average(yaw[a:b], window)  # from here on the heading
    del horizontal
    heading = yaw
    ext_force *= robot.mass  # m · the acceleration error

    c_ymax: float | None = robot.c_ymax
    if detect.split == "fz":
        share = shares_fz(contact, sig.left_force[:, 2], sig.right_force[:, 2])
        alpha_col = share[:, 0] - share[:, 1]  # the α for which ½(1 ± α) gives these shares
    else:
        cy, c_ymax, w_cy = _c_ymax(robot, c_lat, phase, segs)
        warnings += w_cy
        alpha_col = alpha(c_lat, cy)
        share = shares_alpha(contact, alpha_col)

    del c_lat
    est_l, est_r = applied_forces(share, robot.mass, acc)
    del share
    slip_l = slip_force(est_l, sig.left_force, contact[:, 0], sig.inertial_left)
    slip_r = slip_force(est_r, sig.right_force, contact[:, 1], sig.inertial_right)

    events: list[SlipEvent] = []
    slipping = np.zeros((n, 2), dtype=bool)
    for a, b in segs:
        legs: tuple[tuple[Literal["left", "right"], F64], ...] = (("left", slip_l), ("right", slip_r))
        for j, (leg, slip) in enumerate(legs):
            ev, mask = slip_events(
                leg,
                slip[a:b],
                contact[a:b, j],
                sig.stamp_ns[a:b],
                detect.slip_threshold,
                detect.release(),
                detect.min_slip_duration,
            )
            events += ev
            slipping[a:b, j] = mask
    events.sort(key=lambda e: (e.start_ns, e.leg))
    terms, made, beside = None, None, None
    if relative is not None and velocities is not None:
        # while the smoother runs beside: fuse's force-only terms and the rows' noise of the relative
        # velocities (made by now), then its result, handed over (fuse lets each array go)
        terms = force_terms(sig, contact, (slip_l, slip_r), robot.mass)
        rows = segment_row_noise(sig, relative.result(), contact)
        del relative  # its arrays are the smoother's now
        made, beside = [with_row_noise(sig, velocities.result(), rows)], pool
    del velocities  # nor may the future hold them
    detection = fuse(sig, acc_w, bias, contact, phase, heading, (slip_l, slip_r), tuple(events), slipping,
                     robot.mass, detect, velocities=made, made=terms, pool=beside)  # fmt: skip

    est = Estimate(
        stamp_ns=sig.stamp_ns,
        com=com,
        com_vel=vel,
        com_acc=acc,
        com_offset=offset,
        ext_force=ext_force,
        zmp=np.asarray(sig.zmp, dtype=float),
        alpha=alpha_col,
        contact=contact,
        phase=phase,
        est_left=est_l,
        est_right=est_r,
        meas_left=np.asarray(sig.left_force[:, :2], dtype=float),
        meas_right=np.asarray(sig.right_force[:, :2], dtype=float),
        slip_left=slip_l,
        slip_right=slip_r,
        slipping=detection.slipping,
        vel_left=detection.vel[:, 0],
        vel_right=detection.vel[:, 1],
        traction=detection.traction,
        score=detection.score,
    )
    return Analysis(
        est,
        detection.events,
        bias,
        c_ymax,
        tuple(warnings),
        detector=detection.detector,
        evidence=detection.evidence,
        steps=detection.steps,
        friction=detection.friction,
        odometry_noise=detection.odometry_noise,
        noise_floors=detection.noise_floors,
    )


def _velocities_after(
    relative: Future[list[Relative]], sig: Signals, acc_w: list[F64], bias: F64, contact: np.ndarray
) -> Velocities:
    """fused.contact_velocities from the relative velocities `relative` makes (submitted before this to
    the pool's one thread, so done by now), their sd without the rows' noise (fused.with_row_noise)."""
    # a list of its own to take them out of: the pipeline reads them too (their rows' noise)
    return contact_velocities(sig, acc_w, bias, contact, relative=list(relative.result()), rows_here=False)


def _c_ymax(
    robot: RobotParams, c_lat: F64, phase: np.ndarray, segs: tuple[tuple[int, int], ...]
) -> tuple[F64 | float, float | None, list[str]]:
    """c_ymax per row for the alpha split, the value to report, and warnings."""
    if robot.c_ymax is not None:
        return robot.c_ymax, robot.c_ymax, []
    starts = np.concatenate([a + single_support_starts(phase[a:b]) for a, b in segs]).astype(np.intp)
    rec = recorded_c_ymax(c_lat, starts)
    if rec is not None:
        return rec, float(rec[-1]), []
    fallback = float(np.max(np.abs(c_lat))) if len(c_lat) else 0.0
    return (
        fallback,
        fallback,
        [f"no single-support start to record c_ymax: using max |ĉ_lat| = {fallback:.4f} m"],
    )


def _check(sig: Signals, robot: RobotParams, filt: FilterParams, detect: DetectParams) -> None:
    """Refuse signals the method cannot handle, with the fix in the message. The parameters are
    trusted: config/rules.py and config/options.py checked them (mass > 0, tau1 > tau2, the contact
    and release levels) before any log was read."""
    n = len(sig)
    if n == 0:
        raise InputError("no samples to analyse: the signals are empty")
    shapes = {"imu_acc": 3, "left_force": 3, "right_force": 3, "zmp": 2}
    arrays = {k: getattr(sig, k) for k in shapes}
    for name, width in (("imu_quat", 4), ("inertial_left", 2), ("inertial_right", 2)):
        if getattr(sig, name) is not None:
            shapes[name] = width
            arrays[name] = getattr(sig, name)
    for name, arr in arrays.items():
        if np.shape(arr) != (n, shapes[name]):
            raise InputError(f"signals.{name} has shape {np.shape(arr)}, expected ({n}, {shapes[name]})")
        if name != "imu_quat" and not np.isfinite(arr).all():
            bad = int(np.count_nonzero(~np.isfinite(arr).all(axis=1)))
            raise InputError(
                f"signals.{name} has {bad} rows with NaN or inf: fill or cut them before analysis"
            )
    for a, b in sig.segment_ranges():
        if not 0 <= a < b <= n:
            raise InputError(f"segment [{a}, {b}) lies outside the {n} rows of the signals")
