"""Disturbance observer (paper Fig. 2; docs/ARCHITECTURE.md): splits the ZMP error into a CoM offset and an
acceleration error with two first-order low-pass filters, τ1 > τ2."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vsfs_cli.core.kalman import States
from vsfs_cli.core.recurrence import first_order
from vsfs_cli.model.signals import F64, GRAVITY


class Observed(NamedTuple):
    """Observer outputs per row, each shaped like the filter states ((N,) or (N, m))."""

    p_err: F64  # ZMP error of eq. (6), m
    com_offset: F64  # Δc = L_τ1(p_err), m
    com: F64  # ĉ = c + Δc (eq. 8), m
    acc_error: F64  # Δc̈ = (g/z_c)(L_τ2(p_err) − L_τ1(p_err)), m/s²


def lowpass(x: F64, tau: float, T: float) -> F64:
    """First-order low-pass τ ẏ + y = x along axis 0, discretized exactly for a piecewise-constant input:
    y_k = e^{−T/τ} y_{k−1} + (1 − e^{−T/τ}) x_k. Starts in steady state on x_0 (no start-up transient).
    x: (N,) or (N, m) -> same shape."""
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return x.copy()
    a = np.exp(-T / tau)
    return first_order(x, a, 1.0 - a, x[0])  # y_{−1} = x_0: starts in steady state


def zmp_error(s: States, com_height: float, g: float = GRAVITY) -> F64:
    """p_err_k = −c_{k−1} + p^f_{k−1} + (z_c/g)·c̈_{k−1} (eq. 6), from the filter's states.

    It is the measured ZMP minus the LIPM ZMP of the estimated CoM, one step late; row 0, which has no
    predecessor, uses the initial state.
    """
    e = -s.c + s.pf + (com_height / g) * s.cdd  # e_k, from states at k
    return np.concatenate([e[:1], e[:-1]])  # p_err_k = e_{k−1}


def observe(s: States, com_height: float, T: float, tau1: float, tau2: float, g: float = GRAVITY) -> Observed:
    """Δc, ĉ and Δc̈ from the filter states s; external force is m·Δc̈."""
    if not tau1 > tau2 > 0:
        raise ValueError(f"observer needs tau1 > tau2 > 0, got tau1={tau1}, tau2={tau2}")
    p_err = zmp_error(s, com_height, g)
    slow = lowpass(p_err, tau1, T)  # offset: what persists longer than τ1
    fast = lowpass(p_err, tau2, T)
    return Observed(p_err, slow, s.c + slow, (g / com_height) * (fast - slow))
