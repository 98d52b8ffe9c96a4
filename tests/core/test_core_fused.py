"""The fused detector through the core's entry point: events, slip facts, steps and μ against the known
answer of kin_gait.py; the paper's detector untouched by the kinematics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from core_gait import gait, with_slip
from kin_gait import MASS, MU, Slide, kin_log, kin_signals

from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.core.score import LEVELS, kinematic_odds, sigmoid, vsfs_odds
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams

ROBOT = RobotParams(MASS, 0.9)
T0 = 10**18


def _run(signals, detector: str = "auto"):  # type: ignore[no-untyped-def]
    return analyze_signals(signals, ROBOT, FilterParams(), DetectParams(detector=detector))  # type: ignore[arg-type]


def test_score_levels() -> None:
    assert kinematic_odds(np.array([0.05]), 0.05, 0.02)[0] == pytest.approx(0.0)
    assert kinematic_odds(np.array([0.02]), 0.05, 0.02)[0] == pytest.approx(-2.0)
    assert sigmoid(np.array([0.0]))[0] == 0.5
    assert LEVELS.off == pytest.approx(1 / (1 + math.e**2))
    assert vsfs_odds(np.array([15.0]), 15.0, 7.5, bounded=False)[0] == pytest.approx(0.0)
    assert vsfs_odds(np.array([7.5]), 15.0, 7.5, bounded=False)[0] == pytest.approx(-2.0)
    assert vsfs_odds(np.array([1e4]), 15.0, 7.5, bounded=True)[0] == pytest.approx(0.5)


def test_clean_kinematic_log_no_events() -> None:
    an = _run(kin_signals(kin_log()))
    assert an.detector == "fused"
    assert an.evidence == ("kinematic", "friction", "vsfs")
    assert an.events == ()
    assert np.nanmax(np.abs(an.estimate.vel_left[an.estimate.contact[:, 0]])) < 0.005


def test_one_sliding_foot_one_event_with_its_facts() -> None:
    slide = Slide(0, 3.0, 3.3, (0.2, 0.05))
    an = _run(kin_signals(kin_log(slides=(slide,), yaw_amp=0.0), stamp0_ns=T0))
    assert [e.leg for e in an.events] == ["left"]  # and none on the right
    ev = an.events[0]
    assert abs((ev.start_ns - T0) / 1e9 - 3.0) <= 0.01
    assert abs((ev.end_ns - T0) / 1e9 - 3.3) <= 0.01
    speed = math.hypot(0.2, 0.05)
    assert ev.peak_speed_mps == pytest.approx(speed, abs=0.005)
    assert ev.distance_m == pytest.approx(0.3 * speed, abs=0.003)
    assert ev.direction_deg == pytest.approx(math.degrees(math.atan2(0.05, 0.2)), abs=1.0)  # heading 0
    assert ev.phase == "double"
    slipped = [s for s in an.steps if s.slipped]
    assert [(s.leg, s.step) for s in slipped] == [("left", 0)]
    assert slipped[0].mu_kinetic == pytest.approx(MU, abs=1e-6)
    assert slipped[0].distance_m == pytest.approx(ev.distance_m)
    assert an.friction["left"].mu_kinetic == pytest.approx(MU, abs=1e-6)
    assert math.isnan(an.friction["left"].mu_static_min)  # its only stance slipped
    assert an.friction["right"].mu_static_min == pytest.approx(0.05, abs=1e-3)  # held 0.05 without slipping
    assert an.estimate.score[:, 1].max() < LEVELS.on


def test_both_feet_sliding_are_both_found() -> None:
    slides = (Slide(0, 3.0, 3.4, (0.2, 0.0)), Slide(1, 3.0, 3.4, (0.2, 0.0)))
    an = _run(kin_signals(kin_log(slides=slides), stamp0_ns=T0))
    assert sorted(e.leg for e in an.events) == ["left", "right"]
    for e in an.events:
        assert e.peak_speed_mps == pytest.approx(0.2, abs=0.01)


def test_paper_detector_ignores_the_kinematics() -> None:
    slide = Slide(0, 3.0, 3.3, (0.2, 0.05))
    log = kin_log(slides=(slide,))
    paper = _run(kin_signals(log), "paper")
    forces_only = _run(kin_signals(log, kinematics=False))
    assert paper.detector == forces_only.detector == "paper"
    assert paper.evidence == ("vsfs",)
    for f in dataclasses.fields(paper.estimate):
        a, b = getattr(paper.estimate, f.name), getattr(forces_only.estimate, f.name)
        np.testing.assert_array_equal(a, b, err_msg=f.name)
    assert paper.events == forces_only.events
    assert np.isnan(paper.estimate.vel_left).all()


def test_fused_without_kinematics_keeps_every_injected_slip() -> None:
    """LIPM-style synthetic log (force deficits, no kinematics): fused finds exactly the paper's events."""
    sig = with_slip(gait(), "right", 2.0, 2.2, (60.0, 0.0)).sig
    paper = _run(sig, "paper")
    fused = _run(sig, "fused")
    assert fused.detector == "fused"
    assert fused.evidence == ("vsfs",)
    assert [(e.leg, e.start_ns, e.end_ns, e.peak_n) for e in fused.events] == [
        (e.leg, e.start_ns, e.end_ns, e.peak_n) for e in paper.events
    ]
    assert any(e.leg == "right" for e in fused.events)
    np.testing.assert_array_equal(fused.estimate.slipping, paper.estimate.slipping)
    # the VSFS score crosses one half exactly at the paper's threshold
    mag = np.hypot(*paper.estimate.slip_right.T)
    on = paper.estimate.contact[:, 1] & (np.abs(mag - 15.0) > 1e-6)
    assert np.array_equal(fused.estimate.score[on, 1] >= 0.5, mag[on] >= 15.0)
