"""Slip events per leg: |F_slip| with hysteresis, only in contact, long enough."""

from __future__ import annotations

from typing import Literal

import numpy as np

from vsfs_cli.core.runs import runs, schmitt
from vsfs_cli.model.signals import F64, I64, Bool, SlipEvent


def slip_events(
    leg: Literal["left", "right"],
    slip: F64,
    in_contact: Bool,
    stamp_ns: I64,
    threshold: float,
    release: float,
    min_duration_s: float,
) -> tuple[list[SlipEvent], Bool]:
    """Events of one leg in one contiguous segment, and the per-row `slipping` mask (N,).

    slip (N, 2) horizontal slip force. An event starts where |F_slip| ≥ threshold and ends where it
    falls below `release` (hysteresis) or the foot leaves contact; it is kept if end − start (its last
    row minus its first) lasts at least min_duration_s. Peak: max |F_slip| inside it.
    """
    mag = np.hypot(slip[:, 0], slip[:, 1])
    active = schmitt(mag, threshold, release, initial=False, force_off=~in_contact)
    starts, stops = runs(active)
    min_ns = round(min_duration_s * 1e9)
    keep = (stamp_ns[stops - 1] - stamp_ns[starts]) >= min_ns
    starts, stops = starts[keep], stops[keep]
    mask = np.zeros(len(mag), dtype=bool)
    events = []
    for a, b in zip(starts, stops, strict=True):  # one iteration per event, not per sample
        mask[a:b] = True
        events.append(SlipEvent(leg, int(stamp_ns[a]), int(stamp_ns[b - 1]), float(mag[a:b].max())))
    return events, mask
