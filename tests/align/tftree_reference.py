"""The TF lookups as main had them before issue 20's align work (kept as the oracle of
tests/align/test_tf_compose.py): every edge of a chain interpolated at every stamp, then composed row
by row, the tree's edges copied out of the table. Quaternions w, x, y, z; x_parent = R(q) x_child + p."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vsfs_cli.model.signals import F64, I64, Transforms


@dataclass(frozen=True)
class _Edge:
    parent: str
    t: I64  # (n,) sorted, unique
    p: F64  # (n, 3)
    q: F64  # (n, 4), signs continuous


def quat_mul(a: F64, b: F64) -> F64:
    """Hamilton product of (N, 4) w, x, y, z quaternions."""
    w1, x1, y1, z1 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    w2, x2, y2, z2 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    x = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    y = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    return np.stack([w, x, y, z], axis=-1)


def rotate(q: F64, v: F64) -> F64:
    """R(q) v for (N, 4) unit quaternions and (N, 3) vectors."""
    u, w = q[..., 1:], q[..., :1]
    t = 2.0 * cross(u, v)
    out: F64 = np.asarray(v + w * t + cross(u, t), dtype=np.float64)
    return out


def cross(a: F64, b: F64) -> F64:
    """np.cross of (..., 3) vectors, the same operations in the same order (so the same bits), without
    its generic axis handling: a third of its time on (N, 3) arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    shape = np.broadcast_shapes(a.shape, b.shape)
    out = np.empty(shape, dtype=np.result_type(a, b))
    np.multiply(a1, b2, out=out[..., 0])
    out[..., 0] -= a2 * b1
    np.multiply(a2, b0, out=out[..., 1])
    out[..., 1] -= a0 * b2
    np.multiply(a0, b1, out=out[..., 2])
    out[..., 2] -= a1 * b0
    return out


def _conj(q: F64) -> F64:
    conj: F64 = q * np.array([1.0, -1.0, -1.0, -1.0])
    return conj


class ReferenceTree:
    """Frames and their parents from a Transforms table; `pose(target, frame, stamps)` looks up."""

    def __init__(self, tf: Transforms, use_log_time: bool = False) -> None:
        stamps = tf.log_ns if use_log_time else tf.stamp_ns
        self.edges: dict[str, _Edge] = {}
        self.reparented: list[str] = []
        by_child = np.argsort(tf.child, kind="stable")  # each child's rows, in the order read
        cuts = np.flatnonzero(np.diff(tf.child[by_child])) + 1
        groups = sorted(np.split(by_child, cuts), key=lambda g: int(g[0]))  # by first row, as read
        for idx in groups if len(by_child) else ():
            child = tf.frames[int(tf.child[idx[0]])]
            parents = tf.parent[idx]
            if bool(np.any(parents != parents[-1])):
                self.reparented.append(child)
            parent = int(parents[-1])
            sel = idx[parents == parent]
            t = stamps[sel]
            static = tf.static[sel]
            if static.all():
                t = np.zeros(1, dtype=np.int64)
                sel = sel[-1:]
            order = np.argsort(t, kind="stable")
            t, sel = t[order], sel[order]
            keep = np.ones(len(t), dtype=bool)
            keep[1:] = t[1:] != t[:-1]
            q = tf.rotation[sel[keep]]
            q = q / np.linalg.norm(q, axis=1, keepdims=True)
            flips = np.concatenate(
                ([1.0], np.cumprod(np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0, -1, 1)))
            )
            self.edges[child] = _Edge(
                tf.frames[parent], t[keep], tf.translation[sel[keep]], q * flips[:, None]
            )

    def has(self, frame: str) -> bool:
        return frame in self.edges or any(e.parent == frame for e in self.edges.values())

    def chain(self, frame: str) -> list[str]:
        """frame, its parent, ..., the root."""
        out = [frame]
        while out[-1] in self.edges:
            out.append(self.edges[out[-1]].parent)
            if len(out) > 1000 or out[-1] in out[:-1]:
                raise ValueError(frame)
        return out

    def root(self, frame: str) -> str:
        return self.chain(frame)[-1]

    def _edge_at(self, child: str, stamps: I64) -> tuple[F64, F64]:
        e = self.edges[child]
        if len(e.t) == 1:
            return np.repeat(e.p, len(stamps), axis=0), np.repeat(e.q, len(stamps), axis=0)
        i = np.clip(np.searchsorted(e.t, stamps, side="right") - 1, 0, len(e.t) - 1)
        j = np.minimum(i + 1, len(e.t) - 1)
        span = (e.t[j] - e.t[i]).astype(np.float64)
        w = np.divide((stamps - e.t[i]).astype(np.float64), span, out=np.zeros(len(stamps)), where=span > 0)
        w = np.clip(w, 0.0, 1.0)[:, None]
        q = e.q[i] + w * (e.q[j] - e.q[i])
        return e.p[i] + w * (e.p[j] - e.p[i]), q / np.linalg.norm(q, axis=1, keepdims=True)

    def _in_root(self, frame: str, stamps: I64) -> tuple[F64, F64]:
        n = len(stamps)
        p, q = np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        for child in self.chain(frame)[:-1]:  # compose from the frame upwards: T = T_edge · T
            pe, qe = self._edge_at(child, stamps)
            p, q = rotate(qe, p) + pe, quat_mul(qe, q)
        return p, q

    def ancestors(self, frame: str) -> list[str]:
        """The frames above `frame`, nearest first ([] for a root or an unknown frame)."""
        return self.chain(frame)[1:] if self.has(frame) else []

    def pose_below(self, ancestor: str, frame: str, stamps: I64) -> tuple[F64, F64]:
        """Pose of `frame` in `ancestor`, composed only from the edges between them (never an edge
        above `ancestor`, e.g. the robot's own odom -> base_link estimate). (N, 3), (N, 4).
        ValueError if `ancestor` is not above `frame`."""
        if frame == ancestor:
            n = len(stamps)
            return np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        chain = self.chain(frame)
        if ancestor not in chain:
            raise ValueError(ancestor)
        n = len(stamps)
        p, q = np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        for child in chain[: chain.index(ancestor)]:
            pe, qe = self._edge_at(child, stamps)
            p, q = rotate(qe, p) + pe, quat_mul(qe, q)
        return p, q

    def pose(self, target: str, frame: str, stamps: I64) -> tuple[F64, F64]:
        """Pose of `frame` in `target` at each stamp: position (N, 3), rotation (N, 4).
        ValueError if the frames are not in one tree."""
        for name in (target, frame):
            if not self.has(name):
                raise ValueError(name)
        if self.root(target) != self.root(frame):
            raise ValueError(frame)
        pf, qf = self._in_root(frame, stamps)
        if target == self.root(frame):
            return pf, qf
        pt, qt = self._in_root(target, stamps)
        inv = _conj(qt)
        return rotate(inv, pf - pt), quat_mul(inv, qf)
