"""align/lag.py's `cross_lag` as correlations of whole columns, pinned to the shift-by-shift loop it
replaced (tests/align/lag_reference.py): the same shift and peak, to rounding, wherever the weighted
rows lie (inside the array, or reaching its ends where the shifts compare fewer rows)."""

from __future__ import annotations

import lag_reference
import numpy as np
import pytest
from test_tf_lag import _walk

from vsfs_cli.align import lag
from vsfs_cli.align.lag import cross_lag, estimate_lag


def _signals(n: int, true_shift: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """a (n, 2) smooth noise, b(t) = a(t + true_shift) plus noise."""
    rng = np.random.default_rng(seed)
    raw = np.cumsum(rng.normal(size=(n + 200, 2)), axis=0)
    smooth = np.stack([np.convolve(raw[:, d], np.ones(15) / 15, "same") for d in range(2)], axis=1)
    a = smooth[100 : 100 + n]
    b = smooth[100 + true_shift : 100 + true_shift + n] + rng.normal(0, 0.3, (n, 2))
    return a, b


@pytest.mark.parametrize(("true_shift", "support"), [(7, "inside"), (-12, "inside"), (3, "all"), (0, "ends")])
def test_the_shift_and_peak_are_the_loops(true_shift: int, support: str) -> None:
    n, m = 2100, 50
    a, b = _signals(n, true_shift, seed=abs(true_shift) + len(support))
    weight = np.random.default_rng(1).uniform(0.0, 1.0, n)
    if support == "inside":  # as estimate_lag weighs a chunk: zero over the search's reach each side
        weight[:m], weight[-m:] = 0.0, 0.0
    elif support == "ends":  # only rows next to the array's ends count: the overlap then matters
        weight[200:-200] = 0.0
    got, want = cross_lag(a, b, weight, m), lag_reference.cross_lag(a, b, weight, m)
    assert got == pytest.approx(want, rel=1e-9, abs=1e-9)
    if support != "ends":
        assert got[0] == pytest.approx(true_shift, abs=0.5)  # and it is the lag the signals have


def test_no_peak_inside_the_search_is_nan_as_in_the_loop() -> None:
    a, b = _signals(600, 40, seed=3)  # the true shift beyond a 10-row search: the edge wins
    weight = np.ones(600)
    got, want = cross_lag(a, b, weight, 10), lag_reference.cross_lag(a, b, weight, 10)
    assert np.isnan(got[0])
    assert np.isnan(want[0])
    assert got[1] == pytest.approx(want[1], rel=1e-12)


@pytest.mark.parametrize("n", [1, 3, 30])
def test_arrays_shorter_than_the_search_give_the_loops_answer(n: int) -> None:
    a, b = _signals(n, 0, seed=n)
    weight = np.ones(n)
    got, want = cross_lag(a, b, weight, 50), lag_reference.cross_lag(a, b, weight, 50)
    assert np.isnan(got[0]) == np.isnan(want[0])
    assert np.isnan(got[1]) == np.isnan(want[1])
    if not np.isnan(got[1]):
        assert got[1] == pytest.approx(want[1], rel=1e-12)


def test_weights_all_zero_give_no_estimate() -> None:
    a, b = _signals(500, 0, seed=5)
    assert all(np.isnan(cross_lag(a, b, np.zeros(500), 20)))
    assert all(np.isnan(lag_reference.cross_lag(a, b, np.zeros(500), 20)))


@pytest.mark.parametrize("lag_ms", [8.0, -5.0, 0.0])
def test_estimate_lag_finds_what_it_found_with_the_loop(
    lag_ms: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    stamps, acc, quat, kin, load = _walk(lag_ms / 1e3)
    got = estimate_lag(stamps, (), acc, quat, None, kin, load)
    monkeypatch.setattr(lag, "cross_lag", lag_reference.cross_lag)
    want = estimate_lag(stamps, (), acc, quat, None, kin, load)
    assert got.applied == want.applied
    assert got.lag_s == pytest.approx(want.lag_s, rel=1e-9, abs=1e-12)
    assert got.correlation == pytest.approx(want.correlation, rel=1e-9)
