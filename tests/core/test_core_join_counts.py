"""core/fused.py `_join` with every gap's still and off-the-ground rows counted at once against its
form with a sum per gap (kept here as the oracle): the same joined mask on random masks and levels."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.core import fused
from vsfs_cli.core.runs import runs


def _join_per_gap(on, gap, contact, still, at_limit, share):  # type: ignore[no-untyped-def]
    out = on.copy()
    starts, stops = runs(on)
    bounce = round(fused.STANCE_GAP_S / fused.JOIN_GAP_S * gap)
    for k in range(len(starts) - 1):
        g0, g1 = int(stops[k]), int(starts[k + 1])
        unseen = int(still[g0:g1].sum()) < gap and int((~contact[g0:g1]).sum()) < bounce
        if (
            g1 - g0 < gap
            or unseen
            or fused._held_at_limit(at_limit, contact, (starts[k], g0), (g1, stops[k + 1]), share)
        ):
            out[g0:g1] = True
    return out


@pytest.mark.parametrize("seed", range(6))
def test_join_counts_every_gap_at_once_as_the_per_gap_sums(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 4000
    on = rng.random(n) < (0.02 if seed % 2 else 0.3)
    on = np.repeat(on[::8], 8)[:n]  # runs of several rows, gaps of every length
    contact = np.repeat(rng.random(n // 40) < 0.8, 40)
    still = rng.random(n) < 0.6
    level = rng.uniform(0.1, 0.6, n) if seed % 3 else np.full(n, 0.5)  # flat: held at the limit
    at_limit = np.where(contact & (rng.random(n) < (0.9 if seed % 3 else 0.999)), level, np.nan)
    for gap in (1, 5, 30):
        got = fused._join(on, gap, contact, still, at_limit, 0.7)
        want = _join_per_gap(on, gap, contact, still, at_limit, 0.7)
        np.testing.assert_array_equal(got, want)
    none, one = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    one[10:20] = True
    for mask in (none, one):
        np.testing.assert_array_equal(fused._join(mask, 5, contact, still, at_limit, 0.7), mask)
