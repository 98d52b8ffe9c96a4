# ruff: noqa: RUF002  (the maths is written as maths: sigma)
"""The fused detector's event edges (core/fused.py) where a slide is at the limit of its evidence: a toe
that bounces off the ground as the foot lifts off, a slide whose speed estimate drops into the noise
band while the traction stays at the kinetic level, and a creep whose score hovers at the release
level. Small arrays with a known answer, through the functions that decide."""

from __future__ import annotations

import numpy as np

from vsfs_cli.core.extent import level_across, vertically_still
from vsfs_cli.core.fused import NOISE_SPEED, _score_events, _touching, _travel_out_of_noise
from vsfs_cli.model.params import DetectParams
from vsfs_cli.model.signals import Signals

T0 = 10**18
DETECT = DetectParams(detector="fused")
SD = 0.003  # m/s, the speed estimate's standard deviation per axis


def _signals(n: int) -> Signals:
    zeros3 = np.zeros((n, 3))
    return Signals(
        T0 + np.arange(n, dtype=np.int64) * 1_000_000, zeros3, None, zeros3, zeros3, np.zeros((n, 2))
    )


def _events(speed: np.ndarray, score: np.ndarray, traction: np.ndarray) -> list[tuple[float, float]]:
    """(start s, end s) of the left foot's events; the foot touches the ground on every row, the right
    one never slips."""
    n = len(speed)
    both = np.column_stack([speed, np.zeros(n)])
    vel = np.zeros((n, 2, 2))
    vel[:, 0, 0] = speed  # the left foot slides along x
    events, _ = _score_events(
        _signals(n),
        np.column_stack([score, np.zeros(n)]),
        np.ones((n, 2), dtype=bool),
        [np.zeros(n), np.zeros(n)],
        (vel, both, both / SD),
        [traction, np.full(n, np.nan)],
        DETECT,
        ([np.zeros((n, 3)), np.zeros((n, 3))], float("nan")),  # the kinematics' reach not measured
    )
    return [((e.start_ns - T0) / 1e9, (e.end_ns - T0) / 1e9) for e in events if e.leg == "left"]


def test_a_toe_that_bounces_off_as_it_lifts_off_still_touches() -> None:
    """A stance to row 100, then the toe dragging with a light load, off the ground for 2 rows (under
    the 5-row contact debounce), dragging again to row 120: all of it touches. A light run 30 rows
    later is the swinging foot's own inertia on the sensor."""
    n = 200
    contact = np.zeros(n, dtype=bool)
    contact[:100] = True
    light = np.zeros(n, dtype=bool)
    light[100:110] = light[112:120] = light[150:160] = True
    touch = _touching(light, contact, bounce=5)
    assert touch[:120].all()
    assert not touch[120:].any()
    assert not _touching(light, contact, bounce=2)[110:].any()  # a gap of the debounce's length ends it
    # vertically still, 30 rows after the touch ends is no longer the label's one slip
    assert not _touching(light, contact, bounce=5, near=30, flat=np.ones(n, dtype=bool))[120:].any()


def test_a_toe_that_touches_again_just_after_lift_off_or_before_landing_touches() -> None:
    """A stance to row 100 and another from row 300. The toe touches again, lightly, at rows 120–126
    and 130–133 (20 rows after lift-off, the second chained to the first), and before the landing at
    270–276: with its contact point vertically still, those rows touch. Not: the same load at 112–116
    while the contact point rises (the swing foot's inertia as the leg jerks it), nor at 200–206, far
    from either stance, nor anything without `near` (the contact runs' own light rows only)."""
    n = 400
    contact = np.zeros(n, dtype=bool)
    contact[:100] = contact[300:] = True
    light = np.zeros(n, dtype=bool)
    light[112:117] = light[120:127] = light[130:134] = light[200:207] = light[270:277] = True
    flat = np.ones(n, dtype=bool)
    flat[112:117] = False
    touch = _touching(light, contact, bounce=5, near=30, flat=flat)
    expected = contact.copy()
    expected[120:127] = expected[130:134] = expected[270:277] = True
    np.testing.assert_array_equal(touch, expected)
    np.testing.assert_array_equal(_touching(light, contact, bounce=5), contact)


def test_a_slide_that_ends_on_the_toe_after_lift_off_ends_there() -> None:
    """The foot slides at 20 cm/s through its lift-off (row 100) and on in the air; its toe touches
    the ground again at rows 120–126 still sliding (a 20 ms drag, as on ice): the event runs to the
    toe's last touching row. Without the toe's touch the slide's 20 rows on the ground last 19 ms,
    under min_slip_duration: it is missed."""
    n = 300
    contact = np.zeros(n, dtype=bool)
    contact[:100] = True
    light = np.zeros(n, dtype=bool)
    light[120:127] = True
    speed = np.zeros(n)
    speed[80:140] = 0.2
    both = np.column_stack([speed, np.zeros(n)])
    vel = np.zeros((n, 2, 2))
    vel[:, 0, 0] = speed

    def events(touch: np.ndarray) -> list[tuple[float, float]]:
        ground = np.column_stack([touch, np.zeros(n, dtype=bool)])
        score = np.where(ground & (both > 0), 0.99, 0.02)
        found, _ = _score_events(
            _signals(n), score, ground, [np.zeros(n), np.zeros(n)], (vel, both, both / SD),
            [np.full(n, np.nan), np.full(n, np.nan)], DETECT,
            ([np.zeros((n, 3)), np.zeros((n, 3))], float("nan")),
        )  # fmt: skip
        return [((e.start_ns - T0) / 1e9, (e.end_ns - T0) / 1e9) for e in found if e.leg == "left"]

    flat = np.ones(n, dtype=bool)
    assert events(_touching(light, contact, 5, near=30, flat=flat)) == [(0.08, 0.126)]
    assert events(_touching(light, contact, 5)) == []  # the lift-off's 20 rows alone: shorter than a slip


