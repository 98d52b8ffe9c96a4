"""main's TfTree, rotations and kinematics._material_point before branch kinspeed, kept as the oracle of
tests/align/test_tf_kinspeed.py: every edge interpolated at every stamp by gathering both samples, each
lookup composed afresh, R(q) v written out term by term. The code as it was, only joined in one module."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vsfs_cli.errors import InputError
from vsfs_cli.model.signals import F64, I32, I64, Transforms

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


def _rotate_rows(quat: F64, vec: F64, out: F64) -> None:
    w, x, y, z = (np.ascontiguousarray(quat[:, i]) for i in range(4))
    vx, vy, vz = (np.array(vec[:, i]) for i in range(3))  # copies: `out` may be `vec`
    # R(q) = I + 2w[u]× + 2[u]×², u = (x, y, z), written out row by row
    out[:, 0] = (1 - 2 * (y * y + z * z)) * vx + 2 * (x * y - w * z) * vy + 2 * (x * z + w * y) * vz
    out[:, 1] = 2 * (x * y + w * z) * vx + (1 - 2 * (x * x + z * z)) * vy + 2 * (y * z - w * x) * vz
    out[:, 2] = 2 * (x * z - w * y) * vx + 2 * (y * z + w * x) * vy + (1 - 2 * (x * x + y * y)) * vz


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


def conjugate(q: F64) -> F64:
    """q* (N, 4): the inverse rotation of a unit quaternion."""
    out: F64 = q * _CONJUGATE
    return out


_PASSES_MAX = 64  # children up to which each child's rows are found by one pass over the table
_ROWS = 32768  # stamps per block of a lookup
UNIT_TOLERANCE = 1e-12  # |q|² within this of 1: a logged quaternion used as it is


@dataclass(frozen=True)
class _Edge:
    parent: str
    t: I64  # (n,) sorted, unique
    p: F64  # (n, 3)
    q: F64  # (n, 4), unit (to UNIT_TOLERANCE), signs continuous
    clock: int  # edges sampled at the same stamps share a clock: their weights are found once a lookup


class OracleTree:
    """Frames and their parents from a Transforms table; `pose(target, frame, stamps)` looks up.

    The edges are views of the table's rows where a log gives each edge at evenly spaced rows (every TF
    message with one layout) and its quaternions unit with continuous signs: on the 1-hour robot log,
    copies would add 0.8 GB while the table lives."""

    def __init__(self, tf: Transforms, use_log_time: bool = False) -> None:
        stamps = tf.log_ns if use_log_time else tf.stamp_ns
        self.edges: dict[str, _Edge] = {}
        self.reparented: list[str] = []
        self._weights: dict[int, tuple[I64, I64, I64, F64]] = {}  # clock -> stamps looked up, i, j, w
        clocks: list[I64] = []
        for child_id, rows in _rows_by_child(tf.child):
            child = tf.frames[child_id]
            parents = tf.parent[rows]
            parent = int(parents[-1])
            sel: slice | I64 = rows
            if bool(np.any(parents != parent)):
                self.reparented.append(child)
                sel = _indices(rows, len(tf))[parents == parent]
            t = stamps[sel]
            if tf.static[sel].all():
                t, sel = np.zeros(1, dtype=np.int64), _indices(sel, len(tf))[-1:]
            elif not bool((t[1:] > t[:-1]).all()):  # out of order or repeated: sorted, first kept
                order = np.argsort(t, kind="stable")
                t, sel = t[order], _indices(sel, len(tf))[order]
                keep = np.ones(len(t), dtype=bool)
                keep[1:] = t[1:] != t[:-1]
                t, sel = t[keep], sel[keep]
            clock = next((k for k, c in enumerate(clocks) if np.array_equal(c, t)), len(clocks))
            if clock == len(clocks):
                clocks.append(t)
            self.edges[child] = _Edge(tf.frames[parent], clocks[clock], tf.translation[sel],
                                      _continuous_unit(tf.rotation[sel]), clock)  # fmt: skip

    def has(self, frame: str) -> bool:
        return frame in self.edges or any(e.parent == frame for e in self.edges.values())

    def chain(self, frame: str) -> list[str]:
        """frame, its parent, ..., the root."""
        out = [frame]
        while out[-1] in self.edges:
            out.append(self.edges[out[-1]].parent)
            if len(out) > 1000 or out[-1] in out[:-1]:
                raise InputError(f"TF has a cycle through frame {frame!r}")
        return out

    def root(self, frame: str) -> str:
        return self.chain(frame)[-1]

    def _edge_at(self, child: str, stamps: I64) -> tuple[F64, F64]:
        """The edge's pose at the stamps, (N, 3), (N, 4); a static edge's as (1, 3), (1, 4)."""
        e = self.edges[child]
        if len(e.t) == 1:
            return e.p, e.q
        i, j, w = self._weights_at(e, stamps)
        q = e.q[i] + w * (e.q[j] - e.q[i])
        return e.p[i] + w * (e.p[j] - e.p[i]), q / np.linalg.norm(q, axis=1, keepdims=True)

    def _weights_at(self, e: _Edge, stamps: I64) -> tuple[I64, I64, F64]:
        """The samples around each stamp and the weight of the later one, (N, 1); kept for the next
        edge on the same clock (a robot's joints come in one message: one search for all of them)."""
        kept = self._weights.get(e.clock)
        if kept is not None and kept[0] is stamps:
            return kept[1], kept[2], kept[3]
        i = np.clip(np.searchsorted(e.t, stamps, side="right") - 1, 0, len(e.t) - 1)
        j = np.minimum(i + 1, len(e.t) - 1)
        span = (e.t[j] - e.t[i]).astype(np.float64)
        w = np.divide((stamps - e.t[i]).astype(np.float64), span, out=np.zeros(len(stamps)), where=span > 0)
        w = np.clip(w, 0.0, 1.0)[:, None]
        self._weights = {e.clock: (stamps, i, j, w)}  # one block of stamps at a time
        return i, j, w

    def _compose(self, children: Sequence[str], stamps: I64) -> tuple[F64, F64]:
        """The pose of the first child's frame in the last child's parent, (N, 3), (N, 4), composed in
        blocks of rows: the temporaries of every edge stay a block's size (3.6 M rows on the 1-hour
        log: each whole-column one would be 0.1 GB)."""
        n = len(stamps)
        if all(len(self.edges[c].t) == 1 for c in children):
            p, q = self._compose_rows(children, stamps[:1])  # constant: one row, repeated
            return np.repeat(p, n, axis=0), np.repeat(q, n, axis=0)
        p, q = np.empty((n, 3)), np.empty((n, 4))
        for start in range(0, n, _ROWS):
            rows = slice(start, start + _ROWS)
            p[rows], q[rows] = self._compose_rows(children, stamps[rows])
        return p, q

    def _compose_rows(self, children: Sequence[str], stamps: I64) -> tuple[F64, F64]:
        """T = T_edge · T from the frame upwards, at `stamps` (one array for every edge: the edges on
        one clock share its weights). Static edges stay single rows (broadcast: the same values as
        repeated rows); the first edge is taken as is (T_edge · identity)."""
        if not children:
            return np.zeros((len(stamps), 3)), np.tile([1.0, 0.0, 0.0, 0.0], (len(stamps), 1))
        p, q = self._edge_at(children[0], stamps)
        for child in children[1:]:
            pe, qe = self._edge_at(child, stamps)
            p, q = rotate(qe, p) + pe, quat_mul(qe, q)
        return p, q

    def _in_root(self, frame: str, stamps: I64) -> tuple[F64, F64]:
        return self._compose(self.chain(frame)[:-1], stamps)

    def held(self, frames: Sequence[str], stamps: I64, slack_ns: int) -> list[str]:
        """Dynamic edges on the chains of `frames` that the stamps outrun by more than slack_ns (or two
        of the edge's sample intervals), where `_edge_at` holds the first or last pose: one line each."""
        out = []
        children = dict.fromkeys(c for f in frames if self.has(f) for c in self.chain(f)[:-1])
        for child in children:
            e = self.edges[child]
            if len(e.t) < 2 or not len(stamps):
                continue  # static (or one sample): constant by design
            slack = max(slack_ns, 2 * int(np.median(np.diff(e.t))))
            for what, late, rows in (
                ("ends", int(stamps[-1] - e.t[-1]), int((stamps > e.t[-1]).sum())),
                ("starts", int(e.t[0] - stamps[0]), int((stamps < e.t[0]).sum())),
            ):
                if late > slack:
                    side = "before the log ends" if what == "ends" else "after the log starts"
                    held = "last" if what == "ends" else "first"
                    out.append(f"TF {e.parent} -> {child} {what} {late / 1e9:.3f} s {side}: its {held} pose "
                               f"is held for {rows} rows")  # fmt: skip
        return out

    def ancestors(self, frame: str) -> list[str]:
        """The frames above `frame`, nearest first ([] for a root or an unknown frame)."""
        return self.chain(frame)[1:] if self.has(frame) else []

    def pose_below(self, ancestor: str, frame: str, stamps: I64) -> tuple[F64, F64]:
        """Pose of `frame` in `ancestor`, composed only from the edges between them (never an edge
        above `ancestor`, e.g. the robot's own odom -> base_link estimate). (N, 3), (N, 4).
        InputError if `ancestor` is not above `frame`."""
        if frame == ancestor:
            n = len(stamps)
            return np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        chain = self.chain(frame)
        if ancestor not in chain:
            raise InputError(f"frame {ancestor!r} is not above {frame!r} in the log's TF")
        return self._compose(chain[: chain.index(ancestor)], stamps)

    def pose(self, target: str, frame: str, stamps: I64) -> tuple[F64, F64]:
        """Pose of `frame` in `target` at each stamp: position (N, 3), rotation (N, 4).
        InputError if the frames are not in one tree."""
        for name in (target, frame):
            if not self.has(name):
                known = ", ".join(sorted(set(self.edges) | {e.parent for e in self.edges.values()})[:20])
                raise InputError(f"frame {name!r} is not in the log's TF (frames: {known})")
        if self.root(target) != self.root(frame):
            raise InputError(f"frames {target!r} and {frame!r} are not connected in the log's TF")
        pf, qf = self._in_root(frame, stamps)
        if target == self.root(frame):
            return pf, qf
        pt, qt = self._in_root(target, stamps)
        inv = conjugate(qt)
        return rotate(inv, pf - pt), quat_mul(inv, qf)


def _rows_by_child(child: I32) -> list[tuple[int, slice | I64]]:
    """Each child's rows of the table, in the order read, children by their first row. A slice (a view
    of the table, no copy) where the rows are evenly spaced, as in a log whose TF messages repeat one
    layout; a sort instead of a pass per child when there are many children."""
    counts = np.bincount(child) if len(child) else np.zeros(0, dtype=np.int64)
    ids = np.flatnonzero(counts)
    if len(ids) > _PASSES_MAX:
        by_child = np.argsort(child, kind="stable")
        groups = np.split(by_child, np.cumsum(counts[ids])[:-1])
    else:
        groups = [np.flatnonzero(child == c) for c in ids]
    out: list[tuple[int, slice | I64]] = []
    for rows in sorted(groups, key=lambda g: int(g[0])):
        step = int(rows[1] - rows[0]) if len(rows) > 1 else 1
        even = len(rows) < 2 or bool((np.diff(rows) == step).all())
        out.append((int(child[rows[0]]), slice(int(rows[0]), int(rows[-1]) + 1, step) if even else rows))
    return out


def _continuous_unit(q: F64) -> F64:
    """Unit quaternions with signs flipped where needed so that neighbours have a non-negative dot
    product (what nlerp needs): `q` itself (a view of the table, no copy) when it is so already, to
    UNIT_TOLERANCE (a lookup normalizes what it blends anyway), else a normalized copy."""
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    if len(q) and bool((dots >= 0).all()):
        norm2 = np.einsum("ij,ij->i", q, q)
        if float(np.abs(norm2 - 1.0).max()) <= UNIT_TOLERANCE:
            return q
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    flips = np.concatenate(([1.0], np.cumprod(np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0, -1, 1))))
    unit: F64 = q * flips[:, None]
    return unit


