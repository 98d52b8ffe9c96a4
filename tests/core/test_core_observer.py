"""Disturbance observer: exact low-pass, and recovery of a CoM offset the filter cannot see."""

from __future__ import annotations

import numpy as np
from core_gait import ZC, T, lipm_stable, lipm_sway

from vsfs_cli.core.kalman import States, filter_fast
from vsfs_cli.core.observer import lowpass, observe, zmp_error


def test_lowpass_is_the_exact_first_order_step_response() -> None:
    tau = 0.2
    x = np.ones(2000)
    x[0] = 0.0  # at rest on 0, then a unit step
    y = lowpass(x, tau, T)
    k = np.arange(2000)
    np.testing.assert_allclose(y, 1.0 - np.exp(-k * T / tau), atol=1e-12)
    np.testing.assert_allclose(lowpass(np.full((50, 2), 3.0), tau, T), 3.0)  # starts in steady state


def test_zmp_error_is_eq6_one_step_late() -> None:
    s = States(
        c=np.array([1.0, 2.0, 3.0]),
        cd=np.zeros(3),
        cdd=np.array([0.5, 1.0, 2.0]),
        pf=np.array([0.1, 0.2, 0.3]),
    )
    zc_g = ZC / 9.806
    e = -s.c + s.pf + zc_g * s.cdd
    np.testing.assert_allclose(zmp_error(s, ZC), [e[0], e[0], e[1]])


def test_observer_recovers_the_com_offset() -> None:
    t = np.arange(7000) * T
    for c, _, cdd, p in (lipm_stable(t, 0.02, 0.3, 0.03), lipm_sway(t, 0.05, 0.5)):
        # x0 puts the CoM on the ZMP; the truth is 3–5 cm away, and c is not observable from c̈
        rng = np.random.default_rng(2)
        s = filter_fast(p, cdd + rng.normal(0, 0.005, len(t)), T, ZC, 1e-10, 1e-4)
        o = observe(s, ZC, T, tau1=1.0, tau2=0.05)
        late = t > 5.0  # five τ1
        assert np.min(np.abs(s.c - c)[late]) > 0.02  # the filter alone keeps the offset
        assert np.max(np.abs(o.com - c)[late]) < 0.001  # ĉ = c + Δc converges to the truth
        np.testing.assert_allclose(o.com_offset[late], (c - s.c)[late], atol=0.001)
        # a consistent LIPM signal has no external force once the offset has settled
        assert np.max(np.abs(o.acc_error[late])) < 0.05


def test_acceleration_error_is_the_band_pass_of_the_zmp_error() -> None:
    """Known answer: a ZMP error step of 1 cm gives Δc = 0.01(1 − e^{−t/τ1}) and
    Δc̈ = (g/z_c)·0.01·(e^{−t/τ1} − e^{−t/τ2}), t from the step (eq. 6 puts it one row late)."""
    n, k0, tau1, tau2 = 3000, 100, 1.0, 0.05
    pf = np.where(np.arange(n) >= k0, 0.01, 0.0)
    s = States(c=np.zeros(n), cd=np.zeros(n), cdd=np.zeros(n), pf=pf)
    o = observe(s, ZC, T, tau1, tau2)
    t = (np.arange(n) - k0) * T  # p_err steps at row k0 + 1, i.e. the filters see it from t = T
    after = t >= T
    np.testing.assert_allclose(o.com_offset[after], 0.01 * (1 - np.exp(-t[after] / tau1)), atol=1e-12)
    np.testing.assert_allclose(
        o.acc_error[after],
        9.806 / ZC * 0.01 * (np.exp(-t[after] / tau1) - np.exp(-t[after] / tau2)),
        atol=1e-12,
    )
    assert np.all(o.acc_error[~after] == 0)
    assert np.all(o.com_offset[~after] == 0)
