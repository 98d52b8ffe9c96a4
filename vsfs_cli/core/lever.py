"""The IMU's acceleration moved to the base's origin, when the IMU is fixed to the base away from it.

An IMU mounted off the base (Signals.imu_lever, from TF) reads its own point's acceleration; on a
rotating trunk that point accelerates by α × r + ω × (ω × r) less than the base's origin r away. The
paper's Kalman filter wants the CoM's acceleration, and the base is the nearest point the log gives
(the CoM's offset from it is what the disturbance observer corrects); the fused detector's velocity
is that of the base. So the pipeline moves the world acceleration to the base once, after the bias
lock (a robot standing still has no lever acceleration, but the gyro's differences bring their noise),
and both detectors use that. Without a gyro or a lever nothing moves (the bench layout: the IMU at the
base's origin).
"""

from __future__ import annotations

import numpy as np

from vsfs_cli.core.frames import unit_quaternions
from vsfs_cli.model.rotation import rotate
from vsfs_cli.model.signals import F64, Signals

_BLOCK = 65536  # rows of the lever-arm temporaries at a time (cache-sized, bounded memory)


def segment_lever(sig: Signals, a: int, b: int) -> F64 | None:
    """The lever r (3,), IMU frame, by which rows a:b (one segment) are moved to the base, or None when
    they are not: no lever, no gyro, no orientation, or a single row (no angular acceleration)."""
    if sig.imu_lever is None or sig.imu_gyro is None or sig.imu_quat is None or b - a < 2:
        return None
    lever: F64 = np.asarray(sig.imu_lever, dtype=float)
    return lever


def to_base(acc_w: F64, sig: Signals) -> None:
    """acc_w (N, 3), the IMU's world acceleration, moved in place to the base's origin, segment by
    segment (`segment_lever`); rows of unmoved segments keep their bits."""
    for a, b in sig.segment_ranges():
        lever = segment_lever(sig, a, b)
        if lever is not None:
            assert sig.imu_quat is not None  # segment_lever checked both
            assert sig.imu_gyro is not None
            seg = acc_w[a:b]
            _at_base(seg, sig.imu_quat[a:b], sig.imu_gyro[a:b], lever, sig.period_s, out=seg)


def _at_base(acc: F64, quat: F64, gyro: F64, r: F64, T: float, out: F64 | None = None) -> F64:
    """acc (N, 3) world, of the IMU, moved to the point r (3,) of its rigid body: acc + R·a_r with
    a_r the lever's acceleration, R of quat (N, 4) made unit (rows that cannot be: the IMU frame taken
    as world-aligned, as frames.world_acceleration takes them); into `out` (may be `acc`). In blocks of
    rows (one row of overlap each side for the central differences), so an hour's segment needs no
    full-length temporaries; the same values as one pass."""
    if out is None:
        out = acc.copy()
    elif out is not acc:
        out[:] = acc
    n = len(acc)
    for s in range(0, n, _BLOCK):
        e = min(s + _BLOCK, n)
        lo, hi = max(s - 1, 0), min(e + 1, n)
        lever = _lever_acceleration(gyro[lo:hi], r, T)[s - lo : e - lo]
        out[s:e] += rotate(unit_quaternions(quat[s:e]), lever)
    return out


def _lever_acceleration(gyro: F64, r: F64, T: float) -> F64:
    """α × r + ω × (ω × r), (N, 3) IMU frame: how much more than the IMU a point r (3,) of its rigid
    body accelerates (the base's origin: the velocity estimated is then that of the base, wherever the
    IMU sits). α by central differences: its integral telescopes, so the gyro's noise does not add up
    in the velocity, and a touchdown's jolt cancels where the IMU felt it."""
    alpha = np.gradient(gyro, T, axis=0)
    out: F64 = np.cross(alpha, r) + np.cross(gyro, np.cross(gyro, r))
    return out
