"""Foot contact from vertical force: Schmitt trigger plus debounce, and the support phase."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.core.runs import hold_last, runs, schmitt
from vsfs_cli.model.signals import DOUBLE, F64, FLIGHT, LEFT, RIGHT, Bool


def debounce(state: Bool, min_rows: int) -> Bool:
    """Drop state changes that do not last `min_rows` rows. (N,) -> (N,) bool.

    Offline and zero-lag: a run of equal values that lasts long enough is accepted from its first row;
    shorter runs (chatter) take the value of the latest accepted run (the first accepted one before it).
    """
    state = np.asarray(state, dtype=bool)
    if min_rows <= 1 or len(state) == 0:
        return state.copy()
    change = np.flatnonzero(state[1:] != state[:-1]) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [len(state)]])
    long_ = (stops - starts) >= min_rows
    if not long_.any():
        return state.copy()
    values = state[starts]
    first = bool(values[np.argmax(long_)])
    run_value = hold_last(long_, values, first)  # per run
    return np.repeat(run_value, stops - starts)


def foot_contact(fz: F64, on: float, off: float, debounce_rows: int) -> Bool:
    """One foot in contact: F_z (N,) through the Schmitt trigger (on ≥ `on`, off < `off`), debounced."""
    return debounce(schmitt(fz, on, off), debounce_rows)


def contact_states(left_fz: F64, right_fz: F64, on: float, off: float, debounce_rows: int) -> Bool:
    """Both feet: (N, 2) bool, columns [left, right]."""
    return np.column_stack(
        [foot_contact(left_fz, on, off, debounce_rows), foot_contact(right_fz, on, off, debounce_rows)]
    )


def support_phase(contact: Bool) -> NDArray[np.int8]:
    """Support phase per row from contact (N, 2): DOUBLE, LEFT, RIGHT or FLIGHT codes, (N,) int8."""
    left, right = contact[:, 0], contact[:, 1]
    phase = np.full(len(contact), FLIGHT, dtype=np.int8)
    phase[left & right] = DOUBLE
    phase[left & ~right] = LEFT
    phase[right & ~left] = RIGHT
    return phase


def single_support_starts(phase: NDArray[np.int8]) -> NDArray[np.intp]:
    """Rows where a single-support phase (LEFT or RIGHT) begins after another phase. (n,) indices."""
    single = (phase == LEFT) | (phase == RIGHT)
    starts, _ = runs(single)
    # a LEFT run directly followed by RIGHT (no double support between) is two single-support phases
    switch = np.flatnonzero(single[1:] & single[:-1] & (phase[1:] != phase[:-1])) + 1
    starts = np.union1d(starts, switch)
    return starts[starts > 0]  # row 0 is where the data start, not where a phase starts
