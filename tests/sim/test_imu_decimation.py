"""The simulated slower IMU reads each output period's mean, as a real IMU's decimation filter does."""

from __future__ import annotations

import numpy as np

from vsfs_cli.sim.physics.sensors import band_limited

T = np.arange(4000) / 1000.0  # 4 s on the 1 kHz grid


def _sines(*hz: float) -> np.ndarray:
    return np.column_stack([np.sin(2 * np.pi * f * T) for f in hz])


def test_vibration_above_the_output_rate_does_not_alias_into_a_200_hz_imu() -> None:
    # a boxcar over one 5 ms period nulls every multiple of 200 Hz; sampled raw, a 400 Hz contact
    # vibration would read as a constant offset at 200 Hz (every 5th sample sees the same phase)
    out = band_limited(_sines(400.0, 600.0), 200.0)
    assert np.abs(out[10:-10]).max() < 1e-9
    raw = _sines(400.0)[3::5, 0]
    assert np.ptp(raw) < 1e-9  # what the filter prevents: one phase, every sample
    assert abs(raw.mean()) > 0.5


def test_the_walk_s_own_motion_passes_a_200_hz_imu_unchanged() -> None:
    gait = _sines(1.0, 5.0)
    out = band_limited(gait, 200.0)
    w = np.pi * np.array([1.0, 5.0]) / 1000.0
    gain = np.sin(5 * w) / (5 * np.sin(w))  # a 5-sample mean's gain
    np.testing.assert_allclose(out[10:-10], gait[10:-10] * gain, atol=1e-9)
    assert np.abs(out - gait)[10:-10].max() < 0.002  # centred: no delay of its own


def test_an_imu_at_the_grid_rate_reads_the_grid() -> None:
    x = _sines(400.0)
    assert band_limited(x, 1000.0) is x
