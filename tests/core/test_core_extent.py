"""Where a foot is on the ground for the fused events' extent (core/extent.py, core/fused.py): a foot
kicked off the ground whose sensor still reads its inertia, a loaded foot bouncing on its sole, a
sliding foot that lifts a little, a landing. Small synthetic signals with a known answer."""

from __future__ import annotations

import numpy as np

from vsfs_cli.core.extent import (
    BAND_SHARE,
    MIN_HELD_ROWS,
    lifted,
    on_ground,
    rising,
    vertical_band,
    vertically_still,
)
from vsfs_cli.core.fused import _describe, _score_events
from vsfs_cli.model.params import DetectParams
from vsfs_cli.model.signals import Signals, SlipEvent

T0 = 10**18
K = 5.0
SD = 0.003  # m/s, the velocity estimate's sigma per axis
BAND = 0.05  # m/s, how fast held feet move vertically
FORCE_SD = 0.5  # N
W = 600.0  # N, the robot's weight


def _kick(n: int = 100, up: slice = slice(60, 70)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A touch run of n rows: loaded at 0.6 W, a kick (3.5 W) at the first row of `up`, then the sensor
    reading the flying foot's inertia, halving every 2 rows; the contact point rising at 0.2 m/s over
    `up`."""
    touch = np.ones(n, dtype=bool)
    fz = np.full(n, 0.6 * W)
    fz[up.start] = 3.5 * W
    fz[up.start + 1 :] = 0.6 * W * 0.5 ** (np.arange(n - up.start - 1) / 2)
    vz = np.zeros(n)
    vz[up] = 0.2
    return touch, vz, fz


SMEAR = 5  # rows the velocity estimate spreads a change over either side


def _ground(touch: np.ndarray, vz: np.ndarray, fz: np.ndarray, band: float = BAND) -> np.ndarray:
    return on_ground(touch, vz, fz, W, SMEAR, band, np.full(len(vz), SD), FORCE_SD, K)


def test_the_vertical_band_is_how_fast_held_feet_move_vertically() -> None:
    """All but the fastest BAND_SHARE of the held rows' |vz|, both feet; NaN on too few held rows."""
    rng = np.random.default_rng(3)
    vz = rng.uniform(-0.04, 0.04, (4000, 2))
    vz[::2, 1] = 5.0  # the right foot's odd rows are no held rows: not counted
    held = np.ones((4000, 2), dtype=bool)
    held[::2, 1] = False
    band = vertical_band(vz, held)
    assert 0.039 < band <= 0.04
    assert band == np.quantile(np.abs(vz[held]), 1 - BAND_SHARE)
    few = np.zeros((4000, 2), dtype=bool)
    few[: MIN_HELD_ROWS - 1, 0] = True
    assert np.isnan(vertical_band(vz, few))


def test_a_foot_is_vertically_still_within_the_band_or_its_own_noise() -> None:
    """Still: |vz| within the band either way, or within K of the row's own sigma; none without a band."""
    vz = np.array([0.04, -0.05, 0.06, -0.2, 0.2, np.nan])
    sd = np.array([SD, SD, SD, SD, 0.05, SD])  # the fifth row's own sigma: 0.2 is within K of it
    np.testing.assert_array_equal(vertically_still(vz, BAND, sd, K), [True, True, False, False, True, False])
    assert not vertically_still(vz, float("nan"), sd, K).any()


def test_a_foot_rises_above_the_band_and_its_own_noise_only_in_touch() -> None:
    vz = np.array([0.2, 0.04, 0.2, -0.3, 0.2])
    touch = np.array([True, True, False, True, True])
    sd = np.array([SD, SD, SD, SD, 0.05])  # the last row's own sigma: 0.2 is within 5 of it
    assert rising(vz, touch, BAND, sd, K).tolist() == [True, False, False, False, False]
    assert not rising(vz, touch, float("nan"), sd, K).any()  # no band measured: no rule


def test_a_foot_kicked_off_the_ground_is_off_from_its_rise_to_the_end_of_its_touch() -> None:
    """The sensor reads the flying foot's inertia to the touch run's end: those rows are no ground."""
    touch, vz, fz = _kick()
    ground = _ground(touch, vz, fz)
    assert ground[:60].all()
    assert not ground[60:].any()


def test_a_loaded_foot_bouncing_on_its_sole_keeps_its_rows() -> None:
    """The contact point rises as fast, but the load rises again before the touch ends: the ground
    pushed back, the foot never left."""
    touch, vz, fz = _kick()
    fz[80:] = 0.4 * W
    assert _ground(touch, vz, fz).all()
    # a rise of the load within the F/T noise is no push: still off
    touch, vz, fz = _kick()
    fz[80] += 0.5 * K * FORCE_SD
    assert not _ground(touch, vz, fz)[60:].any()


def test_a_foot_its_leg_lifts_without_a_kick_keeps_its_rows() -> None:
    """The same rise and fall of the load, but no load above the weight within SMEAR rows of the rise:
    the leg lifts the foot, the sensor reads the ground's falling force (the touch mask follows it).
    A kick SMEAR rows before the rise (the estimate's rise smeared ahead of it) still counts."""
    touch, vz, fz = _kick()
    fz[60] = 0.6 * W
    assert _ground(touch, vz, fz).all()
    fz[60 - SMEAR] = 1.2 * W
    assert not _ground(touch, vz, fz)[60:].any()
    fz[60 - SMEAR], fz[60 - SMEAR - 1] = 0.6 * W, 1.2 * W
    assert _ground(touch, vz, fz).all()


def test_a_sliding_foot_that_lifts_a_little_or_lands_keeps_its_rows() -> None:
    """Rising within the held feet's band (a foot rolling, lifting its heel as it slides) or coming down
    fast (a landing) is no lift-off, whatever the load does."""
    touch, vz, fz = _kick()
    vz[60:70] = 0.9 * BAND
    assert _ground(touch, vz, fz).all()
    vz[60:70] = -0.3
    assert _ground(touch, vz, fz).all()


def _impact(push_rows: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A skidding foot (0.3 W) whose contact point the estimate sees rise over rows 52..58, just before
    it hits the floor at row 60 (3.5 W for `push_rows` rows: the estimate's rise smeared ahead of the
    impact, or the kinematics leading the F/T), then bounces off: the sensor rings down with the
    foot's inertia, halving every 2 rows, to the touch run's end at row 100."""
    touch, vz, fz = _kick(up=slice(60, 60 + push_rows))
    fz[:60] = 0.3 * W
    fz[60 : 60 + push_rows] = 3.5 * W
    vz[:] = 0.0
    vz[52:59] = 0.2
    return touch, vz, fz


def test_a_foot_bouncing_off_an_impact_is_off_from_the_row_after_it() -> None:
    """The load only falls after the impact, the contact point having risen out of the band within
    SMEAR rows of it: in the air from row 61 to the touch's end; the skid up to the impact is kept."""
    touch, vz, fz = _impact()
    ground = _ground(touch, vz, fz)
    assert ground[:61].all()
    assert not ground[61:].any()
    # the ground pushing back before the touch ends (a foot bouncing on its sole, loaded): kept
    fz[80:] = 0.4 * W
    assert _ground(touch, vz, fz).all()
    # no rise out of the band: no flight seen, whatever the load does
    touch, vz, fz = _impact()
    vz[52:59] = 0.9 * BAND
    assert _ground(touch, vz, fz).all()


def test_a_load_above_the_weight_for_longer_than_the_velocity_window_is_no_impact() -> None:
    """A push carrying 3.5 W over 2 SMEAR + 2 rows is the ground's, resolved by the kinematics: the
    rows after it are kept; over 2 SMEAR + 1 rows it is still an impulse, the flight from the row after
    its peak (its first row here)."""
    touch, vz, fz = _impact(push_rows=2 * SMEAR + 2)
    assert _ground(touch, vz, fz).all()
    touch, vz, fz = _impact(push_rows=2 * SMEAR + 1)
    ground = _ground(touch, vz, fz)
    assert ground[:61].all()
    assert not ground[61:].any()


def test_lifted_ends_with_each_touch_run() -> None:
    """Two touch runs; a kick in the first: the second run, after the swing, is on the ground again."""
    touch = np.ones(50, dtype=bool)
    touch[20:30] = False
    up = np.zeros(50, dtype=bool)
    up[10:12] = True
    fz = np.where(np.arange(50) < 12, 300.0, 10.0)
    fz[30:] = 300.0
    kick = np.zeros(50, dtype=bool)
    kick[10] = True
    off = lifted(up, touch, fz, kick, FORCE_SD, K)
    assert np.flatnonzero(off).tolist() == list(range(10, 20))
    assert not lifted(up, touch, fz, np.zeros(50, dtype=bool), FORCE_SD, K).any()  # no kick


def _signals(n: int) -> Signals:
    zeros3 = np.zeros((n, 3))
    return Signals(
        T0 + np.arange(n, dtype=np.int64) * 1_000_000, zeros3, None, zeros3, zeros3, np.zeros((n, 2))
    )


def test_an_event_ends_where_the_foot_leaves_the_ground_and_takes_its_peak_there() -> None:
    """A slide at 0.2 m/s over rows 20..60 of a touch run to row 100, kicked off at row 60 and flying at
    0.8 m/s while the sensor reads its inertia: the event ends at row 59, its peak speed and distance
    are the slide's. The same event described over every row would take the flight's 0.8 m/s."""
    n = 140
    touch, vz, fz = _kick(n=100)
    touch = np.concatenate([touch, np.zeros(n - 100, dtype=bool)])
    vz, fz = np.concatenate([vz, np.zeros(n - 100)]), np.concatenate([fz, np.zeros(n - 100)])
    ground = _ground(touch, vz, fz)
    speed = np.zeros(n)
    speed[20:60] = 0.2
    speed[60:100] = 0.8
    score = np.where((speed > 0) & touch, 0.99, 0.0)
    vel = np.zeros((n, 2, 2))
    vel[:, 0, 0] = speed
    both = np.column_stack([speed, np.zeros(n)])
    sig = _signals(n)
    masks = np.column_stack([ground, np.zeros(n, dtype=bool)])
    events, _ = _score_events(
        sig,
        np.column_stack([score, np.zeros(n)]),
        masks,
        [np.zeros(n), np.zeros(n)],
        (vel, both, both / SD),
        [np.full(n, np.nan), np.full(n, np.nan)],
        DetectParams(detector="fused"),
        ([np.zeros((n, 3)), np.zeros((n, 3))], float("nan")),
    )
    assert [((e.start_ns - T0) // 1_000_000, (e.end_ns - T0) // 1_000_000) for e in events] == [(20, 59)]
    phase, heading = np.zeros(n, dtype=np.int64), np.zeros(n)
    ev = _describe(events[0], sig, vel, both, phase, heading, masks)
    assert ev.peak_speed_mps == 0.2
    assert abs(ev.distance_m - 40 * 0.2e-3) < 1e-12
    # an event joined over the flight (rows 20..119) counts only its rows on the ground
    joined = SlipEvent("left", T0 + 20_000_000, T0 + 119_000_000, 0.0)
    assert _describe(joined, sig, vel, both, phase, heading, masks).peak_speed_mps == 0.2
    assert _describe(joined, sig, vel, both, phase, heading).peak_speed_mps == 0.8
