"""Noise floors measured in the log (core/noise.py): a still foot's speed and the F/T noise give the
sigma they were made with, and the fused detector's thresholds rise with them, never below the defaults."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vsfs_cli.core.noise import K_FORCE, K_ON, NoiseFloors, force_floor, measure_floors, scaled, speed_floor
from vsfs_cli.model.params import DetectParams


def _still_feet(sigma_v: float, sigma_f: float, n: int = 20_000, seed: int = 0) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    vel = rng.normal(0.0, sigma_v, (n, 2, 2))
    speed = np.hypot(vel[..., 0], vel[..., 1])
    speed[5000:5300, 0] = 0.3  # a slide: 1.5 % of the rows, far above the noise
    t = np.arange(n) / 1000
    forces = []
    for j in range(2):
        slow = np.column_stack(
            [40 * np.sin(2 * np.pi * 0.5 * t + j), 20 * np.cos(2 * np.pi * 0.7 * t), 300 + 0 * t]
        )
        forces.append(slow + rng.normal(0.0, sigma_f, (n, 3)))
    contact = np.ones((n, 2), dtype=bool)
    contact[8000:9000, 1] = False  # a swing
    return speed, forces[0], forces[1], contact


@pytest.mark.parametrize(("sigma_v", "sigma_f"), [(0.0006, 0.5), (0.008, 3.0)])
def test_the_floors_are_the_noise_the_log_was_made_with(sigma_v: float, sigma_f: float) -> None:
    speed, fl, fr, contact = _still_feet(sigma_v, sigma_f)
    assert speed_floor(speed, contact) == pytest.approx(sigma_v, rel=0.05)
    assert force_floor((fl, fr), contact) == pytest.approx(sigma_f, rel=0.05)


def test_quiet_logs_keep_the_defaults_and_noisy_ones_raise_them() -> None:
    d = DetectParams()
    assert scaled(d, NoiseFloors(0.0006, 0.5)) is d  # the bench's sensors: nothing changes
    noisy = scaled(d, NoiseFloors(0.008, 4.0))
    assert noisy.slip_speed == pytest.approx(K_ON * 0.008)
    assert noisy.slip_speed > noisy.slip_speed_release > d.slip_speed_release
    assert noisy.slip_threshold == pytest.approx(K_FORCE * 4.0)
    assert noisy.release() / noisy.slip_threshold == pytest.approx(d.release() / d.slip_threshold)
    assert scaled(d, NoiseFloors(math.nan, math.nan)) is d  # not measured: the defaults


def test_the_summary_gets_the_floors_and_the_thresholds_used() -> None:
    speed, fl, fr, contact = _still_feet(0.008, 0.5)
    used, report = measure_floors(DetectParams(), speed, (fl, fr), contact)
    assert report["slip_speed_mps"] == used.slip_speed > DetectParams().slip_speed
    assert report["speed_mps"] == pytest.approx(0.008, rel=0.05)
    assert report["slip_threshold_n"] == 15.0


def test_the_speeds_uncertainty_is_at_least_the_measured_floor() -> None:
    """A creep must stand out of the log's measured noise as the speed threshold does: at creep_z
    standard deviations the speed is at least K_ON floors; a floor far below the estimate's own
    uncertainty (the bench's sensors) leaves it as it was, and an unmeasured one too."""
    from vsfs_cli.core.noise import K_ON, at_least_the_floor

    sd = np.array([0.002, 0.004, 0.010])
    np.testing.assert_array_equal(at_least_the_floor(sd, 0.0002, 5.0), sd)
    np.testing.assert_array_equal(at_least_the_floor(sd, float("nan"), 5.0), sd)
    raised = at_least_the_floor(sd, 0.005, 5.0)
    np.testing.assert_allclose(raised, [K_ON * 0.005 / 5.0, K_ON * 0.005 / 5.0, 0.010])
    assert (5.0 * raised >= K_ON * 0.005 - 1e-15).all()


def test_the_floors_median_in_place_is_numpys_bit_for_bit() -> None:
    from vsfs_cli.core.noise import median_in_place

    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 10, 1001, 40_000, 40_001):
        for values in (rng.normal(0, 1e3, n), np.round(rng.normal(0, 2, n), 1)):  # ties too
            want = np.float64(np.median(values))
            got = np.float64(median_in_place(values.copy()))
            assert got.view(np.uint64) == want.view(np.uint64), n
    # the floors through it: the same bits as np.median's formula
    speed, left, right, contact = _still_feet(0.002, 1.5)
    d = np.concatenate([np.diff(f[:, :2], axis=0)[contact[1:, j] & contact[:-1, j]].ravel()
                        for j, f in enumerate((left, right))])  # fmt: skip
    want_force = 1.4826 * float(np.median(np.abs(d - np.median(d)))) / math.sqrt(2)
    assert force_floor((left, right), contact) == want_force
    s = speed[contact]
    assert speed_floor(speed, contact) == float(np.median(s)) / (math.sqrt(2 * math.log(2)))


def test_friction_and_creep_odds_from_shared_terms_are_their_own_bit_for_bit() -> None:
    from vsfs_cli.core.score import against_motion, creep_odds, friction_odds

    rng = np.random.default_rng(4)
    n = 5000
    force, vel = rng.normal(0, 50, (n, 2)), rng.normal(0, 0.05, (n, 2))
    vel[::7] = 0.0  # still rows: no direction
    fz, peak = rng.uniform(0, 700, n), rng.uniform(0, 0.6, n)
    speed, sd = np.hypot(vel[:, 0], vel[:, 1]), rng.uniform(0.001, 0.01, n)
    terms = against_motion(force, vel)
    alone = friction_odds(force, vel, fz, 588.6)
    shared = friction_odds(force, vel, fz, 588.6, terms, speed)
    assert np.array_equal(alone.view(np.uint64), shared.view(np.uint64))
    alone = creep_odds(speed, sd, force, vel, fz, peak, 588.6, 3.0, 0.5)
    shared = creep_odds(speed, sd, force, vel, fz, peak, 588.6, 3.0, 0.5, terms)
    assert np.array_equal(alone.view(np.uint64), shared.view(np.uint64))
    assert np.isfinite(alone).sum() > 100  # rows at the friction limit, not only −inf
