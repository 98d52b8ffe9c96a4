"""The bench's peak speed at a stated bandwidth (sim/physics/score.py: band_speed, band_peak, and the
10 ms peak-speed error of slide_errors beside the raw one)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vsfs_cli.sim.physics.score import PEAK_BAND_S, Event, band_peak, band_speed, slide_errors

L = "left"


def test_the_band_is_10_ms() -> None:
    assert PEAK_BAND_S == 0.010


def test_a_steady_velocity_keeps_its_speed_to_the_ends() -> None:
    v = np.tile([0.3, 0.4, 5.0], (50, 1))  # vertical motion is no slip speed
    np.testing.assert_allclose(band_speed(v, 0.001), 0.5)


def test_a_one_sample_spike_counts_one_eleventh() -> None:
    """An impact sample of 1 m/s amid 0.1 m/s: the 10 ms view is the mean over the 11 samples of ±5 ms."""
    v = np.zeros((40, 3))
    v[:, 0] = 0.1
    v[20, 0] = 1.0
    s = band_speed(v, 0.001)
    assert s[20] == pytest.approx((10 * 0.1 + 1.0) / 11)
    assert s[15] == pytest.approx((10 * 0.1 + 1.0) / 11)  # the spike still inside ±5
    assert s[14] == pytest.approx(0.1)  # and no further
    assert band_speed(v, 0.002)[20] == pytest.approx(0.1 + 0.9 / 5)  # 2 ms samples: the 5 of ±4 ms


def test_opposite_velocities_in_one_window_cancel() -> None:
    """The mean of the velocity, not of the speed: a foot that goes and comes back within 10 ms moved
    nowhere at that bandwidth."""
    v = np.zeros((11, 3))
    v[:5, 1], v[6:, 1] = 0.2, -0.2
    assert band_speed(v, 0.001)[5] == pytest.approx(0.0, abs=1e-12)


def test_band_peak_counts_only_the_slipping_samples_of_its_rows() -> None:
    speed = np.array([0.9, 0.1, 0.2, 0.3, 0.8, 0.05])
    slipping = np.array([True, True, True, True, False, True])
    assert band_peak(speed, slipping, 1, 6) == pytest.approx(0.3)  # 0.9 outside, 0.8 not slipping
    assert math.isnan(band_peak(speed, np.zeros(6, dtype=bool), 0, 6))


def test_slide_errors_give_the_band_error_beside_the_raw_one() -> None:
    truth = [Event(L, 1.0, 1.1, 0.010, 0.60, 0.30), Event(L, 1.12, 1.2, 0.005, 0.25, 0.22)]
    detected = [Event(L, 1.0, 1.2, 0.016, 0.31, 0.31)]  # one detection over both: one group
    (e,) = slide_errors(truth, detected)
    assert e.peak_speed_error_mps == pytest.approx(0.31 - 0.60)  # raw: the truth's 1 ms impact sample
    assert e.peak_speed_band_error_mps == pytest.approx(0.31 - 0.30)  # both at 10 ms
    (old,) = slide_errors([Event(L, 1.0, 1.1, 0.01, 0.6)], [Event(L, 1.0, 1.1, 0.01, 0.3)])
    assert math.isnan(old.peak_speed_band_error_mps)  # not measured at 10 ms: NaN, never 0
