"""Tiny synthetic inputs for the core tests: exact LIPM solutions and a LIPM-consistent walking gait.

Not a simulator: the CoM is chosen analytically and the ZMP follows from the LIPM, p = c − c̈/ω², so the
filter's model holds exactly; forces are split between the feet by F_z, so a correct core sees no slip.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from vsfs_cli.model.signals import GRAVITY, Signals

T = 1e-3
ZC = 0.8
W = np.sqrt(GRAVITY / ZC)  # ω, 1/s
MASS = 60.0


def quat_zyx(yaw: float | np.ndarray, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """Quaternion(s) (…, 4) w, x, y, z of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cy, sy = np.cos(np.multiply(yaw, 0.5)), np.sin(np.multiply(yaw, 0.5))
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    return np.stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ],
        axis=-1,
    )


def rot_zyx(yaw: float, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), (3, 3)."""
    cz, sz, cp, sp, cx, sx = (
        np.cos(yaw),
        np.sin(yaw),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(roll),
        np.sin(roll),
    )
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return Rz @ Ry @ Rx


def lipm_stable(t: np.ndarray, p0: float, v: float, e0: float) -> tuple[np.ndarray, ...]:
    """Exact LIPM solution for the ramp ZMP p = p0 + v t (v = 0: constant) on its stable branch:
    c = p + e0·(cosh ωt − sinh ωt) = p + e0·e^{−ωt}. Returns c, ċ, c̈, p."""
    p = p0 + v * t
    h = e0 * (np.cosh(W * t) - np.sinh(W * t))
    return p + h, v - W * h, W * W * h, p


def lipm_sway(t: np.ndarray, d: float, step: float) -> tuple[np.ndarray, ...]:
    """Exact periodic LIPM sway for a ZMP stepping between +d and −d every `step` s (a step input
    at each change): in step i, centred at t_i, c = p_i + (c_mid − p_i) cosh(ω(t − t_i)) with
    c_mid − p_i = −p_i / cosh(ωs/2), so c and ċ are continuous. Returns c, ċ, c̈, p."""
    i = np.floor(t / step)
    p = np.where(i % 2 == 0, d, -d)
    tau = t - (i + 0.5) * step
    amp = -p / np.cosh(W * step / 2)
    return p + amp * np.cosh(W * tau), amp * W * np.sinh(W * tau), amp * W * W * np.cosh(W * tau), p


@dataclass(frozen=True)
class Gait:
    """A walking gait on the grid, world frame. All (N, …) arrays; `sig` is what the core gets."""

    t: np.ndarray
    com: np.ndarray  # (N, 2) true CoM
    com_acc: np.ndarray  # (N, 2)
    contact: np.ndarray  # (N, 2) bool, true
    sig: Signals


def second_difference(x: np.ndarray) -> np.ndarray:
    """(x_{k+1} − 2x_k + x_{k−1}) / T² along axis 0, ends repeated: c̈ of a sampled c."""
    d = np.empty_like(x)
    d[1:-1] = (x[2:] - 2 * x[1:-1] + x[:-2]) / T**2
    d[0], d[-1] = d[1], d[-2]
    return d


def gait(
    duration: float = 6.0,
    step: float = 0.5,
    double: float = 0.1,
    sway: float = 0.04,
    speed: float = 0.3,
    surge: float = 0.01,
    stand: float = 0.0,
    ramp: float = 1.0,
    yaw: float = 0.0,
    roll: float = 0.0,
    pitch: float = 0.0,
    acc_noise: float = 0.0,
    acc_bias: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
    quat: bool = True,
) -> Gait:
    """Stand on both feet for `stand` s, then walk straight along the heading `yaw` (rad).

    With t' the walking time and e(t') a C² ramp 0 → 1 over `ramp` s: lateral sway
    c_y = sway·e·sin(π t'/step), forward c_x = speed·∫e + surge·e·sin(2π t'/step); c̈ from the samples,
    ZMP p = c − c̈/ω². Step i: double support for `double` s, then single support on the left for even i
    (CoM to the left), right for odd i. F_z shifts linearly during double support; horizontal force on
    each foot = its F_z share × m·c̈. The IMU reads Rᵀ(a + g e_z) + bias (world x, y) + noise, R from
    yaw/pitch/roll.
    """
    n = round(duration / T)
    t = np.arange(n) * T
    tw = t - stand
    walking = tw >= 0
    s = np.clip(tw / ramp, 0.0, 1.0)
    env = s**3 * (10 - 15 * s + 6 * s * s)  # smoothstep: C², starts at rest
    k = np.pi / step
    cy = sway * env * np.sin(k * tw)
    cx = speed * np.cumsum(env) * T + surge * env * np.sin(2 * k * tw)
    com_h = np.column_stack([cx, cy])
    acc_h = second_difference(com_h)
    zmp = com_h - acc_h / W**2  # the LIPM holds exactly: c̈ = ω²(c − p)

    i = np.floor(tw / step)
    phase_t = tw - i * step
    left_stance = (i % 2) == 0
    in_double = (phase_t < double) | ~walking
    ramp_l = np.clip(phase_t / double, 0, 1) if double > 0 else np.ones(n)
    load_l = np.where(left_stance, ramp_l, 1 - ramp_l)  # left's share of the weight
    load_l = np.where(in_double, load_l, left_stance.astype(float))
    load_l[~walking] = 0.5
    contact = np.column_stack([load_l > 0, load_l < 1]) | in_double[:, None]
    weight = MASS * GRAVITY
    f_l = np.column_stack([load_l[:, None] * MASS * acc_h, weight * load_l])
    f_r = np.column_stack([(1 - load_l)[:, None] * MASS * acc_h, weight * (1 - load_l)])

    R = rot_zyx(yaw, pitch, roll)
    Rh = rot_zyx(yaw)[:2, :2]  # the gait's heading
    com_w, acc_w, zmp_w = com_h @ Rh.T, acc_h @ Rh.T, zmp @ Rh.T
    f_l[:, :2] = f_l[:, :2] @ Rh.T
    f_r[:, :2] = f_r[:, :2] @ Rh.T
    spec = np.column_stack([acc_w + np.asarray(acc_bias), np.full(n, GRAVITY)])  # (a + b) + g e_z, world
    f_imu = spec @ R  # Rᵀ f, row by row
    if acc_noise:
        f_imu = f_imu + np.random.default_rng(seed).normal(0.0, acc_noise, f_imu.shape)
    q = np.tile(quat_zyx(yaw, pitch, roll), (n, 1)) if quat else None
    sig = Signals(
        stamp_ns=(1_700_000_000 * 10**9 + np.arange(n, dtype=np.int64) * 1_000_000),
        imu_acc=f_imu,
        imu_quat=q,
        left_force=f_l,
        right_force=f_r,
        zmp=zmp_w,
    )
    return Gait(t, com_w, acc_w, contact, sig)


def with_slip(g: Gait, leg: str, t0: float, t1: float, force: tuple[float, float]) -> Gait:
    """Subtract `force` (world x, y, N) from the measured horizontal force of `leg` for t0 ≤ t < t1:
    the ground gives less than the motion needs, as in a slip."""
    sel = (g.t >= t0) & (g.t < t1)
    name = f"{leg}_force"
    f = getattr(g.sig, name).copy()
    f[sel, 0] -= force[0]
    f[sel, 1] -= force[1]
    return replace(g, sig=replace(g.sig, **{name: f}))
