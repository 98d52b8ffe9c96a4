"""The paper's per-axis Kalman filter, eq. (7): LIPM process model, CoM acceleration as the measurement.

State x = [c, ċ, c̈, p^f] (m, m/s, m/s², m), input u_k = (p^f_k − p^f_{k−1}) / T (eq. 4),
measurement z_k = a_k (world horizontal acceleration), Q = q·I4, R = r, time-varying gain.

Two implementations of the same filter:

- the plain loop over `predict` / `update` (pure functions returning new arrays): the tests' oracle,
  `filter_reference` in tests/core/kalman_reference.py, kept apart from the production code.
- `filter_fast`: what the pipeline runs. The gain sequence K_k does not depend on the data, so it is
  computed once (`gain_schedule`, cached). Its structure, checked numerically
  (tests/core/test_core_kalman.py):
    * K_pf ≡ 0: p^f neither drives nor is driven by the other states and P0 is diagonal, so its
      covariance never correlates with c̈; p^f_k is just the measured ZMP.
    * [ċ, c̈] is the observable subsystem; its gain converges to the DARE solution.
    * c is an unobservable integrator: P_cc grows without bound, but its cross-covariance with
      [ċ, c̈] obeys a stable linear recursion, so K_c converges too.
  Once K has converged to machine precision the filter is LTI: the transient is run exactly (an
  associative scan of the affine recursion, vectorized), the rest in modal form (`core.recurrence`:
  one complex first-order recurrence for the well-conditioned [ċ, c̈] subsystem), and c (and p^f)
  by cumulative sums of their exact increments.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from vsfs_cli.core.recurrence import solve
from vsfs_cli.model.signals import F64, GRAVITY

# Stop the gain recursion when no component changes by more than this, relative to |K|. The Riccati
# iteration converges geometrically (≈ 0.998/step at T = 1 ms); 1e-15 is at the rounding floor.
_GAIN_RTOL = 1e-15
_CHUNK = 1 << 15  # samples per pass of the c integration (256 kB per array: stays in L2)
_MAX_TRANSIENT = 400_000  # steps; only a pathological (q, r, T) would get near this


class States(NamedTuple):
    """Filter states per row; each shape (N,) for one axis or (N, m) for m axes filtered together."""

    c: F64
    cd: F64
    cdd: F64
    pf: F64


@dataclass(frozen=True)
class Model:
    """Discrete LIPM of eq. (7). A: (4, 4), B: (4,), C: (4,)."""

    A: F64
    B: F64
    C: F64
    T: float
    omega2: float  # g / z_c, 1/s²


def lipm_model(T: float, com_height: float, g: float = GRAVITY) -> Model:
    """The paper's A, B, C for sampling period T (s) and CoM height z_c (m)."""
    w2 = g / com_height
    A = np.array(
        [
            [1.0, T, 0.5 * T * T, 0.0],  # c_k = c + T ċ + ½T² c̈
            [0.0, 1.0, T, 0.0],  # ċ_k = ċ + T c̈
            [0.0, w2 * T, 1.0, 0.0],  # c̈_k = c̈ + T (g/z_c)(ċ − ṗ^f)   (eq. 3, with B)
            [0.0, 0.0, 0.0, 1.0],  # p^f_k = p^f + T ṗ^f           (with B)
        ]
    )
    B = np.array([0.0, 0.0, -w2 * T, T])
    C = np.array([0.0, 0.0, 1.0, 0.0])
    return Model(A, B, C, T, w2)


def default_P0(r: float) -> F64:
    """Initial covariance (4, 4) for x0 = [p^f_0, 0, a_0, p^f_0]: CoM within ~5 cm of the ZMP, speed
    within ~0.1 m/s, c̈ from one measurement (variance r), p^f measured (~1 cm). Only the ċ and c̈
    entries shape the estimates: c and p^f feed no other state."""
    return np.diag([0.05**2, 0.1**2, r, 0.01**2])


