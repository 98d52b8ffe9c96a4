"""The kinematics' position floor (core/noise.py held_rows, position_floor) and what the fused detector
does with it (core/fused.py): encoders with backlash move the foot seen by up to their play wherever a
joint's load reverses, as fast as a creep. A foot loaded far below its friction limit cannot slide, so
its apparent travel measures that play in the log itself (the reach: the largest held run's travel, the
outliers beyond Tukey's fence left out); a slide within its reach counts only when the friction opposed
it, as Coulomb friction opposes a real slide. On a synthetic walk (kin_gait.py) with
the play shown once in every held stretch and no slip at all, today's main reports the play's jumps as
slips."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from kin_gait import MASS, KinLog, Slide, kin_log, kin_signals

from vsfs_cli.core.noise import held_rows, position_floor
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams
from vsfs_cli.model.signals import Signals

ROBOT = RobotParams(MASS, 0.9)
T0 = 10**18
PLAY = 0.003  # m: 0.2° of backlash through a 0.86 m leg
CYCLE = 1.25  # s: the stance foot's traction rises and falls once a cycle (a gait's load transfer)
JUMP_S = 0.04  # s: the apparent jump when the load reverses, ~7.5 cm/s on average
DURATION = 12.0


def _traction(t: np.ndarray, j: int) -> np.ndarray:
    """A held foot's traction: 0.02 to 0.22 once a cycle (the feet half a cycle apart)."""
    return 0.12 - 0.1 * np.cos(2 * np.pi * (t / CYCLE + 0.5 * j))


def _play(t: np.ndarray, j: int) -> np.ndarray:
    """The apparent offset (m) backlash gives a held foot, sideways (y): the whole play, taken up over
    JUMP_S (a smooth step) each time the load reverses at the traction's trough, alternately either way."""
    phase = t / CYCLE + 0.5 * j
    k = np.floor(phase)  # troughs at integer phases
    s = np.clip((phase - k) * CYCLE / JUMP_S, 0.0, 1.0)
    step = s * s * (3 - 2 * s)
    out: np.ndarray = PLAY * np.where(k % 2 == 0, step - 0.5, 0.5 - step)
    return out


def _walk(slides: tuple[Slide, ...] = (), play: bool = True, braked: bool = True) -> Signals:
    """kin_gait's walk (no turn, one swing of the right foot at 1.0-1.6 s), its held feet's traction
    rising and falling, their kinematics with the backlash's play when `play`; sliding feet keep
    kin_gait's Coulomb friction against their motion when `braked`, else the held feet's force."""
    log: KinLog = kin_log(duration=DURATION, slides=slides, yaw_amp=0.0)
    feet = log.feet_imu.copy()
    if play:
        for j in range(2):
            feet[:, j, 1] += _play(log.t, j)
    sig = kin_signals(dataclasses.replace(log, feet_imu=feet), stamp0_ns=T0)
    for j, f in enumerate((sig.left_force, sig.right_force)):
        held = np.hypot(log.foot_vel[:, j, 0], log.foot_vel[:, j, 1]) == 0
        rows = held if braked else np.ones(len(held), dtype=bool)
        f[rows, 0] = _traction(log.t, j)[rows] * f[rows, 2]
        f[rows, 1] = 0.0
    return sig


def _analyze(sig: Signals):  # type: ignore[no-untyped-def]
    return analyze_signals(sig, ROBOT, FilterParams(), DetectParams(detector="fused"))


def _events(an) -> list[tuple[str, float, float]]:  # type: ignore[no-untyped-def]
    return [(e.leg, (e.start_ns - T0) / 1e9, (e.end_ns - T0) / 1e9) for e in an.events]


@pytest.fixture(scope="module")
def clean_walk():  # type: ignore[no-untyped-def]
    return _analyze(_walk())


