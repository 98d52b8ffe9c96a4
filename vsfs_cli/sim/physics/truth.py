"""Ground truth from the recording: per-foot slip labels and slip events.

A foot slips at a sample when it is in contact (the ground pushes it with more than 1 % of the robot's
weight) and the horizontal velocity of its material point at the centre of pressure exceeds
SLIP_SPEED (2 cm/s). Events are runs of slipping samples, joined across gaps shorter than JOIN_GAP_S;
an event must travel at least MIN_DISTANCE_M (touchdown chatter of a few samples and < 1 mm is not
a slip anyone wants reported), and its phase is the support phase at its start. With min_distance=0
slip_events gives every joined run, however short: the tolerant score (score.py) needs the minor ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vsfs_cli.sim.physics.run import Record

F64 = np.ndarray
SLIP_SPEED = 0.02  # m/s
JOIN_GAP_S = 0.03
MIN_DISTANCE_M = 0.003
LEGS = ("left", "right")
PERIOD_S = 0.001


@dataclass(frozen=True)
class TruthEvent:
    leg: str
    start: int  # sample index (1 ms grid), inclusive
    end: int  # exclusive
    peak_speed: float  # m/s
    distance: float  # m, path length of the contact point
    phase: str  # "single" or "double" support at the start

    @property
    def duration_s(self) -> float:
        return (self.end - self.start) * PERIOD_S


def speeds(rec: Record) -> F64:
    """(2, N) horizontal contact-point speed per foot, m/s."""
    return np.asarray(np.linalg.norm(rec.point_vel[:, :, :2], axis=2))


def slip_labels(rec: Record) -> F64:
    """(2, N) bool: in contact and sliding faster than SLIP_SPEED."""
    return (rec.contact.T > 0) & (speeds(rec) > SLIP_SPEED)


def _runs(flags: F64) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate(([0], flags.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def slip_events(rec: Record, min_distance: float = MIN_DISTANCE_M) -> list[TruthEvent]:
    labels, speed = slip_labels(rec), speeds(rec)
    gap = round(JOIN_GAP_S / PERIOD_S)
    out = []
    for i, leg in enumerate(LEGS):
        joined: list[list[int]] = []
        for a, b in _runs(labels[i]):
            if joined and a - joined[-1][1] <= gap:
                joined[-1][1] = b
            else:
                joined.append([a, b])
        for a, b in joined:
            moving = labels[i, a:b]
            distance = float(np.sum(speed[i, a:b][moving]) * PERIOD_S)
            if distance >= min_distance:
                both = bool(rec.contact[a, 0] and rec.contact[a, 1])
                peak = float(speed[i, a:b][moving].max())
                out.append(TruthEvent(leg, a, b, peak, distance, "double" if both else "single"))
    return sorted(out, key=lambda e: (e.start, e.leg))
