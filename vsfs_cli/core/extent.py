# ruff: noqa: RUF002, RUF003  (the maths is written as maths: σ)
"""Where a foot is on the ground, for the fused events' extent: the F/T touch mask less the rows where
the kinematics see the foot lifted.

The ankle F/T reads the ground's force plus the foot's own inertia. After a lift-off kick the foot
flies while the sensor still reads that inertia (falling from a good share of the weight to nothing
over the flight), so the touch mask, and an event, last into the flight, where the foot moves fast
and no slip happens. The kinematics see it: the contact point rises. On the ground it does not
(beyond the foot rolling on its sole and the estimate's noise), so

- the vertical band is measured in the log: how fast the contact point moves vertically on the rows
  where a foot is held (core/noise.held_rows: loaded far below its friction limit, it cannot slide,
  and it stands on the ground), all but the fastest BAND_SHARE of them: the foot rolling on its sole
  and the kinematics' noise (the bench's held feet: 3–5 cm/s; a kick's flight: 12–26 cm/s);
- a foot rises where its contact point's vertical velocity is above that band and `k` of the row's
  own velocity σ (`rising`);
- it has left the ground there if its load then falls until the touch run ends, never rising out of
  the F/T noise again (the sensor reading its inertia unload, no ground pushing back): those rows,
  to the touch run's end, are off the ground (`lifted`); a foot whose load rises again before that
  was bouncing on its sole, loaded, and keeps its rows;
- a foot that hits the floor (an impact: several weights for a row or two, shorter than the
  velocity's window) and bounces off it is in the air from the row after the impact when the load
  then only falls to the touch run's end (the sensor ringing down with the foot's inertia) and the
  contact point rose out of the band within the velocity's half-window of it (the rise smeared or
  seen ahead of the impact): the skid before the impact keeps its rows.
Only a kicked foot is cut so: one whose load exceeded the robot's weight (the ground launching it, an
impact of a millisecond) where its contact point rose. A foot its leg lifts off gradually unloads as
the ground's force falls, and the touch mask follows it (a sliding foot lifting its heel rises at a
few cm/s with its sole still on the ground). A foot that slides and lifts a little without rising
fast keeps its rows; one that only lands (its contact point coming down) is never cut.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vsfs_cli.core.runs import runs
from vsfs_cli.model.signals import F64, Bool

BAND_SHARE = 0.001  # of the held rows, the fastest left out of the vertical band (outliers)
MIN_HELD_ROWS = 1000  # held rows at least (a second of stance), to measure the band from


def vertical_band(vz: F64, held: Bool) -> float:
    """The vertical band (m/s): the (1 − BAND_SHARE) quantile of |vz| (N, 2), the contact points'
    vertical velocity, over the held rows (N, 2); NaN with fewer than MIN_HELD_ROWS."""
    v = vz[held & np.isfinite(vz)]
    if len(v) < MIN_HELD_ROWS:
        return float("nan")
    return float(np.quantile(np.abs(v), 1.0 - BAND_SHARE))


def rising(vz: F64, touch: Bool, band: float, row_sd: F64, k: float) -> Bool:
    """(N,): rows in touch where the contact point rises out of its vertical band: vz (N,) above the
    log's band (NaN: not measured, the rule then left out: a foot's rolling is not known) and above k
    times the row's own σ per axis (N,)."""
    if not np.isfinite(band):
        return np.zeros(len(vz), dtype=bool)
    with np.errstate(invalid="ignore"):
        out: Bool = touch & (vz > band) & (vz >= k * row_sd)
    return out


def vertically_still(vz: F64, band: float, row_sd: F64, k: float) -> Bool:
    """(N,): rows where the contact point moves vertically no faster than a held foot does: |vz| (N,)
    within the log's vertical band or within k times the row's own σ per axis (N,); none when the
    band is not measured (NaN). A foot on the ground neither sinks into it nor rises off it."""
    if not np.isfinite(band):
        return np.zeros(len(vz), dtype=bool)
    with np.errstate(invalid="ignore"):
        out: Bool = (np.abs(vz) <= band) | (np.abs(vz) < k * row_sd)
    return out


def level_across(vz: F64, band: float, row_sd: F64, k: float) -> Callable[[int, int], bool]:
    """Whether the contact point ends a gap of rows [a, b) at the height it began it: its mean vertical
    velocity vz (N,) over the gap within the log's vertical band or k times the gap's mean σ per axis
    (row_sd (N,)); true where none of the gap's rows is measured or the band is not (NaN). A foot that
    touches the ground at both ends of the gap is at the floor's height at both (it lifted and came
    down again); one that comes down from a flight onto the ground at its end is not, however still
    it looked before (the sensor reading the swing foot's inertia while the leg slows it to land)."""
    # asked only for the few gaps shorter than the chain's reach (rows, not the grid): no (N,) sums held

    def level(a: int, b: int) -> bool:
        v, sd = vz[a:b], row_sd[a:b]
        seen = np.isfinite(v)
        if not np.isfinite(band) or not seen.any():
            return True
        mean, spread = abs(float(v[seen].mean())), sd[seen & np.isfinite(sd)]
        return mean <= band or (len(spread) > 0 and mean < k * float(spread.mean()))

    return level