def initial_state(pf0: float, a0: float) -> F64:
    """x0 = [p^f_0, 0, a_0, p^f_0], shape (4,): CoM over the ZMP, at rest, measured acceleration."""
    return np.array([pf0, 0.0, a0, pf0])


def predict(x: F64, P: F64, A: F64, B: F64, u: float, Q: F64) -> tuple[F64, F64]:
    """Time update. x: (4,), P: (4, 4) -> new (x⁻, P⁻)."""
    x_new = A @ x + B * u  # x⁻ = A x + B u
    P_new = A @ P @ A.T + Q  # P⁻ = A P Aᵀ + Q
    return x_new, P_new


def update(x: F64, P: F64, z: float, C: F64, R: float) -> tuple[F64, F64, F64]:
    """Measurement update with scalar z. x: (4,), P: (4, 4), C: (4,) -> new (x⁺, P⁺, K (4,))."""
    S = C @ P @ C + R  # innovation variance S = C P Cᵀ + R
    K = P @ C / S  # K = P Cᵀ S⁻¹
    x_new = x + K * (z - C @ x)  # x⁺ = x⁻ + K (z − C x⁻)
    P_new = P - np.outer(K, C @ P)  # P⁺ = (I − K C) P⁻
    return x_new, P_new, K


@dataclass(frozen=True)
class GainSchedule:
    """The data-independent gain sequence.

    K: (n, 4) gains of steps 1..n, the transient; K_ss: (4,) the gain of every later step.
    """

    K: F64
    K_ss: F64


def _key(P0: F64 | None, r: float) -> tuple[float, ...]:
    P = default_P0(r) if P0 is None else np.asarray(P0, dtype=float)
    return tuple(float(v) for v in P.ravel())


def gain_schedule(T: float, com_height: float, q: float, r: float, P0: F64 | None = None) -> GainSchedule:
    """Run the Riccati recursion of `predict`/`update` until K stops changing (cached)."""
    return _gain_schedule(float(T), float(com_height), float(q), float(r), _key(P0, r))


def _converged(K: tuple[float, ...], K_prev: tuple[float, ...], steps: int) -> bool:
    """K_k == K_{k−1} to rounding: step k and all later ones use K_ss."""
    # relax the stop only if rounding keeps K from settling (never seen at realistic q, r, T)
    rtol = _GAIN_RTOL if steps < _MAX_TRANSIENT // 2 else 1e3 * _GAIN_RTOL
    return max(abs(a - b) for a, b in zip(K, K_prev, strict=True)) <= rtol * max(abs(k) for k in K)


