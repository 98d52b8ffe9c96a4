"""The fused detector's creep evidence and whole-slide event logic (core/score.py creep_odds,
core/fused.py _score_events) on synthetic kinematic logs with a known answer (kin_gait.py), with
encoder noise on the feet so that the speed estimate has a noise band to stand out of."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from kin_gait import MASS, KinLog, Slide, kin_log, kin_signals

from vsfs_cli.core.blocktri import block_tridiagonal_inverse
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.core.score import creep_odds
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams

ROBOT = RobotParams(MASS, 0.9)
T0 = 10**18
ENCODER_NOISE = 2e-5  # m, white, on each foot's position in the IMU frame: speed noise ~3 mm/s


def _noisy(log: KinLog, seed: int = 0) -> KinLog:
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, ENCODER_NOISE, log.feet_imu.shape)
    return dataclasses.replace(log, feet_imu=log.feet_imu + noise)


def _events(log: KinLog, **detect: float):  # type: ignore[no-untyped-def]
    an = analyze_signals(
        kin_signals(log, stamp0_ns=T0),
        ROBOT,
        FilterParams(),
        DetectParams(detector="fused", **detect),  # type: ignore[arg-type]
    )
    return [(e.leg, (e.start_ns - T0) / 1e9, (e.end_ns - T0) / 1e9) for e in an.events]


def test_block_tridiagonal_inverse_matches_the_dense_inverse() -> None:
    rng = np.random.default_rng(2)
    for n in (1, 2, 5, 8, 33):
        H = np.zeros((2 * n, 2 * n))
        for k in range(n):
            a = rng.normal(size=(2, 2))
            H[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = a @ a.T + 4 * np.eye(2)
            if k + 1 < n:
                H[2 * k : 2 * k + 2, 2 * k + 2 : 2 * k + 4] = rng.normal(size=(2, 2))
        H = np.triu(H) + np.triu(H, 1).T  # symmetric, diagonally dominant: positive definite
        diag = np.array([H[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] for k in range(n)])
        upper = np.array([H[2 * k : 2 * k + 2, 2 * k + 2 : 2 * k + 4] for k in range(n - 1)])
        upper = upper.reshape(-1, 2, 2)
        inv = np.linalg.inv(H)
        want = np.array([inv[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] for k in range(n)])
        np.testing.assert_allclose(block_tridiagonal_inverse(diag, upper), want, rtol=0, atol=1e-12)


def test_a_creep_at_the_noise_floor_is_found() -> None:
    """1.8 cm/s for 0.3 s (5.4 mm) in double support: under the label's own 2 cm/s, four to five
    standard deviations of the speed estimate. Found, from its start to its end."""
    found = _events(_noisy(kin_log(slides=(Slide(0, 2.0, 2.3, (0.018, 0.0)),), yaw_amp=0.0)))
    assert len(found) == 1
    leg, start, end = found[0]
    assert leg == "left"
    assert abs(start - 2.0) <= 0.01
    assert abs(end - 2.3) <= 0.01


def test_creep_odds_need_the_friction_limit() -> None:
    """L_creep = z − z_on only for a loaded foot whose traction is at its stance's peak and whose force
    opposes its motion; −inf otherwise, whatever the speed."""
    weight = 600.0
    v = np.array([[0.02, 0.0]] * 4)
    force = np.array(
        [[-30.0, 0.0], [-30.0, 0.0], [30.0, 0.0], [-30.0, 0.0]]
    )  # against, against, with, against
    fz = np.array([300.0, 60.0, 300.0, 300.0])  # loaded, light, loaded, loaded
    peak = np.array([0.1, 0.5, 0.1, 0.3])  # u = 0.1 (0.5 on the light row): at, at, at, a third of the peak
    odds = creep_odds(np.full(4, 0.02), np.full(4, 0.004), force, v, fz, peak, weight, z_on=5.0, share=0.5)
    assert odds[0] == pytest.approx(0.0)  # 0.02 / 0.004 = 5 sigma
    assert np.isneginf(odds[1:]).all()


def test_a_stance_with_noise_only_has_no_event() -> None:
    """Encoder noise only (the feet hold, the traction steady at what the stance holds, so at its
    limit on every row): no event, with the creep evidence on."""
    for seed in range(3):
        assert _events(_noisy(kin_log(yaw_amp=0.0), seed)) == []


def test_a_slide_starting_in_double_support_is_one_event_from_its_start() -> None:
    """The left foot starts sliding in double support (0.8 s), nearly stops (3 mm/s, inside the speed
    estimate's noise band) for 60 ms with its traction still at the kinetic level, and slides on into
    single support (the right foot lifts at 1.0 s): one event, from its start to the slide's end."""
    slides = (
        Slide(0, 0.80, 0.90, (0.05, 0.0)),
        Slide(0, 0.90, 0.96, (0.003, 0.0)),
        Slide(0, 0.96, 1.20, (0.10, 0.0)),
    )
    log = _noisy(kin_log(slides=slides, yaw_amp=0.0))
    found = _events(log)
    assert len(found) == 1
    leg, start, end = found[0]
    assert leg == "left"
    assert abs(start - 0.80) <= 0.01
    assert abs(end - 1.20) <= 0.02
    # the event logic before (no noise band, no friction-limit join): two events
    assert len(_events(log, slip_z_release=1e9, join_share=1e9)) == 2


@pytest.mark.parametrize("share", [0.8, 0.5])
def test_slides_apart_whose_foot_held_are_two_events(share: float) -> None:
    """Two slides 0.15 s apart, the foot holding between them (its traction back at the held 0.05,
    half the kinetic 0.1): two events whatever join_share below 1 is used."""
    slides = (Slide(0, 0.80, 0.95, (0.10, 0.0)), Slide(0, 1.10, 1.25, (0.10, 0.0)))
    found = _events(_noisy(kin_log(slides=slides, yaw_amp=0.0)), join_share=share + 0.01)
    assert [e[0] for e in found] == ["left", "left"]
