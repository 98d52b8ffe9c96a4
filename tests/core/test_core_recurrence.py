"""core.recurrence (the modal and blocked solvers that replaced scipy's lfilter) against the plain loop."""

import numpy as np
import pytest
from scipy.signal import lfilter  # type: ignore[import-untyped]

from vsfs_cli.core.recurrence import blocked_recurrence, first_order, linear_recurrence


def loop(F: np.ndarray, v: np.ndarray, y0: np.ndarray) -> np.ndarray:
    out, y = np.empty_like(v), y0
    for k in range(len(v)):
        y = F @ y + v[k]
        out[k] = y
    return out


@pytest.mark.parametrize("n", [0, 1, 7, 64, 65, 4096, 4097, 70_001])
@pytest.mark.parametrize("block", [4, 64])
def test_matches_the_loop(n: int, block: int) -> None:
    rng = np.random.default_rng(n)
    F = np.array([[0.99997057, -0.00140103], [0.01216292, 0.99228428]])  # the filter's closed loop
    v, y0 = rng.normal(size=(n, 2)), rng.normal(size=2)
    ref = loop(F, v, y0)
    got = blocked_recurrence(F, v, y0, block) if block == 4 else linear_recurrence(F, v, y0)
    assert got.shape == (n, 2)
    scale = max(1.0, float(np.max(np.abs(ref)))) if n else 1.0
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * scale)


def test_first_order_equals_lfilter() -> None:
    x = np.random.default_rng(1).normal(size=(100_003, 3))
    for a in (0.999, 0.98):
        ref, _ = lfilter([1 - a], [1, -a], x, axis=0, zi=a * x[:1])
        np.testing.assert_allclose(first_order(x, a, 1 - a, x[0]), ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(first_order(x[:, 0], a, 1 - a, x[0, 0]), ref[:, 0], rtol=0, atol=1e-13)


@pytest.mark.parametrize(
    "F",
    [
        [[0.9, 0.05], [0.0, -0.5]],  # real modes, one negative
        [[0.98, 1.0], [0.0, 0.98]],  # defective (a Jordan block): the blocked products are used
        [[0.0, 0.0], [0.3, 0.0]],  # λ = 0
    ],
)
def test_modes_real_and_fallback(F: list[list[float]]) -> None:
    rng = np.random.default_rng(2)
    Fa, v, y0 = np.array(F), rng.normal(size=(40_003, 2)), rng.normal(size=2)
    ref = loop(Fa, v, y0)
    np.testing.assert_allclose(linear_recurrence(Fa, v, y0), ref, rtol=0, atol=1e-11 * np.max(np.abs(ref)))