@lru_cache(maxsize=16)
def _gain_schedule(T: float, com_height: float, q: float, r: float, P0: tuple[float, ...]) -> GainSchedule:
    # The recursion of `riccati_reference` on Python floats, restricted to what K needs: with C = e₂
    # and A's sparsity, K_k = P⁻[:, 2] / S depends only on columns 1 and 2 of P (ċ, c̈), whose update
    # never reads columns 0 (c) or 3 (p^f). Same operations in the same order as the full recursion,
    # so bit-identical gains (tests), in 8 of its 16 entries and without list building: ~6.7k steps at
    # T = 1 ms in ~0.009 s instead of ~0.02 s, paid by every run.
    h, w = 0.5 * T * T, lipm_model(T, com_height).omega2 * T
    a1, a2, b1, b2, c1, c2, d1, d2 = (P0[4 * i + j] for i in range(4) for j in (1, 2))  # rows c, ċ, c̈, p^f
    gains: list[tuple[float, float, float, float]] = []
    j0 = j1 = j2 = j3 = np.inf  # the previous K: none before step 1, so step 1 never stops
    steps, rtol = 0, _GAIN_RTOL
    while True:
        # M = A P on columns 1, 2 (rows of A: [1, T, h, 0], [0, 1, T, 0], [0, w, 1, 0], [0, 0, 0, 1])
        ma1, ma2 = a1 + T * b1 + h * c1, a2 + T * b2 + h * c2
        mb1, mb2 = b1 + T * c1, b2 + T * c2
        mc1, mc2 = w * b1 + c1, w * b2 + c2
        # P⁻ = M Aᵀ + q I on columns 1, 2 (the M row 3 is P's row 3)
        pa1, pa2 = ma1 + T * ma2, w * ma1 + ma2
        pb1, pb2 = mb1 + T * mb2 + q, w * mb1 + mb2
        pc1, pc2 = mc1 + T * mc2, w * mc1 + mc2 + q
        pd1, pd2 = d1 + T * d2, w * d1 + d2
        S = pc2 + r
        k0, k1, k2, k3 = pa2 / S, pb2 / S, pc2 / S, pd2 / S
        # `_converged`, written out (a third of the loop's time as a call over generators)
        change = max(abs(k0 - j0), abs(k1 - j1), abs(k2 - j2), abs(k3 - j3))
        if change <= rtol * max(abs(k0), abs(k1), abs(k2), abs(k3)):
            break
        a1, a2 = pa1 - k0 * pc1, pa2 - k0 * pc2  # P⁺ = P⁻ − K (row 2 of P⁻)
        b1, b2 = pb1 - k1 * pc1, pb2 - k1 * pc2
        c1, c2 = pc1 - k2 * pc1, pc2 - k2 * pc2
        d1, d2 = pd1 - k3 * pc1, pd2 - k3 * pc2
        gains.append((k0, k1, k2, k3))
        j0, j1, j2, j3 = k0, k1, k2, k3
        steps += 1
        if steps == _MAX_TRANSIENT // 2:
            rtol = 1e3 * _GAIN_RTOL  # as in `_converged`
        if steps > _MAX_TRANSIENT:
            raise ArithmeticError(f"Kalman gain did not converge for q={q}, r={r}, T={T}")
    Ks = np.array(gains)
    return GainSchedule(K=Ks, K_ss=Ks[-1].copy())


# ---------------------------------------------------------------- fast path


@dataclass(frozen=True)
class _ScanTables:
    """Data-independent tables for the transient of the observable subsystem o = [ċ, c̈].

    o_k = M_k o_{k−1} + v_k, k = 1..n; M: (n, 2, 2) closed-loop matrices (I − K_k C) A;
    G: (n, 2) input gains (I − K_k C) B; Kz: (n, 2) measurement gains;
    levels: products used at each Hillis–Steele level; Phi: (n, 2, 2) M_k ⋯ M_1.
    """

    M: F64
    G: F64
    Kz: F64
    levels: tuple[tuple[int, F64], ...]
    Phi: F64


def _observable_parts(m: Model, K: F64) -> tuple[F64, F64, F64]:
    """For gains K (n, 4): M (n,2,2) = (I − K_o C_o) A_o, G (n,2) = (I − K_o C_o) B_o, K_o (n,2)."""
    Ao = m.A[1:3, 1:3]
    Bo = m.B[1:3]
    Ko = K[:, 1:3]
    IKC = np.broadcast_to(np.eye(2), (len(K), 2, 2)).copy()
    IKC[:, :, 1] -= Ko  # I − K_o C_o, with C_o = [0, 1]
    return IKC @ Ao, IKC @ Bo, Ko


@lru_cache(maxsize=16)
def _scan_tables(T: float, com_height: float, q: float, r: float, P0: tuple[float, ...]) -> _ScanTables:
    sched = _gain_schedule(T, com_height, q, r, P0)
    M, G, Ko = _observable_parts(lipm_model(T, com_height), sched.K)
    # Hillis–Steele inclusive scan of the affine maps (M_k, v_k): after the level with offset s,
    # entry i composes steps i−2s+1..i. Only the matrix part is data-independent; keep it per level.
    levels = []
    Phi = M.copy()
    s = 1
    while s < len(M):
        levels.append((s, Phi.copy()))
        Phi[s:] = Phi[s:] @ Phi[:-s]  # (M_i ⋯ M_{i−s+1}) (M_{i−s} ⋯): compose with the earlier block
        s *= 2
    return _ScanTables(M, G, Ko, tuple(levels), Phi)


