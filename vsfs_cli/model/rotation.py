"""Rotations as unit quaternions w, x, y, z, vectorized over rows: the one set that align (TF lookups),
core (IMU frame to world) and sim use. A pose (p, q) maps child coordinates to parent: x_p = R(q) x_c + p.

Rows go in blocks of BLOCK: the dozen temporaries of a block stay in cache, and small on an hour's grid
(3.6 M rows: whole-column temporaries would be 0.1 GB each). Either argument may be a single row, (1, 3)
or (1, 4), broadcast over the other's rows (the same values as repeated rows).
"""

from __future__ import annotations

import numpy as np

from vsfs_cli.model.signals import F64

BLOCK = 8192
_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])


def rotate(q: F64, v: F64, out: F64 | None = None) -> F64:
    """R(q) v for unit quaternions q (N, 4) and vectors v (N, 3). -> (N, 3), in `out` if given (it may
    be v itself: each block is read before it is written)."""
    n = max(len(q), len(v))
    out = np.empty((n, 3)) if out is None else out
    for start in range(0, n, BLOCK):
        rows = slice(start, start + BLOCK)
        _rotate_rows(q[rows] if len(q) > 1 else q, v[rows] if len(v) > 1 else v, out[rows])
    return out


def rotate_in_place(q: F64, *vectors: F64) -> None:
    """v <- R(q) v for each of `vectors` (N, 3), as `rotate(q, v, out=v)` each, R(q) made once a row
    (q (N, 4) or (1, 4))."""
    for start in range(0, len(vectors[0]) if vectors else 0, BLOCK):
        rows = slice(start, start + BLOCK)
        m = matrices(q[rows] if len(q) > 1 else q)
        for v in vectors:
            apply_matrices(m, v[rows], out=v[rows])


def _rotate_rows(quat: F64, vec: F64, out: F64) -> None:
    apply_matrices(matrices(quat), vec, out)


def matrices(quat: F64) -> F64:
    """R(q) of unit quaternions (N, 4) as its nine entries row by row, (9, N) (each row contiguous):
    R(q) = I + 2w[u]× + 2[u]×², u = (x, y, z), written out entry by entry, each product made once.
    For rotating several vectors by one q (`apply_matrices`), the same values `rotate` uses."""
    w, x, y, z = (np.ascontiguousarray(quat[:, i]) for i in range(4))
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.empty((9, len(quat)))
    for k, (a, op, b) in enumerate((
        (yy, np.add, zz), (xy, np.subtract, wz), (xz, np.add, wy),
        (xy, np.add, wz), (xx, np.add, zz), (yz, np.subtract, wx),
        (xz, np.subtract, wy), (yz, np.add, wx), (xx, np.add, yy),
    )):  # fmt: skip
        op(a, b, out=m[k])
        m[k] *= 2
        if k % 4 == 0:  # the diagonal: 1 - 2 (..)
            np.subtract(1, m[k], out=m[k])
    return m


def apply_matrices(m: F64, vec: F64, out: F64 | None = None) -> F64:
    """R v for `matrices` m (9, N) or (9, 1) and vectors (N, 3) or (1, 3): each row's three terms
    summed left to right, as `rotate` does. -> (N, 3), in `out` if given (it may be `vec`)."""
    vx, vy, vz = (np.array(vec[:, i]) for i in range(3))  # copies: `out` may be `vec`
    out = np.empty((max(m.shape[1], len(vec)), 3)) if out is None else out
    for k in range(3):
        row = m[3 * k] * vx
        row += m[3 * k + 1] * vy
        row += m[3 * k + 2] * vz
        out[:, k] = row
    return out


def quat_mul(a: F64, b: F64) -> F64:
    """Hamilton product a b of quaternions (N, 4): the rotation b, then a. -> (N, 4)"""
    n = max(len(a), len(b))
    out = np.empty((n, 4))
    for start in range(0, n, BLOCK):
        rows = slice(start, start + BLOCK)
        _mul_rows(a[rows] if len(a) > 1 else a, b[rows] if len(b) > 1 else b, out[rows])
    return out


def _mul_rows(a: F64, b: F64, out: F64) -> None:
    w1, x1, y1, z1 = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    w2, x2, y2, z2 = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    out[:, 0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    out[:, 1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    out[:, 2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    out[:, 3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2


def normalized(q: F64) -> F64:
    """q (N, k) / |q| per row: the bits of q / np.linalg.norm(q, axis=1, keepdims=True), whose sum of
    squares along the short axis runs 4x slower than these column by column products."""
    norm2 = q[:, 0] * q[:, 0]
    for k in range(1, q.shape[1]):
        norm2 += q[:, k] * q[:, k]
    out: F64 = q / np.sqrt(norm2)[:, None]
    return out


def cross(a: F64, b: F64) -> F64:
    """np.cross of (..., 3) vectors, the same operations in the same order (so the same bits), without
    its generic axis handling: a third of its time on (N, 3) arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    np.multiply(a1, b2, out=out[..., 0])
    out[..., 0] -= a2 * b1
    np.multiply(a2, b0, out=out[..., 1])
    out[..., 1] -= a0 * b2
    np.multiply(a0, b1, out=out[..., 2])
    out[..., 2] -= a1 * b0
    return out


def conjugate(q: F64) -> F64:
    """q* (N, 4): the inverse rotation of a unit quaternion."""
    out: F64 = q * _CONJUGATE
    return out
