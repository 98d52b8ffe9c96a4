"""Contact: Schmitt trigger with hysteresis and debounce; support phases."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.core.contact import contact_states, debounce, foot_contact, single_support_starts, support_phase
from vsfs_cli.core.runs import hold_last, runs, schmitt
from vsfs_cli.model.signals import DOUBLE, FLIGHT, LEFT, RIGHT


def test_schmitt_trigger_hysteresis() -> None:
    fz = np.array([0, 30, 60, 45, 30, 21, 45, 50, 10, 0], dtype=float)
    #              off  .  on  hold hold off hold on  off off   (on ≥ 50, off < 25)
    np.testing.assert_array_equal(schmitt(fz, 50, 25), [0, 0, 1, 1, 1, 0, 0, 1, 0, 0])
    # an undecided start is judged against the mid level
    assert schmitt(np.array([40.0]), 50, 25)[0]
    assert not schmitt(np.array([35.0]), 50, 25)[0]
    forced = schmitt(np.array([60.0, 60, 60, 45]), 50, 25, force_off=np.array([False, True, False, False]))
    np.testing.assert_array_equal(forced, [1, 0, 1, 1])


def test_debounce_drops_short_runs_without_lag() -> None:
    s = np.zeros(40, dtype=bool)
    s[5:20] = True  # long: kept from its first row
    s[24:26] = True  # 2-row blip: dropped
    s[12:14] = False  # 2-row dropout: filled
    s[30:33] = True  # 3-row run at min 3: kept
    out = debounce(s, 3)
    expect = np.zeros(40, dtype=bool)
    expect[5:20] = True
    expect[30:33] = True
    np.testing.assert_array_equal(out, expect)
    chatter = np.array([1, 1, 1, 1, 0, 1, 0, 1, 0, 0, 0, 0], dtype=bool)  # alternating single rows
    np.testing.assert_array_equal(debounce(chatter, 3), [1] * 8 + [0] * 4)
    np.testing.assert_array_equal(debounce(s, 1), s)


def test_foot_contact_combines_trigger_and_debounce() -> None:
    fz = np.full(100, 500.0)
    fz[40:42] = 10.0  # 2 ms dip below off: bounce, not lift-off
    fz[70:] = 10.0  # lift-off
    c = foot_contact(fz, 50, 25, debounce_rows=5)
    assert c[:70].all()
    assert not c[70:].any()
    assert not foot_contact(fz, 50, 25, debounce_rows=1)[40]


def test_support_phases() -> None:
    left = np.array([500, 500, 0, 0, 500], dtype=float)
    right = np.array([500, 0, 500, 0, 0], dtype=float)
    contact = contact_states(left, right, 50, 25, 1)
    phase = support_phase(contact)
    np.testing.assert_array_equal(phase, [DOUBLE, LEFT, RIGHT, FLIGHT, LEFT])
    assert phase.dtype == np.int8
    np.testing.assert_array_equal(single_support_starts(phase), [1, 2, 4])
    np.testing.assert_array_equal(single_support_starts(np.array([LEFT, LEFT, DOUBLE], dtype=np.int8)), [])


def test_runs() -> None:
    starts, stops = runs(np.array([1, 1, 0, 1, 0, 0, 1], dtype=bool))
    np.testing.assert_array_equal(starts, [0, 3, 6])
    np.testing.assert_array_equal(stops, [2, 4, 7])


def _hold_last_by_index(decided: np.ndarray, value: np.ndarray, initial: bool) -> np.ndarray:
    """The running-index form hold_last replaced: row k takes value[max decided row <= k]."""
    idx = np.where(decided, np.arange(len(decided)), -1)
    np.maximum.accumulate(idx, out=idx)
    return np.where(idx >= 0, value[np.maximum(idx, 0)], initial).astype(bool)


@pytest.mark.parametrize("density", [0.0, 0.001, 0.3, 0.99, 1.0])
@pytest.mark.parametrize("initial", [False, True])
def test_hold_last_equals_the_running_index_form(density: float, initial: bool) -> None:
    rng = np.random.default_rng(int(density * 1000) + initial)
    for n, flip_rate in [(0, 0.5), (1, 0.5), (2, 0.5), (5000, 0.5), (5000, 0.002)]:
        decided = rng.random(n) < density
        value = np.cumsum(rng.random(n) < flip_rate) % 2 == 1  # runs, like a trigger's output
        got = hold_last(decided, value, initial)
        assert got.dtype == bool
        assert got.shape == (n,)
        np.testing.assert_array_equal(got, _hold_last_by_index(decided, value, initial))
