"""The walking reference: the LIPM footstep plan of vsfs_cli.sim.lipm, with swing-foot lifts.

The LIPM simulator gives, on the 1 ms grid, the CoM that its ZMP plan asks for and the sole centres
(moving in a straight line during swing). Here each swing gets a smooth profile (quintic in the
horizontal, a raised-cosine lift), so the foot leaves and meets the ground with zero velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.lipm import simulate

F64 = np.ndarray


@dataclass(frozen=True)
class Reference:
    """Plan on the 1 ms grid, world frame: CoM (N, 2), soles (2, N, 3) [left, right], planned contact
    (N, 2), the heading (rad) and the swing intervals per leg as (start, end) sample indices."""

    com: F64
    feet: F64
    contact: F64
    heading: float
    swings: tuple[tuple[tuple[int, int], ...], tuple[tuple[int, int], ...]]

    def __len__(self) -> int:
        return len(self.com)


def _quintic(s: F64) -> F64:
    return np.asarray(s**3 * (10 - 15 * s + 6 * s**2))


def _intervals(flags: F64) -> tuple[tuple[int, int], ...]:
    """(start, end) index pairs of the runs of True in `flags` (end exclusive)."""
    edges = np.diff(np.concatenate(([0], flags.astype(np.int8), [0])))
    return tuple(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def reference(gait: GaitSpec, lift: float) -> Reference:
    """The plan of `gait` with swing feet lifted `lift` metres at mid-swing."""
    truth = simulate(gait).truth
    feet = np.zeros((2, len(truth), 3))
    swings = []
    for i, sole in enumerate((truth.foot_left, truth.foot_right)):
        feet[i, :, :2] = sole
        runs = _intervals(~truth.contact[:, i])
        for a, b in runs:
            s = np.linspace(0.0, 1.0, b - a + 2)[1:-1]  # a-1 and b are in contact
            p0, p1 = sole[a - 1], sole[b]
            feet[i, a:b, :2] = p0 + (p1 - p0) * _quintic(s)[:, None]
            feet[i, a:b, 2] = lift * (1 - np.cos(2 * math.pi * s)) / 2
        swings.append(runs)
    return Reference(
        com=truth.com,
        feet=feet,
        contact=truth.contact.copy(),
        heading=math.radians(gait.heading_deg),
        swings=(swings[0], swings[1]),
    )
