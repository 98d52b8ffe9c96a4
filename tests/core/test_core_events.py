"""Slip events: threshold, hysteresis, contact gating, minimum duration, peak."""

from __future__ import annotations

import numpy as np

from vsfs_cli.core.events import slip_events

STAMP0 = 5_000_000_000


def _run(mag: np.ndarray, contact: np.ndarray | None = None, min_s: float = 0.005):
    n = len(mag)
    slip = np.column_stack([0.6 * mag, -0.8 * mag])  # |F_slip| = mag
    stamps = STAMP0 + np.arange(n, dtype=np.int64) * 1_000_000
    contact = np.ones(n, dtype=bool) if contact is None else contact
    return slip_events("left", slip, contact, stamps, 15.0, 7.5, min_s)


def test_threshold_hysteresis_and_peak() -> None:
    mag = np.zeros(60)
    mag[10:30] = 10.0  # below threshold: nothing yet
    mag[12] = 16.0  # starts here ...
    mag[20] = 30.0  # peak
    mag[25:30] = 8.0  # still above release: holds
    mag[30:35] = 7.0  # below release: ends at row 29
    events, mask = _run(mag)
    assert len(events) == 1
    e = events[0]
    assert (e.leg, e.start_ns, e.end_ns) == ("left", STAMP0 + 12_000_000, STAMP0 + 29_000_000)
    assert abs(e.peak_n - 30.0) < 1e-9
    assert abs(e.duration_s - 0.017) < 1e-12
    np.testing.assert_array_equal(np.flatnonzero(mask), np.arange(12, 30))


def test_min_duration_and_contact_gating() -> None:
    mag = np.zeros(100)
    mag[10:15] = 20.0  # 4 ms (last row − first row): too short for 5 ms
    mag[30:36] = 20.0  # 5 ms: kept
    mag[50:80] = 20.0
    contact = np.ones(100, dtype=bool)
    contact[60:] = False  # lift-off ends the event, and nothing counts in the air
    events, mask = _run(mag, contact)
    assert [(e.start_ns - STAMP0) // 1_000_000 for e in events] == [30, 50]
    assert [(e.end_ns - STAMP0) // 1_000_000 for e in events] == [35, 59]
    assert not mask[60:].any()
    assert not mask[10:15].any()
    assert _run(np.full(10, 20.0), np.zeros(10, dtype=bool))[0] == []
