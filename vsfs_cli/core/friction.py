"""Friction evidence: the traction ratio, one row per stance (the step table), and μ per foot.

The traction ratio u = |F_t| / F_n of a foot in contact. Under Coulomb friction it sits at the kinetic
μ while the foot slides; the largest u a foot holds without slipping bounds its static μ from below.
Only loaded rows count (F_z at least LOADED_SHARE of the weight): at touch-down and lift-off F_n is
small and u is the ratio of two noises.
"""
# ruff: noqa: RUF002  (the maths is written as maths: −, ·, μ)

from __future__ import annotations

from typing import Literal

import numpy as np

from vsfs_cli.core.runs import runs
from vsfs_cli.model.signals import F64, I64, Bool, Friction, Step

LOADED_SHARE = 0.2  # of m·g
PEAK_ROWS = 20  # the peak traction of a stance is that of a 20-row (20 ms) moving mean: the load
# transients at touch-down and lift-off (the foot's own inertia below the sensor) are no friction held
STANCE_GAP_S = 0.05  # contact gaps shorter than this (touch-down chatter) do not end a stance
MIN_SLIDING_ROWS = 20  # a μ_kinetic needs at least 20 ms of sliding


def traction_ratio(force: F64, in_contact: Bool) -> F64:
    """u (N,) from the force on the robot (N, 3); NaN out of contact or where F_z ≤ 0."""
    fz = force[:, 2]
    ok = in_contact & (fz > 0)
    out: F64 = np.full(len(force), np.nan)
    out[ok] = np.hypot(force[ok, 0], force[ok, 1]) / fz[ok]
    return out


def _mean_of(x: F64, h: int) -> F64:
    """Moving mean over h rows ending at each row (NaN kept out: fewer rows count)."""
    ok = np.isfinite(x)
    n = len(x)
    c = np.zeros(n + 1)
    np.cumsum(np.where(ok, x, 0.0), out=c[1:])
    count = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(ok, out=count[1:])
    # c[i] − c[max(i − h, 0)] for the rows i = 1..n, as shifted slices (no index arrays: long logs)
    first = min(h, n)
    c[1 + first :] -= c[1 : n + 1 - first].copy()
    count[1 + first :] -= count[1 : n + 1 - first].copy()
    with np.errstate(invalid="ignore", divide="ignore"):
        out: F64 = c[1:] / count[1:]
    return out


def stance_steps(
    leg: Literal["left", "right"],
    stamp_ns: I64,
    contact: Bool,
    fz: F64,
    traction: F64,
    slip_mag: F64,
    slipping: Bool,
    speed: F64 | None,
    weight: float,
    v_release: float,
    T: float,
    first_step: int = 0,
    v_slide: float | None = None,
) -> list[Step]:
    """One Step per contact run of one leg in one segment (arrays (N,), speed None without kinematics).
    Slip distance and peak speed over the rows in a slip event; μ_kinetic: median u over the loaded rows
    in a slip event where the contact point moves faster than v_slide (default v_release): a foot that
    clearly slides, whose friction is Coulomb's, not a stuck foot's speed noise."""
    v_slide = v_release if v_slide is None else v_slide
    starts, stops = runs(contact)
    keep = np.ones(len(starts), dtype=bool)  # a stance flickering out of contact for < STANCE_GAP_S
    keep[1:] = (starts[1:] - stops[:-1]) * T >= STANCE_GAP_S  # (touch-down chatter) stays one stance
    starts, stops = starts[keep], np.append(stops[np.flatnonzero(keep)[1:] - 1], stops[-1:])
    loaded = fz >= LOADED_SHARE * weight
    held = loaded if speed is None else loaded & (speed <= v_release)  # friction held: the foot is still
    smooth = _mean_of(np.where(held, traction, np.nan), PEAK_ROWS)
    out = []
    for i, (a, b) in enumerate(zip(starts.tolist(), stops.tolist(), strict=True)):
        rows = slice(a, b)
        ld = loaded[rows]
        peak = (
            float(np.nanmax(smooth[rows][ld])) if ld.any() and np.isfinite(smooth[rows][ld]).any() else np.nan
        )
        slipped = bool(slipping[rows].any())
        dist = speed_peak = mu = np.nan
        if speed is not None:
            s = speed[rows]
            sl = slipping[rows]
            dist = float(s[sl].sum() * T) if slipped else 0.0
            speed_peak = float(s[sl].max()) if slipped else 0.0
            sliding = sl & ld & (s > v_slide) & np.isfinite(traction[rows])
            if sliding.sum() >= MIN_SLIDING_ROWS:
                mu = float(np.median(traction[rows][sliding]))
        out.append(
            Step(
                leg,
                first_step + i,
                int(stamp_ns[a]),
                int(stamp_ns[b - 1]),
                float(fz[rows].mean()),
                peak,
                slipped,
                dist,
                speed_peak,
                float(slip_mag[rows].max()),
                mu,
            )
        )
    return out


def foot_friction(traction: F64, loaded: Bool, sliding: Bool, steps: list[Step]) -> Friction:
    """μ of one foot over the whole log. traction, loaded, sliding (N,): sliding = in a slip event and
    moving faster than the release speed (all False without kinematics).
    μ_kinetic: median u over the loaded sliding rows, 1-σ from the spread of u there (1.4826·MAD).
    μ_static_min: the largest peak traction among the stances that did not slip; its 1-σ is the
    traction's own row-to-row noise on loaded rows (std of first differences / √2)."""
    sl = sliding & loaded & np.isfinite(traction)
    n = int(sl.sum())
    mu_k = sd_k = np.nan
    if n >= MIN_SLIDING_ROWS:
        u = traction[sl]
        mu_k = float(np.median(u))
        sd_k = float(1.4826 * np.median(np.abs(u - mu_k)))
    held = [s.peak_traction for s in steps if not s.slipped and np.isfinite(s.peak_traction)]
    mu_s = float(max(held)) if held else np.nan
    ok = loaded & np.isfinite(traction)
    d = np.diff(traction[ok]) if ok.sum() > 2 else np.array([])
    noise = float(np.std(d) / np.sqrt(2.0)) if len(d) else np.nan
    return Friction(mu_k, sd_k, n, mu_s, noise if held else np.nan)
