"""Per-leg applied force from the CoM acceleration (fz or alpha split) and the slip force, eq. (15)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.model.signals import F64, Bool

_TINY = 1e-9  # m; a c_ymax below this cannot scale α


def shares_fz(contact: Bool, left_fz: F64, right_fz: F64) -> F64:
    """Each leg's share of the total force: its F_z over the F_z of the legs in contact. -> (N, 2).

    A leg out of contact has share 0 and the other takes all; flight: both 0.
    """
    # leg by leg on 1-D arrays (a sum over rows of two is slow in numpy; l + r is the same sum)
    fl = np.asarray(left_fz, dtype=float).clip(min=0.0) * contact[:, 0]
    fr = np.asarray(right_fz, dtype=float).clip(min=0.0) * contact[:, 1]
    total = fl + fr
    share: F64 = np.zeros((len(total), 2))
    np.divide(fl, total, out=share[:, 0], where=total > 0)
    np.divide(fr, total, out=share[:, 1], where=total > 0)
    # both in contact but both F_z ≤ 0 (only possible with odd contact levels): split evenly
    even = contact[:, 0] & contact[:, 1] & (total <= 0)
    share[even] = 0.5
    return share


def alpha(c_lat: F64, c_ymax: F64 | float) -> F64:
    """α = clip(ĉ_lat / c_ymax, −1, 1) (eqs. 10, 12); α > 0 ⇒ CoM to the left ⇒ F_L > F_R. -> (N,)."""
    cy = np.maximum(np.abs(np.asarray(c_ymax, dtype=float)), _TINY)
    a: F64 = np.clip(c_lat / cy, -1.0, 1.0)
    return a


def shares_alpha(contact: Bool, a: F64) -> F64:
    """Shares from α: ½(1 + α), ½(1 − α) in double support (eq. 9); single support: all on the stance
    leg; flight: none. contact (N, 2), a (N,) -> (N, 2)."""
    share = np.column_stack([0.5 * (1.0 + a), 0.5 * (1.0 - a)])
    left, right = contact[:, 0], contact[:, 1]
    share[left & ~right] = (1.0, 0.0)
    share[right & ~left] = (0.0, 1.0)
    share[~left & ~right] = 0.0
    return share


def recorded_c_ymax(c_lat: F64, starts: NDArray[np.intp]) -> F64 | None:
    """c_ymax per row (N,), recorded as |ĉ_lat| at each single-support start row in `starts` (sorted):
    the latest recorded value applies from its row on, the first one before it. None if no starts."""
    if len(starts) == 0:
        return None
    which = np.searchsorted(starts, np.arange(len(c_lat)), side="right") - 1  # latest start ≤ row
    return np.abs(c_lat[starts])[np.maximum(which, 0)]


def applied_forces(share: F64, mass: float, com_acc: F64) -> tuple[F64, F64]:
    """F̂_L = s_L·m·c̈, F̂_R = s_R·m·c̈: horizontal, world frame. share (N, 2), com_acc (N, 2) -> 2 × (N, 2)."""
    total = mass * com_acc
    return share[:, :1] * total, share[:, 1:] * total


def slip_force(est: F64, meas: F64, in_contact: Bool, inertial: F64 | None = None) -> F64:
    """F_slip = F̂ + F_inertia − F_meas (eq. 15), horizontal (N, 2); zero where the leg is out of contact.

    meas: the measured ground reaction force on the robot, (N, 2) or (N, 3) (only x, y are used).
    Positive along an axis ⇒ the ground gives less force there than the motion needs.
    """
    f = est - meas[:, :2]
    if inertial is not None:
        f += inertial[:, :2]
    f[~in_contact] = 0.0  # (in place: a grid-sized copy less)
    return f
