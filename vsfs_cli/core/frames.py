"""IMU frame to world, heading, and the robot's heading frame. Vectorized over rows."""

from __future__ import annotations

import numpy as np

from vsfs_cli.model.rotation import BLOCK, rotate
from vsfs_cli.model.signals import F64, GRAVITY, Bool

NO_ORIENTATION = "no orientation: IMU frame taken as world-aligned"
# Rows per pass of the per-row formulas: a block's dozens of temporaries stay in cache (the same
# arithmetic row by row, so the same values; ~2.5x faster than whole-column passes at 300k rows)
_BLOCK = BLOCK


def valid_quaternions(quat: F64) -> Bool:
    """Rows (N, 4) that can be normalized to a rotation: finite and of non-zero norm. -> (N,) bool."""
    norm2: F64 = np.einsum("ij,ij->i", quat, quat)
    ok: Bool = np.isfinite(norm2) & (norm2 > 1e-12)
    return ok


def world_acceleration(imu_acc: F64, imu_quat: F64 | None, g: float = GRAVITY) -> tuple[F64, tuple[str, ...]]:
    """World-frame acceleration a = R(q) f − [0, 0, g] from specific force f (N, 3) in the IMU frame.

    Rows without a usable orientation (no quaternion channel, NaN or zero quaternions) take the IMU
    frame as world-aligned; a warning says so. Returns (a (N, 3), warnings).
    """
    f = np.asarray(imu_acc, dtype=float)
    warnings: list[str] = []
    if imu_quat is None:
        a = f.copy()
        warnings.append(NO_ORIENTATION)
    else:
        q = np.asarray(imu_quat, dtype=float)
        ok = valid_quaternions(q)
        a = np.empty_like(f)
        for start in range(0, len(q), _BLOCK):
            rows = slice(start, start + _BLOCK)
            a[rows] = rotate(_unit(q[rows], ok[rows]), f[rows])
        bad = int(np.count_nonzero(~ok))
        if bad == len(q) and bad:
            warnings.append(f"{NO_ORIENTATION} (all {bad} quaternions zero or NaN)")
        elif bad:
            warnings.append(
                f"{bad} of {len(q)} rows with zero or NaN orientation: IMU frame taken as world-aligned there"
            )
    a[:, 2] -= g
    return a, tuple(warnings)


def unit_quaternions(q: F64) -> F64:
    """Rows of q (N, 4) normalized, the identity where they cannot be (`valid_quaternions`): the
    orientation world_acceleration uses."""
    return _unit(q, valid_quaternions(q))


def _unit(q: F64, ok: Bool) -> F64:
    """Rows of q (N, 4) normalized where ok, the identity elsewhere."""
    if ok.all():  # the usual log: no masked copies (the same rows, so the same values)
        unit: F64 = q / np.linalg.norm(q, axis=1, keepdims=True)
        return unit
    qn = np.zeros_like(q)
    qn[:, 0] = 1.0  # identity where invalid
    qn[ok] = q[ok] / np.linalg.norm(q[ok], axis=1, keepdims=True)
    return qn


def heading_yaw(imu_quat: F64 | None, n: int) -> F64:
    """Heading ψ (rad, about world z, unwrapped) of the IMU x axis, shape (n,).

    ψ = atan2(2(wz + xy), 1 − 2(y² + z²)), the Z of Z-Y-X Euler angles. Rows without a valid quaternion
    are interpolated from their neighbours; with none at all the heading is world x (ψ = 0).
    """
    if imu_quat is None or n == 0:
        return np.zeros(n)
    q = np.asarray(imu_quat, dtype=float)
    ok = valid_quaternions(q)
    if not ok.any():
        return np.zeros(n)
    good = q if ok.all() else q[ok]  # (no masked copy in the usual log)
    angle = np.empty(len(good))
    for start in range(0, len(good), _BLOCK):
        rows = slice(start, start + _BLOCK)
        w, x, y, z = (good[rows, i] for i in range(4))  # atan2 is scale-invariant: no need to normalize
        angle[rows] = np.arctan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)
    yaw: F64 = _unwrap(angle)
    if ok.all():
        return yaw
    at = np.arange(n)
    filled: F64 = np.interp(at, at[ok], yaw)
    return filled


def _unwrap(angle: F64) -> F64:
    """np.unwrap(angle), without its modulo pass when no step reaches π (a heading that never
    crosses ±π): then np.unwrap adds a cumulative correction of exactly 0.0 to angle[1:]."""
    step = np.diff(angle)
    if not (len(step) and np.abs(step).max() < np.pi):
        unwrapped: F64 = np.unwrap(angle)
        return unwrapped
    out = angle.copy()
    out[1:] += 0.0  # as np.unwrap does (turns −0.0 into 0.0)
    return out


def moving_average(x: F64, window: int) -> F64:
    """Centred moving average over `window` rows along axis 0, the mean of the rows available near
    the ends. x: (N,) or (N, m) -> same shape."""
    n = len(x)
    if n == 0 or window <= 1:
        return np.array(x, dtype=float, copy=True)
    half = window // 2
    cs = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
    idx = np.arange(n)
    lo = np.maximum(idx - half, 0)
    hi = np.minimum(idx + half + 1, n)
    count = (hi - lo).reshape(-1, *([1] * (x.ndim - 1)))
    # cs[hi] − cs[lo] without gathering rows: hi and lo are ranges shifted by ±half, clamped at the ends
    mean: F64 = np.empty_like(cs[:n])
    m = max(n - half, 0)  # rows whose window ends inside
    mean[:m] = cs[half + 1 : half + 1 + m]
    mean[m:] = cs[n]
    p = min(half, n)  # rows whose window starts at row 0
    mean[:p] -= cs[0]
    mean[p:] -= cs[: n - p]
    mean /= count
    return mean


def to_heading_frame(xy: F64, yaw: F64) -> F64:
    """World horizontal vectors (N, 2) into the heading frame (forward, left) of yaw (N,). -> (N, 2)."""
    cs, sn = np.cos(yaw), np.sin(yaw)
    forward = cs * xy[:, 0] + sn * xy[:, 1]  # R(ψ)ᵀ [x, y]
    left = -sn * xy[:, 0] + cs * xy[:, 1]
    return np.column_stack([forward, left])


def lateral_offset(com: F64, yaw: F64, window: int) -> F64:
    """ĉ_lat (N,): the CoM's lateral distance from the walking line, +y = the robot's left.

    Offline, the walking line and the heading are the centred moving averages of the CoM (N, 2) and of
    the unwrapped yaw (N,) over `window` rows: sway averages out, steady walking and turning do not.
    """
    line = moving_average(com, window)
    heading = moving_average(yaw, window)
    off = com - line
    left: F64 = -np.sin(heading) * off[:, 0] + np.cos(heading) * off[:, 1]  # to_heading_frame's left only
    return left
