"""The Kalman filter of eq. (7): the fast path against the plain loop, the gain sequence against the
DARE, and the LIPM's exact solutions."""

from __future__ import annotations

import kalman_reference as oracle
import numpy as np
import pytest
from core_gait import ZC, T, W, gait, lipm_stable, lipm_sway
from scipy.linalg import solve_discrete_are

from vsfs_cli.core import kalman as kf

Q, R = 1e-10, 1e-4


def _signal(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A realistic input: LIPM gait (sway, steps, surge) with IMU noise and ZMP noise, (n, 2) each."""
    g = gait(duration=n * T, acc_noise=0.02, seed=seed)
    rng = np.random.default_rng(seed + 1)
    zmp = g.sig.zmp + rng.normal(0, 0.002, g.sig.zmp.shape)
    return zmp, g.sig.imu_acc[:, :2]  # yaw = 0, no tilt: IMU x, y are world x, y


def _assert_states_close(fast: kf.States, ref: kf.States, rel: float = 1e-9) -> None:
    for name in kf.States._fields:
        a, b = getattr(fast, name), getattr(ref, name)
        scale = np.max(np.abs(b))
        assert np.max(np.abs(a - b)) <= rel * scale, name


@pytest.mark.parametrize("axis", [0, 1])
def test_fast_matches_reference_to_1e9(axis: int) -> None:
    n = 30_000  # several times the ~6.7k-step gain transient, so the lfilter part is exercised
    zmp, acc = _signal(n)
    ref = oracle.filter_reference(zmp[:, axis], acc[:, axis], T, ZC, Q, R)
    fast = kf.filter_fast(zmp[:, axis], acc[:, axis], T, ZC, Q, R)
    assert len(kf.gain_schedule(T, ZC, Q, R).K) < n // 3
    _assert_states_close(fast, ref)


def test_fast_matches_reference_short_and_custom_start() -> None:
    zmp, acc = _signal(4000, seed=3)
    x0 = np.array([zmp[0, 1] + 0.03, 0.1, acc[0, 1], zmp[0, 1]])
    P0 = np.diag([1e-2, 1e-1, 1e-3, 1e-4])
    for n in (1, 2, 3, 100, 4000):  # all inside the transient
        ref = oracle.filter_reference(zmp[:n, 1], acc[:n, 1], T, ZC, Q, R, P0=P0, x0=x0)
        fast = kf.filter_fast(zmp[:n, 1], acc[:n, 1], T, ZC, Q, R, P0=P0, x0=x0)
        _assert_states_close(fast, ref)


def test_fast_matches_reference_with_correlated_P0() -> None:
    """A P0 with cross terms makes K_pf non-zero in the transient; the fast path still matches."""
    zmp, acc = _signal(9000, seed=4)
    P0 = kf.default_P0(R)
    P0[3, 2] = P0[2, 3] = 0.5 * np.sqrt(P0[2, 2] * P0[3, 3])
    assert np.any(kf.gain_schedule(T, ZC, Q, R, P0).K[:, 3] != 0)
    _assert_states_close(
        kf.filter_fast(zmp[:, 0], acc[:, 0], T, ZC, Q, R, P0=P0),
        oracle.filter_reference(zmp[:, 0], acc[:, 0], T, ZC, Q, R, P0=P0),
    )


def test_multi_axis_equals_axis_by_axis() -> None:
    zmp, acc = _signal(12_000, seed=5)
    both = kf.filter_fast(zmp, acc, T, ZC, Q, R)
    for ax in range(2):
        one = kf.filter_fast(zmp[:, ax], acc[:, ax], T, ZC, Q, R)
        for name in kf.States._fields:
            np.testing.assert_array_equal(getattr(both, name)[:, ax], getattr(one, name))


def test_gain_converges_to_dare_and_unobservable_parts() -> None:
    sched = kf.gain_schedule(T, ZC, Q, R)
    m = kf.lipm_model(T, ZC)
    Ao, Co = m.A[1:3, 1:3], np.array([[0.0, 1.0]])
    # observable [ċ, c̈]: the filter DARE (dual of the control one) gives the prior covariance
    Pm = solve_discrete_are(Ao.T, Co.T, Q * np.eye(2), np.array([[R]]))
    S = (Co @ Pm @ Co.T).item() + R
    Ko = (Pm @ Co.T)[:, 0] / S
    np.testing.assert_allclose(sched.K_ss[1:3], Ko, rtol=1e-9)
    # p^f: no coupling to the measured states and a diagonal P0 ⇒ its gain is exactly zero, always
    assert np.all(sched.K[:, 3] == 0.0)
    assert sched.K_ss[3] == 0.0
    # c: unobservable, P_cc grows without bound, but its cross-covariance with o = [ċ, c̈] follows
    #   X⁻ = (X⁺ + a P⁺_oo) A_oᵀ,  X⁺ = X⁻ (I − C_oᵀ K_oᵀ)   (a = [T, ½T²], the c row of A on o)
    # a stable linear recursion, so K_c = X⁻ C_oᵀ / S converges, to the fixed point below
    a = m.A[0, 1:3][None, :]
    Pp = Pm - np.outer(Ko, Ko) * S
    M = (np.eye(2) - Co.T @ Ko[None, :]) @ Ao.T
    X = a @ Pp @ Ao.T @ np.linalg.inv(np.eye(2) - M)
    np.testing.assert_allclose(sched.K_ss[0], X[0, 1] / S, rtol=1e-8)
    # P_cc only grows (by ~q per step and the ċ uncertainty it integrates): c is never observed
    _, P_last = oracle.riccati_reference(T, ZC, Q, R)
    assert P_last[0, 0] > kf.default_P0(R)[0, 0]
    assert P_last[3, 3] > kf.default_P0(R)[3, 3]  # nor is p^f
    # the sequence really converges (geometrically) and the transient is what the fast path runs exactly
    err = np.max(np.abs(sched.K - sched.K_ss), axis=1)
    assert err[0] > 1e3 * err[len(err) // 2] > 1e6 * err[-1]
    assert err[-1] <= 1e-13 * np.max(np.abs(sched.K_ss))


@pytest.mark.parametrize(
    "case",
    [
        ("constant", lambda t: lipm_stable(t, 0.02, 0.0, 0.03)),
        ("ramp", lambda t: lipm_stable(t, 0.0, 0.3, 0.03)),
        ("step", lambda t: lipm_sway(t, 0.05, 0.5)),
    ],
    ids=lambda c: c[0],
)
def test_lipm_exact_solution(case) -> None:
    _, solution = case
    t = np.arange(6000) * T
    c, cd, cdd, p = solution(t)
    # the exact solution satisfies the LIPM, eq. (1)
    np.testing.assert_allclose(cdd, W**2 * (c - p), atol=1e-12)
    # the model's one-step recursion x_k = A x_{k−1} + B u_k reproduces it to O(T²): the c̈ row is
    # c̈ + T c⃛ with local error ½T² c⁗, c⁗ = ω⁴ (c − p) between ZMP steps
    for dt in (T, T / 2):
        tt = np.arange(round(2.0 / dt)) * dt
        x = np.column_stack(solution(tt))
        m = kf.lipm_model(dt, ZC)
        pred = x[:-1] @ m.A.T + (np.diff(x[:, 3]) / dt)[:, None] * m.B
        err = np.max(np.abs(pred - x[1:]), axis=0)
        c4 = W**4 * np.max(np.abs(x[:, 0] - x[:, 3]))
        assert err[2] <= 0.51 * dt**2 * c4
        assert err[1] <= dt**2 * W**2 * np.max(np.abs(x[:, 2]))
    # the filter tracks c̈ and ċ from noisy acceleration and the exact ZMP, starting at rest over the ZMP
    rng = np.random.default_rng(7)
    s = kf.filter_fast(p, cdd + rng.normal(0, 0.005, len(t)), T, ZC, Q, R)
    late = t > 2.0
    assert np.max(np.abs(s.cdd - cdd)[late]) < 0.005  # m/s², of ~0.4–0.6 peak
    assert np.max(np.abs(s.cd - cd)[late]) < 0.002  # m/s, of 0.1–0.3
    assert np.abs(s.cd[0] - cd[0]) > 0.05  # it did start wrong


def _full_P0(seed: int) -> np.ndarray:
    """A symmetric positive definite P0 with every entry non-zero (all columns coupled)."""
    L = np.random.default_rng(seed).normal(0, 0.1, (4, 4)) + np.diag([0.2, 0.3, 0.05, 0.1])
    return L @ L.T


@pytest.mark.parametrize(
    ("q", "r", "P0"),
    [
        (Q, R, None),
        (1e-8, 1e-3, None),
        (Q, R, np.diag([1e-2, 1e-1, 1e-3, 1e-4])),
        (Q, R, _full_P0(0)),
        (1e-6, 1e-2, _full_P0(1)),
    ],
)
def test_gain_schedule_bit_identical_to_full_recursion(q: float, r: float, P0: np.ndarray | None) -> None:
    """The schedule tracks only the columns of P that K reads; the gains must be exactly those of the
    plain 4x4 recursion, step for step, with the same stop."""
    ref, _ = oracle.riccati_reference(T, ZC, q, r, P0)
    fast = kf.gain_schedule(T, ZC, q, r, P0)
    assert len(ref.K) > 100
    np.testing.assert_array_equal(fast.K, ref.K)
    np.testing.assert_array_equal(fast.K_ss, ref.K_ss)
    if P0 is not None and P0[3, 2] != 0:
        assert np.all(fast.K[:, 3] != 0)  # the p^f row is really exercised