def _transient(tab: _ScanTables, n: int, d: F64, z: F64, o0: F64, T: float) -> F64:
    """Exact time-varying [ċ, c̈] for steps 1..n. d, z: (n, m) ZMP increments, accelerations;
    o0: (2, m). Returns (n, 2, m)."""
    # v_k = G_k u_k + K_k z_k with u_k = d_k / T
    u = d / T
    v = tab.G[:n, :, None] * u[:, None, :] + tab.Kz[:n, :, None] * z[:, None, :]
    for s, P in tab.levels:
        if s >= n:
            break
        Ps = P[s:n]
        w0, w1 = v[:-s, 0], v[:-s, 1]  # the earlier block, composed into entry i = (i−s) + s
        add0 = Ps[:, 0, 0, None] * w0 + Ps[:, 0, 1, None] * w1
        add1 = Ps[:, 1, 0, None] * w0 + Ps[:, 1, 1, None] * w1
        v[s:, 0] += add0
        v[s:, 1] += add1
    Phi = tab.Phi[:n]  # o_k = (M_k ⋯ M_1) o_0 + Σ_j (M_k ⋯ M_{j+1}) v_j
    v[:, 0] += Phi[:, 0, 0, None] * o0[0] + Phi[:, 0, 1, None] * o0[1]
    v[:, 1] += Phi[:, 1, 0, None] * o0[0] + Phi[:, 1, 1, None] * o0[1]
    return v


def _steady(m: Model, K: F64, d: F64, z: F64, o_prev: F64, cd: F64, cdd: F64) -> None:
    """Constant-gain [ċ, c̈] from the state o_prev (2,), for inputs d, z: (n,); written into cd, cdd (n,).

    o_k = F o_{k−1} + (G / T) d_k + K_o z_k is an LTI recurrence; `recurrence.solve` runs it in modal
    form (F's two modes are a complex-conjugate pair: one complex first-order recurrence; no scipy).
    """
    F, G, Ko = (a[0] for a in _observable_parts(m, K[None, :]))
    solve(F, [(G / m.T, d), (Ko, z)], o_prev, [cd, cdd])


def filter_fast(
    pf: F64,
    acc: F64,
    T: float,
    com_height: float,
    q: float,
    r: float,
    P0: F64 | None = None,
    x0: F64 | None = None,
) -> States:
    """The same filter as the plain predict/update loop, fast. pf, acc: (N,) or (N, m) (m axes, same gains);
    x0: (4,) or (4, m), default [p^f_0, 0, a_0, p^f_0]. Returns States shaped like pf.

    Matches the loop to ~1e-11 of each state's range (tests: ≤ 1e-9); ≥ 20 M samples/s per axis.
    """
    pf = np.asarray(pf, dtype=float)
    acc = np.asarray(acc, dtype=float)
    if pf.ndim == 2:  # axis by axis: the ufuncs are fastest on contiguous 1-D arrays
        n_ax = pf.shape[1]
        x0s = [None] * n_ax if x0 is None else list(np.asarray(x0, dtype=float).reshape(4, n_ax).T)
        cols = [filter_fast(pf[:, j], acc[:, j], T, com_height, q, r, P0, x0s[j]) for j in range(n_ax)]
        return States(*(np.stack([col[i] for col in cols], axis=1) for i in range(4)))
    pf = np.ascontiguousarray(pf)
    z = np.ascontiguousarray(acc)
    N = len(pf)
    c, cd, cdd, pfs = (np.empty(N) for _ in range(4))
    if N == 0:
        return States(c, cd, cdd, pfs)
    x0a = initial_state(pf[0], z[0]) if x0 is None else np.asarray(x0, dtype=float).reshape(4)
    m = lipm_model(T, com_height)
    key = (float(T), float(com_height), float(q), float(r), _key(P0, r))
    sched = _gain_schedule(*key)
    c[0], cd[0], cdd[0], pfs[0] = x0a
    d = np.diff(pf)  # T u_k, k = 1..N−1
    n = min(len(sched.K), N - 1)  # transient steps, exact
    if n:
        o = _transient(_scan_tables(*key), n, d[:n, None], z[1 : n + 1, None], x0a[1:3, None], T)
        cd[1 : n + 1] = o[:, 0, 0]
        cdd[1 : n + 1] = o[:, 1, 0]
    if n < N - 1:
        _steady(m, sched.K_ss, d[n:], z[n + 1 :], np.array([cd[n], cdd[n]]), cd[n + 1 :], cdd[n + 1 :])
    _integrate(m, sched, n, pf, d, z, cd, cdd, x0a, c, pfs)
    return States(c, cd, cdd, pfs)