def lifted(
    up: Bool,
    touch: Bool,
    fz: F64,
    kick: Bool,
    force_sd: float,
    k: float,
    weight: float = np.inf,
    smear: int = 0,
) -> Bool:
    """(N,): the rows from a run of rising rows `up` to the end of its touch run when a kick (`kick`
    (N,): the rows whose load exceeds the robot's weight) is in the run and the load fz (N,) then falls
    all the way: after the run it never rises by more than k · force_sd (N; NaN: not measured, any
    rise) above the lowest load since. A load that rises again before the touch ends is the ground
    pushing back (a foot bouncing on its sole while loaded); a foot that rises without a kick is
    lifted by its leg, its load following the ground's (the touch mask holds): those rows are kept.
    A rise seen just before an impact (`_impact`: the foot hitting the floor and bouncing off it, the
    velocity's window smearing the jump ahead, or the kinematics leading the F/T) is a flight from
    the row after the impact's peak when the load only falls from that peak to the touch's end (the
    sensor ringing down with the foot's inertia): the rows before it, a skid, are kept. weight (N)
    and smear (rows, the velocity's half-window) judge the impact; by default no load is one."""
    out = np.zeros(len(up), dtype=bool)
    starts, stops = runs(up)
    t_stops = runs(touch)[1]
    ends = t_stops[np.searchsorted(t_stops, starts, side="right")] if len(starts) else stops
    margin = k * force_sd if np.isfinite(force_sd) else 0.0
    for s, e, end in zip(starts.tolist(), stops.tolist(), ends.tolist(), strict=True):
        if not kick[s:e].any():
            continue
        if _falls(fz[e - 1 : end], margin):  # from where it last rose (the kick that launched it)
            out[s:end] = True
            continue
        hit = _impact(fz, e, end, weight, smear)
        if hit is not None and _falls(fz[hit:end], margin):
            out[hit + 1 : end] = True  # in the air from the row after the impact
    return out


def _falls(load: F64, margin: float) -> bool:
    """Whether the load (n,) never rises by more than `margin` (N) above its lowest value so far."""
    return bool((load[1:] <= np.minimum.accumulate(load)[:-1] + margin).all())


def _impact(fz: F64, e: int, end: int, weight: float, smear: int) -> int | None:
    """The row of an impact that launched a rise ending at row `e`: the largest load from the rise's
    last row to the touch run's end (`end`), when it is above the weight (N), within `smear` rows of
    the rise (the velocity spreads the impact's jump that far), and above the weight for no more than
    the velocity's window (2 · smear + 1 rows: an impulse the kinematics cannot resolve, not a stance's
    push-off, which carries the weight for tens of rows); None otherwise."""
    if end <= e - 1:
        return None
    hit = e - 1 + int(np.argmax(fz[e - 1 : end]))
    if fz[hit] <= weight or hit >= e + smear:
        return None
    above = fz > weight
    a, b = hit, hit + 1
    while a > 0 and above[a - 1]:
        a -= 1
    while b < len(fz) and above[b]:
        b += 1
    return hit if b - a <= 2 * smear + 1 else None


def on_ground(
    touch: Bool,
    vz: F64,
    fz: F64,
    weight: float,
    smear: int,
    band: float,
    row_sd: F64,
    force_sd: float,
    k: float,
) -> Bool:
    """(N,): the touch rows (N,) where the foot is not lifted (module docstring); vz, fz (N,) the
    contact point's vertical velocity and the sensor's load, row_sd (N,) the velocity's σ per axis,
    weight (N) the robot's; smear: rows the velocity estimate spreads a change over either side (its
    central differences' half-width): a rise seen that far from the kick is the kick's."""
    kick = fz > weight
    if smear > 0:  # each kick row widened by `smear` rows either side
        edges = np.zeros(len(fz) + 1, dtype=np.int64)
        at = np.flatnonzero(kick)
        np.add.at(edges, np.maximum(at - smear, 0), 1)
        np.add.at(edges, np.minimum(at + smear + 1, len(fz)), -1)
        kick = np.cumsum(edges[:-1]) > 0
    off = lifted(rising(vz, touch, band, row_sd, k), touch, fz, kick, force_sd, k, weight, smear)
    out: Bool = touch & ~off
    return out
