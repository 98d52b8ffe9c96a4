"""Vectorized building blocks for per-row state machines: runs of equal values, a Schmitt trigger."""

from __future__ import annotations

import numpy as np

from vsfs_cli.model.signals import F64, I64, Bool


def runs(mask: Bool) -> tuple[I64, I64]:
    """[start, stop) row ranges of the True runs of mask (N,). -> (starts, stops), each (n_runs,)."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return edges[0::2], edges[1::2]


def hold_last(decided: Bool, value: Bool, initial: bool) -> Bool:
    """Each row takes `value` at the latest row (≤ it) where `decided`, `initial` before the first one.

    The vectorized form of a latch: "set" and "reset" rows decide, all others hold. (N,) -> (N,).
    Built from the rows where the held value changes (few in a real signal: a trigger flips at steps
    and slips, not every row), not from a running index per row: ~5x faster on contact and slip.
    """
    n = len(decided)
    rows = np.flatnonzero(decided)
    if len(rows) == 0:
        return np.full(n, bool(initial))
    vals = np.asarray(value, dtype=bool)[rows]
    flips = np.flatnonzero(vals[1:] != vals[:-1]) + 1  # decided rows (index into rows) that change it
    firsts = np.concatenate(([0], flips))  # the first decided row of each held run
    held = np.concatenate(([bool(initial)], vals[firsts]))  # before the first decided row: initial
    bounds = np.concatenate(([0], rows[firsts], [n]))
    out: Bool = np.repeat(held, np.diff(bounds))
    return out


def schmitt(
    x: F64, on: float, off: float, initial: bool | None = None, force_off: Bool | None = None
) -> Bool:
    """Schmitt trigger: turns on where x ≥ on, off where x < off, else holds. (N,) -> (N,) bool.

    force_off (N,): rows that are off whatever x is (and reset the latch). initial: the state before
    the first decisive row; None: x[0] against the mid level.
    """
    x = np.asarray(x, dtype=float)
    if not on >= off:
        raise ValueError(f"Schmitt trigger needs on ≥ off, got on={on}, off={off}")
    set_ = x >= on
    reset = x < off
    if force_off is not None:
        set_ &= ~force_off
        reset |= force_off
    if initial is None:
        initial = bool(len(x)) and bool(x[0] >= 0.5 * (on + off))
    return hold_last(set_ | reset, set_, initial)
