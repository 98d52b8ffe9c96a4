"""Issue 23's goals on the imperfect-IMU scenarios (200 Hz, noise x5, gyro bias 0.01 rad/s): the
packaged imperfect_imu_slip and imperfect_imu_clean, simulated in MuJoCo, written as MCAP and analysed
in process. All -m slow (a walk and an analysis each, ~30 s); the default run covers the cause in
pieces: the smoother's IMU noise under a noisy gyro (tests/core/test_core_imu_noise_share.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vsfs_cli.sim.physics.score import (
    TOLERANT_MIN_DISTANCE_M,
    Event,
    score_tolerant,
    slip_time_coverage,
    split_events,
)

pytest.importorskip("mujoco")


def _analysed(name: str, root: Path) -> tuple[Any, list[Event]]:
    """The scenario's simulation and the fused detector's events on its MCAP log (s from its start)."""
    import vsfs_cli
    from vsfs_cli.sim.physics import simulate_physics, write_physics
    from vsfs_cli.sim.physics.scenarios import load_scenarios

    sim = simulate_physics(load_scenarios(None)[name])
    log = write_physics(sim, root / name / "walk.mcap")[0]
    t0 = int(sim.stamp_ns[0])
    result = vsfs_cli.analyze(log, detector="fused")
    return sim, [Event(e.leg, (e.start_ns - t0) / 1e9, (e.end_ns - t0) / 1e9) for e in result.analysis.events]


@pytest.fixture(scope="module")
def imu_slip(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, list[Event]]:
    return _analysed("imperfect_imu_slip", tmp_path_factory.mktemp("imu"))


def _runs(sim: Any) -> list[Event]:
    """Every slipping run of the truth, with its distance (the tolerant score's input)."""
    from vsfs_cli.sim.physics.truth import slip_events

    return [Event(e.leg, e.start / 1000, e.end / 1000, e.distance) for e in slip_events(sim.record, 0.0)]


@pytest.mark.slow
def test_the_left_foots_long_slide_is_one_event(imu_slip: tuple[Any, list[Event]]) -> None:
    """The 0.8 s slide on the patch, mostly in single support: a gyro 5x noisier at 200 Hz made the
    smoother read the accelerometer 3x noisier, so it followed the sliding foot for 0.2 s in the middle
    (main: two events, 0.82 of the left foot's slip time)."""
    from vsfs_cli.sim.physics.truth import slip_labels

    sim, detected = imu_slip
    events = sim.events
    labels = slip_labels(sim.record)
    in_event = np.zeros_like(labels)
    for e in events:
        in_event[0 if e.leg == "left" else 1, e.start : e.end] = True
    t_s = np.arange(labels.shape[1]) / 1000
    assert slip_time_coverage(t_s, labels[0] & in_event[0], detected, "left") >= 0.9
    assert split_events([Event(e.leg, e.start / 1000, e.end / 1000) for e in events], detected) == 0


@pytest.mark.slow
def test_every_slide_of_the_imu_slip_walk_is_found(imu_slip: tuple[Any, list[Event]]) -> None:
    from vsfs_cli.sim.physics.truth import MIN_DISTANCE_M

    sim, detected = imu_slip
    tolerant = score_tolerant(_runs(sim), detected, min_distance=max(TOLERANT_MIN_DISTANCE_M, MIN_DISTANCE_M))
    assert tolerant.score.f1 >= 0.95


@pytest.mark.slow
def test_the_imu_clean_walk_has_no_events(tmp_path: Path) -> None:
    _, detected = _analysed("imperfect_imu_clean", tmp_path)
    assert detected == []