def _integrate(
    m: Model,
    sched: GainSchedule,
    n: int,
    pf: F64,
    d: F64,
    z: F64,
    cd: F64,
    cdd: F64,
    x0a: F64,
    c: F64,
    pfs: F64,
) -> None:
    """Fill c and p^f (N,) by cumulative sums of their exact per-step increments; n transient steps."""
    N = len(c)
    if N < 2:
        pfs[:] = x0a[3]
        return
    T, w2 = m.T, m.omega2
    # innovation ν_k = z_k − C x⁻_k = z_k − c̈_{k−1} − T (g/z_c)(ċ_{k−1} − u_k)
    # c_k = c_{k−1} + T ċ_{k−1} + ½T² c̈_{k−1} + K_c,k ν_k
    Kt = sched.K[:n]
    nu = z[1 : n + 1] - cdd[:n] - (w2 * T) * cd[:n] + w2 * d[:n]
    inc = T * cd[:n] + (0.5 * T * T) * cdd[:n] + Kt[:, 0] * nu
    carry = x0a[0]
    if n:
        inc[0] += carry  # running sum from c_0, as the loop does
        np.cumsum(inc, out=c[1 : n + 1])
        carry = c[n]
    if n < N - 1:
        # constant gain: K_c ν_k = ρ (ċ_k − ċ_{k−1} − T c̈_{k−1}) with ρ = K_c / K_ċ (the ċ row of the
        # update), so the increment is ρ ċ_k + (T − ρ) ċ_{k−1} + (½T² − ρT) c̈_{k−1}: three terms, and
        # the ρ terms telescope in the sum, so errors in ċ do not accumulate into c
        rho = sched.K_ss[0] / sched.K_ss[1]
        k1, k2 = T - rho, 0.5 * T * T - rho * T
        buf, tmp = np.empty(_CHUNK), np.empty(_CHUNK)
        for a in range(n, N - 1, _CHUNK):  # chunks stay in cache
            b = min(a + _CHUNK, N - 1)
            s, t = buf[: b - a], tmp[: b - a]
            np.multiply(cd[a + 1 : b + 1], rho, out=s)
            s += np.multiply(cd[a:b], k1, out=t)
            s += np.multiply(cdd[a:b], k2, out=t)
            s[0] += carry
            np.cumsum(s, out=c[a + 1 : b + 1])
            carry = c[b]
    # p^f_k = p^f_{k−1} + T u_k + K_pf,k ν_k; with K_pf ≡ 0 (diagonal P0) that is the measured ZMP
    if not (np.any(Kt[:, 3]) or sched.K_ss[3]):
        np.add(pf, x0a[3] - pf[0], out=pfs)
        return
    inc_pf = d.copy()
    nu_all = z[1:] - cdd[:-1] - (w2 * T) * cd[:-1] + w2 * d
    inc_pf[:n] += Kt[:, 3] * nu_all[:n]
    inc_pf[n:] += sched.K_ss[3] * nu_all[n:]
    np.cumsum(inc_pf, out=pfs[1:])
    pfs[1:] += x0a[3]