def test_a_slide_the_speed_estimate_loses_at_the_kinetic_level_is_one_event() -> None:
    """Two 100-row slides at 5 cm/s with 100 rows between where the estimate sees 0.5 cm/s (inside its
    noise band) while the traction stays at the slides' kinetic level 0.05 but for a 10-row dip to
    0.035: Coulomb friction holds a foot there only while it slides, so one slide from its start."""
    n = 600
    speed = np.zeros(n)
    speed[100:200] = speed[300:400] = 0.05
    speed[200:300] = 0.005
    score = np.where(speed >= 0.05, 0.99, 0.02)
    traction = np.full(n, 0.02)
    traction[100:400] = 0.05
    traction[200:300] = 0.046
    traction[240:250] = 0.035
    assert _events(speed, score, traction) == [(0.1, 0.399)]


def test_a_foot_seen_holding_off_its_limit_between_two_slides_gives_two_events() -> None:
    """The same two slides, the traction falling to 0.02 for 50 of the rows between: the foot held."""
    n = 600
    speed = np.zeros(n)
    speed[100:200] = speed[300:400] = 0.05
    speed[200:300] = 0.005
    score = np.where(speed >= 0.05, 0.99, 0.02)
    traction = np.full(n, 0.02)
    traction[100:400] = 0.05
    traction[220:270] = 0.02
    assert _events(speed, score, traction) == [(0.1, 0.199), (0.3, 0.399)]


def test_pieces_of_noise_at_the_friction_limit_are_no_slide() -> None:
    """Two 25-row blips at 4 cm/s (1 mm each, under the 2 mm a slip travels) with a still gap between
    at the blips' traction: joining them would make a slide of pieces that are none."""
    n = 400
    speed = np.zeros(n)
    speed[100:125] = speed[200:225] = 0.04
    score = np.where(speed > 0, 0.99, 0.02)
    traction = np.full(n, 0.05)
    traction[150:160] = 0.035  # not at the limit on every row between: the whole-gap test fails
    assert _events(speed, score, traction) == []


def test_a_creep_whose_score_hovers_at_the_release_level_is_decided_by_its_motion() -> None:
    """2.5 cm/s for 120 rows (3 mm, eight deviations of the estimate): the score is sure for its first
    30 rows and then hovers around the release level (0.12), just above it in one log, just below in
    the other (a bounded nudge of the VSFS evidence, as two TF layouts of one recording give). The
    decision is the motion's: the same event in both."""
    n = 400
    speed = np.zeros(n)
    speed[100:220] = 0.025
    traction = np.full(n, 0.05)
    above, below = np.full(n, 0.02), np.full(n, 0.02)
    above[100:130] = below[100:130] = 0.9
    above[130:220], below[130:220] = 0.13, 0.10
    assert _events(speed, above, traction) == _events(speed, below, traction) == [(0.1, 0.219)]


def test_a_still_foots_noise_travels_almost_nothing_beyond_its_own_mean() -> None:
    """A still foot's estimated speed is Rayleigh (σ per axis): its raw sum over a second is 1.25 σ·s,
    its travel beyond the noise's mean speed a fifth of that (√(2π)·Q(1.25) / 1.25 = 21 %); a slide at
    10 σ keeps 87 % of its distance."""
    rng = np.random.default_rng(3)
    noise = np.hypot(*rng.normal(0.0, SD, (2, 1000)))
    touch = np.ones(1000, dtype=bool)
    still = _travel_out_of_noise(noise, noise / SD, touch).sum()
    assert 0.17 * noise.sum() < still < 0.25 * noise.sum()
    slide = np.full(1000, 10 * SD)
    np.testing.assert_allclose(_travel_out_of_noise(slide, slide / SD, touch), slide * (1 - NOISE_SPEED / 10))
    assert not _travel_out_of_noise(slide, slide / SD, ~touch).any()  # off the ground: no slip distance


def test_a_foot_that_reads_light_in_the_air_before_it_lands_does_not_touch() -> None:
    """A stance to row 100 and a landing at row 300. At 270–276 the sensor reads the swing foot's
    inertia (the leg slowing it to land) while its contact point looks vertically still; from 277 the
    foot comes down at 0.2 m/s onto the ground (the contact point 4.6 mm lower at the landing): it was
    in the air, not touching. The toe's touch after the lift-off (120–126: it rises 10 rows at 0.1 m/s
    and comes down as fast onto the floor's height) still touches."""
    n = 400
    contact = np.zeros(n, dtype=bool)
    contact[:100] = contact[300:] = True
    light = np.zeros(n, dtype=bool)
    light[120:127] = light[270:277] = True
    vz = np.zeros(n)
    vz[100:110], vz[110:120] = 0.1, -0.1  # off the floor and back onto it before the toe's touch
    vz[277:300] = -0.2  # coming down onto the floor after the light rows
    flat = vertically_still(vz, 0.04, np.full(n, 0.003), 3.0)
    assert flat[270:277].all()
    assert not flat[277:300].any()
    level = level_across(vz, 0.04, np.full(n, 0.003), 3.0)
    touch = _touching(light, contact, bounce=5, near=30, flat=flat, level=level)
    expected = contact.copy()
    expected[120:127] = True
    np.testing.assert_array_equal(touch, expected)
    # without the height across the gap the flight's rows joined the landing (as before)
    assert _touching(light, contact, bounce=5, near=30, flat=flat)[270:277].all()
