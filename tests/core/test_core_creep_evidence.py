# ruff: noqa: RUF002, RUF003  (the maths is written as maths: σ)
"""What tells a coarse encoder's fake motion from a real creep (core/noise.py kinematic_reach,
core/fused.py _is_slide, _braked): the reach is the play a held foot shows, whatever the share of held
runs that show it; a creep the speed's noise hides (a few σ) counts by its net displacement when friction
brakes it, as Coulomb friction brakes a slide and no backlash. Synthetic signals, no log."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vsfs_cli.core.fused import _braked, _is_slide, _score_events, _travel_out_of_noise
from vsfs_cli.core.noise import kinematic_reach, median_range
from vsfs_cli.model.params import DetectParams
from vsfs_cli.model.signals import Signals

PLAY = 0.0036  # m: the largest apparent travel of a held foot whose load reverses
T0 = 10**18
DETECT = DetectParams(detector="fused")


def _ranges(reversals: int, rng: np.random.Generator) -> np.ndarray:
    """Held runs' apparent travel (m): 15 without a load reversal (0.2-0.7 mm), `reversals` that take up
    the play (2.3 mm to PLAY), and one slide the held rule let through (40 mm)."""
    quiet = rng.uniform(0.0002, 0.0007, 15)
    play = np.linspace(0.0023, PLAY, reversals)
    return rng.permutation(np.concatenate([quiet, play, [0.040]]))


def test_the_reach_is_the_play_whatever_the_mix_of_held_runs() -> None:
    """From 6 to 14 held runs with a reversal beside 15 without, the reach stays the play (the slide
    dropped), where 3x the median wanders with the mix from under half the play to beyond it."""
    rng = np.random.default_rng(3)
    thrice_median = []
    for reversals in (6, 9, 14):
        r = _ranges(reversals, rng)
        assert kinematic_reach(r) == pytest.approx(PLAY)
        thrice_median.append(3 * median_range(r))
    assert min(thrice_median) < PLAY / 2
    assert max(thrice_median) > PLAY
    quiet = rng.uniform(0.00001, 0.00025, 27)  # the bench's exact encoders: their largest held travel
    assert kinematic_reach(np.append(quiet, 0.040)) == pytest.approx(quiet.max())
    assert math.isnan(kinematic_reach(np.array([0.001, 0.002, 0.003])))  # too few held runs


def test_braked_means_friction_against_the_motion_on_most_scored_rows() -> None:
    n = 10
    vel = np.tile([0.03, 0.0], (n, 1))
    against, along = np.tile([-40.0, 5.0], (n, 1)), np.tile([40.0, 0.0], (n, 1))
    found = np.ones(n, dtype=bool)
    assert _braked(against, vel, found)
    assert not _braked(along, vel, found)
    half = against.copy()
    half[:6] = along[:6]  # against on 4 rows of 10
    assert not _braked(half, vel, found)
    assert _braked(half, vel, np.arange(n) >= 6)  # ... but on every row the score found
    assert not _braked(against, vel, np.zeros(n, dtype=bool))
    light = np.arange(n) < 6  # loaded on 4 rows of 10: braked while loaded on 4 of the 10 found
    assert not _braked(against, vel, found, ~light)
    assert _braked(against, vel, found, np.ones(n, dtype=bool))


@pytest.mark.parametrize(
    ("travelled", "net_mm", "braked", "loaded", "want"),
    [
        (True, 5.0, False, False, True),  # beyond the reach (4 mm): a slide, braked or not
        (True, 3.0, False, False, False),  # within it and not braked: what the play fakes
        (True, 3.0, True, False, True),
        (False, 3.0, True, True, True),  # hidden in the speed's noise, but it went 3 mm, braked, loaded
        (False, 3.0, True, False, False),  # ... braked only while light: the foot's own inertia
        (False, 3.0, False, False, False),
        (False, 1.5, True, True, False),  # braked, but less net displacement than a slip travels
        (False, 5.0, False, False, False),  # neither travelled beyond the noise nor braked
    ],
)
def test_a_slide_by_its_travel_its_net_displacement_and_its_friction(
    travelled: bool, net_mm: float, braked: bool, loaded: bool, want: bool
) -> None:
    asked = []

    def brake() -> bool:
        asked.append("braked")
        return braked

    def creep() -> bool:
        asked.append("creeps")
        return braked and loaded

    assert _is_slide(travelled, net_mm / 1000, 0.004, DETECT.min_slip_distance, brake, creep) is want
    if travelled and net_mm >= 4.0:
        assert not asked  # friction is asked only when it decides
    if travelled:
        assert "creeps" not in asked
    asked.clear()
    assert _is_slide(travelled, net_mm / 1000, math.nan, DETECT.min_slip_distance, brake, creep) is (
        travelled or (braked and loaded and net_mm >= 2.0)
    )


def _creep_events(brake: float, loaded: bool = True) -> list[tuple[float, float]]:
    """A 3 mm creep at 3.75 cm/s along x (rows 1000-1080) on the left foot, its speed 3 σ of a coarse
    estimate (σ = 1.25 cm/s per axis), the score above ½ over it, the foot's force `brake` N along x
    (negative: against the motion), its stance traction known (loaded) on every row or on none; the
    kinematics' reach 3.6 mm. The left foot's events (s)."""
    n, sd = 2000, 0.0125
    speed = np.zeros(n)
    speed[1000:1080] = 0.0375
    vel = np.zeros((n, 2, 2))
    vel[:, 0, 0] = speed
    both = np.column_stack([speed, np.zeros(n)])
    score = np.zeros((n, 2))
    score[1000:1080, 0] = 0.7
    force = np.zeros((n, 3))
    force[:, 0], force[:, 2] = brake, 400.0
    zeros3 = np.zeros((n, 3))
    stamps = T0 + np.arange(n, dtype=np.int64) * 1_000_000
    sig = Signals(stamps, zeros3, None, zeros3, zeros3, np.zeros((n, 2)))
    traction = [np.full(n, 0.1 if loaded else np.nan), np.full(n, np.nan)]
    events, _ = _score_events(
        sig, score, np.ones((n, 2), dtype=bool), [np.zeros(n), np.zeros(n)], (vel, both, both / sd),
        traction, DETECT, ([force, np.zeros((n, 3))], PLAY),
    )  # fmt: skip
    return [((e.start_ns - T0) / 1e9, (e.end_ns - T0) / 1e9) for e in events if e.leg == "left"]


def test_a_creep_in_the_speeds_noise_is_found_when_friction_brakes_it() -> None:
    """The creep travels only 1.7 mm beyond the noise's mean speed, under the 2 mm a slip travels; its net
    displacement is 3 mm, within the play's reach: braked, it is a slide, where it is; pushed along its
    motion, as a held foot's force is when the play is taken up, it is not; braked by a foot too light
    for its traction to be known (a lift-off's drag: the sensor reads the foot's own inertia), not."""
    travel = _travel_out_of_noise(np.full(80, 0.0375), np.full(80, 3.0), np.ones(80, dtype=bool)).sum() * 1e-3
    assert travel < DETECT.min_slip_distance
    found = _creep_events(brake=-40.0)
    assert len(found) == 1
    assert found[0] == pytest.approx((1.0, 1.079), abs=0.002)
    assert _creep_events(brake=40.0) == []
    assert _creep_events(brake=-40.0, loaded=False) == []
