# ruff: noqa: RUF002  (the maths is written as maths: sigma, minus)
"""The slip score of each foot in [0, 1]: the evidence a log has, fused as log-odds.

- kinematic: the contact point's world speed s. L_kin = (s − v_on) / v_scale, with v_on the speed
  that makes the score ½ (`slip_speed`) and v_scale = (v_on − v_rel) / 2 so that at the release speed
  v_rel (the slip label's own 2 cm/s) the kinematic odds are e⁻² (score 0.12).
- friction (with kinematics only): Coulomb friction on a sliding foot opposes its sliding, so the
  horizontal force on the robot points against the contact point's velocity. L_fric = w·cos(angle
  between F_t and −v), weighted by how loaded the foot is; a stuck foot's velocity is noise, its cos
  anything. Without kinematics the traction ratio alone cannot tell a slide (it sits at a μ nobody
  knows) from a firm push: no friction evidence then.
- vsfs: the paper's |F_slip| against its threshold F_thr. Alone (forces-only logs) L_vsfs is
  ln(|F_slip| / F_thr) scaled so that the score crosses ½ at F_thr and the release score at the paper's
  release: events from it are the paper's events. Beside kinematics it is bounded to ±W_VSFS: the
  residual stays small while a foot slides in single support (Newton's law holds), so it can nudge the
  decision but never make or veto one.
- creep (with kinematics): a foot at its friction limit. Coulomb friction saturates: a foot that
  creeps holds its traction u = |F_t|/F_n at its kinetic level, the most this stance holds, with the
  force against the motion. Where that is so (loaded, u ≥ `creep_share` of the stance's peak traction,
  cos(F_t, −v) ≥ CREEP_COS), a speed that is significant, z = s / σ_s standard deviations of the
  estimate (the smoother's posterior and the kinematic noise, motion.py), is evidence of a slide even
  below v_on: L_creep = z − z_on. The kinematic term is then max(L_kin, L_creep): a creep at a few
  cm/s counts once its speed stands out of the estimate's own noise, a stuck foot's noise does not
  (its z stays below z_on), and a foot whose friction is not saturated needs v_on as before.
Out of contact the score is 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vsfs_cli.core.friction import PEAK_ROWS
from vsfs_cli.core.runs import runs
from vsfs_cli.model.params import SCORE_OFF, SCORE_ON, SCORE_RELEASE_ODDS
from vsfs_cli.model.signals import F64, Bool

W_FRICTION = 1.0  # largest friction log-odds (e¹: moves v_on by half a v_scale)
W_VSFS = 0.5  # largest VSFS log-odds beside kinematics
RELEASE_ODDS = SCORE_RELEASE_ODDS  # log-odds at the release level (score 0.12)
MIN_SPEED_FOR_DIRECTION = 0.01  # m/s: below it the velocity's direction is noise
CREEP_COS = 0.7  # cos(F_t, −v) of a creep: Coulomb friction opposes the sliding (within ±45°)
CREEP_LOAD = 0.2  # of m·g: a creep's foot carries this much (a light foot's u is its own inertia)


@dataclass(frozen=True)
class Levels:
    """Score levels of the event trigger: on at `on`, off below `off`."""

    on: float
    off: float


def sigmoid(x: F64) -> F64:
    out: F64 = 0.5 * (1.0 + np.tanh(0.5 * x))  # = 1 / (1 + e^−x), without overflow
    return out


def logit(p: float) -> float:
    return float(np.log(p / (1.0 - p)))


LEVELS = Levels(on=SCORE_ON, off=SCORE_OFF)


def kinematic_odds(speed: F64, v_on: float, v_release: float) -> F64:
    """L_kin (N,) from the contact-point speed (N,) m/s."""
    scale = (v_on - v_release) / -RELEASE_ODDS
    out: F64 = (speed - v_on) / scale
    return out


def against_motion(force_h: F64, vel_h: F64) -> tuple[F64, F64]:
    """(|F_t|, −F_t · v) (N,) each from the horizontal force (N, 2) and velocity (N, 2): what
    friction_odds and creep_odds both read, made once when the caller hands them to both."""
    ft = np.hypot(force_h[:, 0], force_h[:, 1])
    dot = -(force_h[:, 0] * vel_h[:, 0] + force_h[:, 1] * vel_h[:, 1])
    return ft, dot


def friction_odds(
    force_h: F64, vel_h: F64, fz: F64, weight: float, terms: tuple[F64, F64] | None = None,
    speed: F64 | None = None,
) -> F64:  # fmt: skip
    """L_fric (N,) from the horizontal force on the robot (N, 2), the contact point's horizontal
    velocity (N, 2) and the vertical force (N,): w·cos(F_t, −v)·min(1, F_z / (½ m g)). Zero where the
    foot barely moves or carries nothing. terms: `against_motion` of the same rows, speed: |v| (N,)
    as np.hypot makes it, if the caller has them (the same values)."""
    ft, dot = against_motion(force_h, vel_h) if terms is None else terms
    sp = np.hypot(vel_h[:, 0], vel_h[:, 1]) if speed is None else speed
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.where((sp > MIN_SPEED_FOR_DIRECTION) & (ft > 0), dot / (ft * sp), 0.0)
    load = np.clip(fz / (0.5 * weight), 0.0, 1.0)
    out: F64 = W_FRICTION * np.nan_to_num(cos) * load
    return out


def vsfs_odds(slip_mag: F64, threshold: float, release: float, bounded: bool) -> F64:
    """L_vsfs (N,) from |F_slip| (N,): 0 at the threshold, RELEASE_ODDS at the release (log scale);
    bounded to ±W_VSFS beside kinematics."""
    if release <= 0 or release >= threshold:  # no log scale: linear, 0 at the threshold
        span = threshold - release if threshold > release else threshold
        odds = (slip_mag - threshold) / span * -RELEASE_ODDS
    else:
        with np.errstate(divide="ignore"):
            odds = (
                np.log(np.maximum(slip_mag, 1e-300) / threshold) / np.log(threshold / release) * -RELEASE_ODDS
            )
    out: F64 = np.clip(odds, -W_VSFS, W_VSFS) if bounded else odds
    return out


def slip_score(odds: F64, in_contact: Bool) -> F64:
    """Score (N,) in [0, 1] from summed log-odds (N,); 0 out of contact."""
    out: F64 = np.where(in_contact, sigmoid(odds), 0.0)
    return out


def creep_odds(
    speed: F64,
    speed_sd: F64,
    force_h: F64,
    vel_h: F64,
    fz: F64,
    peak: F64,
    weight: float,
    z_on: float,
    share: float,
    terms: tuple[F64, F64] | None = None,
) -> F64:
    """L_creep (N,): z − z_on where the foot is at its friction limit, −inf elsewhere. speed, speed_sd
    (N,) m/s (σ per axis of the velocity estimate); force_h (N, 2), vel_h (N, 2), fz (N,), terms as in
    friction_odds; peak (N,): the peak traction of the stance each row is in (`stance_peak`)."""
    ft, dot = against_motion(force_h, vel_h) if terms is None else terms
    with np.errstate(invalid="ignore", divide="ignore"):
        u = ft / fz
        limit = (fz >= CREEP_LOAD * weight) & (u >= share * peak) & (dot >= CREEP_COS * ft * speed)
        z = speed / speed_sd
    out: F64 = np.where(limit & np.isfinite(z), z - z_on, -np.inf)
    return out


def stance_traction(traction: F64, loaded: Bool, rows: int = PEAK_ROWS) -> F64:
    """(N,): the `rows`-row centred moving mean of the traction (N,) where the whole window is loaded,
    NaN elsewhere: the traction without its row-to-row noise and without a load transient at touch-down
    (friction.PEAK_ROWS)."""
    u = np.where(loaded & np.isfinite(traction), traction, np.nan)
    ok = np.isfinite(u)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, u, 0.0))])
    k = np.concatenate([[0], np.cumsum(ok)])
    h = rows // 2
    n = len(u)
    # whole windows only: row i's is rows i − h to i − h + rows, the m rows that have one as shifted
    # slices of the running sums (no index arrays); a window cut short by an end is never whole
    out: F64 = np.full(n, np.nan)
    m = n - rows + 1
    if m > 0:
        with np.errstate(invalid="ignore", divide="ignore"):
            out[h : h + m] = np.where(k[rows:] - k[:m] == rows, (c[rows:] - c[:m]) / rows, np.nan)
    return out


def stance_peak(
    traction: F64, loaded: Bool, contact: Bool, rows: int = PEAK_ROWS, mean: F64 | None = None
) -> F64:
    """(N,): on each row of a contact run, the largest `stance_traction` of the run (NaN without any);
    NaN out of contact. mean: that stance_traction, if the caller has it already. Each run's largest
    by one np.fmax.reduceat (NaN only where the whole run is: nanmax's answer, without a Python loop
    over the log's stances)."""
    if mean is None:
        mean = stance_traction(traction, loaded, rows)
    n = len(mean)
    out: F64 = np.full(n, np.nan)
    starts, stops = runs(contact)
    if not len(starts):
        return out
    edges = np.column_stack([starts, stops]).ravel()
    if edges[-1] == n:  # reduceat's last slot runs to the end by itself
        edges = edges[:-1]
    peaks = np.fmax.reduceat(mean, edges)[::2]
    out[np.asarray(contact, dtype=bool)] = np.repeat(peaks, stops - starts)
    return out