def test_the_position_floor_is_the_play_a_held_foot_shows() -> None:
    """A held foot whose kinematics take up the play once per held stretch: the floor is the play;
    the bench's exact kinematics: next to nothing; too few held stretches: not measured."""
    n, T = 12_000, 1e-3
    t = np.arange(n) * T
    vel = np.zeros((n, 2, 2))
    for j in range(2):
        vel[:, j, 1] = np.gradient(_play(t, j), T)
    traction = np.column_stack([_traction(t, j) for j in range(2)])
    loaded = np.ones((n, 2), dtype=bool)
    held = np.column_stack([held_rows(traction[:, j], np.full(n, 0.22), loaded[:, j], 0.5) for j in range(2)])
    assert 0.3 < held.mean() < 0.7  # under half the peak: the troughs of every cycle
    assert position_floor(vel, held, T) == pytest.approx(PLAY, rel=0.05)
    assert position_floor(np.zeros_like(vel), held, T) == 0.0
    few = held.copy()
    few[1500:] = False  # two held stretches left
    assert math.isnan(position_floor(vel, few, T))


def test_the_play_of_backlash_makes_no_slip(clean_walk) -> None:  # type: ignore[no-untyped-def]
    """Eighteen jumps of the whole play at 7.5 cm/s, none braked by friction: no event, and the summary
    reports the floor measured (the play: every held stretch shows it here) and the kinematics' reach
    (the play too)."""
    floors = clean_walk.noise_floors
    assert floors["position_m"] == pytest.approx(PLAY, rel=0.2)
    assert floors["kinematic_reach_m"] == pytest.approx(PLAY, rel=0.2)
    assert floors["kinematic_reach_m"] >= floors["position_m"]
    assert _events(clean_walk) == []


def test_without_the_play_nothing_is_gated() -> None:
    """The same walk with exact kinematics: the floor is next to nothing, so the gate never applies."""
    an = _analyze(_walk(play=False))
    assert an.noise_floors["kinematic_reach_m"] < DetectParams().min_slip_distance / 10
    assert _events(an) == []


def test_a_slide_within_the_plays_reach_is_found_when_friction_brakes_it() -> None:
    """A 2.5 mm slide at 5 cm/s (within the 3 mm play) forward on the left foot, its friction against
    it, on the walk with the play: found, where it is."""
    slide = Slide(0, 7.0, 7.05, (0.05, 0.0))
    found = _events(_analyze(_walk((slide,))))
    assert len(found) == 1
    leg, start, end = found[0]
    assert leg == "left"
    assert start == pytest.approx(7.0, abs=0.02)
    assert end == pytest.approx(7.05, abs=0.03)


def test_the_reach_is_the_logs_own_not_a_larger_threshold() -> None:
    """A 2.5 mm sideways motion at 5 cm/s with nothing braking it (the foot's force as a held one's): on
    exact kinematics it is a slide like any other; within the play's reach it is what the encoders can
    fake, and it is left out. Twice as far (5 mm, beyond the play) the encoders cannot fake it: found
    with the play too, braked or not (3x the median held travel, the former reach, would drop it)."""
    slide = (Slide(0, 7.0, 7.05, (0.0, 0.05)),)
    exact = _events(_analyze(_walk(slide, play=False, braked=False)))
    assert [leg for leg, _, _ in exact] == ["left"]
    assert _events(_analyze(_walk(slide, braked=False))) == []
    beyond = (Slide(0, 7.0, 7.1, (0.0, 0.05)),)
    assert [leg for leg, _, _ in _events(_analyze(_walk(beyond, braked=False)))] == ["left"]


def test_the_position_floor_is_each_held_runs_own_range() -> None:
    """One integral per foot and reduceat over the runs give each run's range as its own integral
    would (the oracle: a loop over the runs), held runs reaching the log's end included."""
    from vsfs_cli.core.runs import runs

    rng = np.random.default_rng(1)
    for trial in range(20):
        n = 3000
        vel = rng.normal(size=(n, 2, 2))
        held = rng.random((n, 2)) < 0.995
        if trial % 2:
            held[-100:] = True
        want = []
        for j in range(2):
            starts, stops = runs(held[:, j])
            for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
                if b - a >= 50:
                    p = np.cumsum(vel[a:b, j], axis=0) * 1e-3
                    want.append(np.hypot(*np.ptp(p, axis=0)))
        assert position_floor(vel, held, 1e-3) == pytest.approx(float(np.median(want)), rel=1e-12)