def _indices(rows: slice | I64, n: int) -> I64:
    """Row indices of a slice of an n-row table (an index array as it is)."""
    if isinstance(rows, slice):
        return np.arange(n)[rows]
    return rows


RATE_BLOCK = 32768  # kinematics._RATE_BLOCK


def _material_point(p: F64, q: F64, c: F64, h: int, T: float) -> tuple[F64, F64]:
    """The foot's material point at the contact point c (N, 3, foot frame) in the IMU frame, r = p + R c,
    and its velocity there, ṙ = ṗ + Ṙ c with c held: central differences over ±h rows (the CoP moving
    across the sole is not motion of the foot). p (N, 3), q (N, 4): the foot frame in the IMU frame."""
    n = len(p)
    r = p + rotate(q, c)
    if n < 2:
        return r, np.zeros_like(r)
    rate = np.empty_like(r)
    for start in range(0, n, RATE_BLOCK):  # in blocks: the rows gathered ahead and behind stay small
        idx = np.arange(start, min(start + RATE_BLOCK, n))
        hi, lo = np.minimum(idx + h, n - 1), np.maximum(idx - h, 0)
        ahead = p[hi] + rotate(q[hi], c[idx])
        behind = p[lo] + rotate(q[lo], c[idx])
        rate[idx] = (ahead - behind) / ((hi - lo)[:, None] * T)
    return r, rate
