"""Looking up poses in logged TF (tf2_msgs/TFMessage), vectorized over many stamps.

The tree is taken as fixed (each child has one parent); each edge is interpolated at the query stamps
(translation linearly, rotation by nlerp), held beyond its first and last sample; static edges are
constant. Quaternions are w, x, y, z; a pose (p, q) maps child coordinates to parent: x_p = R(q) x_c + p.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vsfs_cli.errors import InputError
from vsfs_cli.model.rotation import conjugate, quat_mul, rotate
from vsfs_cli.model.signals import F64, I32, I64, Transforms

_PASSES_MAX = 64  # children up to which each child's rows are found by one pass over the table
_ROWS = 32768  # stamps per block of a lookup
# chains kept for the next lookup while they fit in this: the 5-minute robot log's four (17 MB each) do;
# the hour's (200 MB each) are composed afresh, as its align stage is near its memory goal (2.5 GB)
_KEEP_BYTES = 128 * 2**20
UNIT_TOLERANCE = 1e-12  # |q|² within this of 1: a logged quaternion used as it is


@dataclass(frozen=True)
class _Edge:
    parent: str
    t: I64  # (n,) sorted, unique
    p: F64  # (n, 3)
    q: F64  # (n, 4), unit (to UNIT_TOLERANCE), signs continuous
    clock: int  # edges sampled at the same stamps share a clock: their weights are found once a lookup


class TfTree:
    """Frames and their parents from a Transforms table; `pose(target, frame, stamps)` looks up.

    The edges are views of the table's rows where a log gives each edge at evenly spaced rows (every TF
    message with one layout) and its quaternions unit with continuous signs: on the 1-hour robot log,
    copies would add 0.8 GB while the table lives. Their stamps are one copy a clock (the edges of one
    message share it): a clock's view would keep all the table's stamps alive, 7 times as many."""

    def __init__(self, tf: Transforms, use_log_time: bool = False) -> None:
        stamps = tf.log_ns if use_log_time else tf.stamp_ns
        self.edges: dict[str, _Edge] = {}
        self.reparented: list[str] = []
        self._weights: dict[int, tuple[I64, tuple[I64, F64, int, int]]] = {}  # clock -> stamps, weights
        self._composed: dict[tuple[str, ...], tuple[I64, F64, F64]] = {}  # chain -> stamps, p, q
        self._steps: dict[int, int] = {}  # clock -> its median sample interval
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
            if clock == len(clocks):  # its own copy: a view every k-th row would hold the table's stamps
                clocks.append(np.ascontiguousarray(t))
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

    def median_step(self, child: str) -> int:
        """The median interval (ns) of the edge's samples, found once for all edges on its clock."""
        e = self.edges[child]
        if e.clock not in self._steps:
            self._steps[e.clock] = int(np.median(np.diff(e.t))) if len(e.t) > 1 else 0
        return self._steps[e.clock]

    def root(self, frame: str) -> str:
        return self.chain(frame)[-1]

    def _edge_at(self, child: str, stamps: I64) -> tuple[F64, F64]:
        """The edge's pose at the stamps, (N, 3), (N, 4) (views of one (N, 7) array); a static edge's as
        (1, 3), (1, 4). Each sample's step to the next is taken once for the samples the block spans
        (half the rows on a 1 kHz grid over 500 Hz TF), then gathered: p_i + w (p_j - p_i) as the
        generic blend has it, with j = i + 1 (or j = i, a step of +0.0, at the last sample)."""
        e = self.edges[child]
        if len(e.t) == 1:
            return e.p, e.q
        i, w, lo, hi = self._weights_at(e, stamps)
        near = np.empty((hi - lo, 7))  # the samples the block spans, p and q side by side, contiguous
        near[:, :3] = e.p[lo:hi]
        near[:, 3:] = e.q[lo:hi]
        step = np.empty_like(near)
        np.subtract(near[1:], near[:-1], out=step[:-1])
        step[-1] = 0.0  # only the last sample (i = j) reaches this row: j - i = 0 there
        out = step.take(i, axis=0)
        out *= w
        out += near.take(i, axis=0)
        q = out[:, 3:]
        q /= _norms(q)
        return out[:, :3], q

    def _weights_at(self, e: _Edge, stamps: I64) -> tuple[I64, F64, int, int]:
        """Per stamp the sample at or before it (relative to `lo`) and the weight of the next one,
        (N, 1), with the samples [lo, hi) the stamps span; kept for the next edge on the same clock (a
        robot's joints come in one message: one search for all of them)."""
        kept = self._weights.get(e.clock)
        if kept is not None and kept[0] is stamps:
            return kept[1]
        i = np.clip(np.searchsorted(e.t, stamps, side="right") - 1, 0, len(e.t) - 1)
        j = np.minimum(i + 1, len(e.t) - 1)
        span = (e.t[j] - e.t[i]).astype(np.float64)
        w = np.divide((stamps - e.t[i]).astype(np.float64), span, out=np.zeros(len(stamps)), where=span > 0)
        w = np.clip(w, 0.0, 1.0)[:, None]
        lo, hi = int(i.min()), int(j.max()) + 1
        i -= lo
        self._weights = {e.clock: (stamps, (i, w, lo, hi))}  # one block of stamps at a time
        return i, w, lo, hi

    def _compose(
        self, children: Sequence[str], stamps: I64, keep: bool = True, then: Sequence[str] = ()
    ) -> tuple[F64, F64]:
        """The pose of the first child's frame in the last child's parent, (N, 3), (N, 4), composed in
        blocks of rows: the temporaries of every edge stay a block's size (3.6 M rows on the 1-hour log:
        each whole-column one would be 0.1 GB). A chain composed before at the same stamps is reused
        (read-only), and a longer one starts from it: the world pose of a foot is its base -> foot
        pose with the base's edge on top, the same operations in the same order. keep=False: the chain
        is not kept (a caller that looks up a long grid in blocks asks for no block twice). then: the
        edges above the last child that the caller's next lookup adds (`pose_below`'s keep_root):
        composed in the same pass over the rows, and that longer chain kept instead of this one."""
        n = len(stamps)
        if all(len(self.edges[c].t) == 1 for c in children):
            p, q = self._compose_rows(children, stamps[:1])  # constant: one row, repeated
            return np.repeat(p, n, axis=0), np.repeat(q, n, axis=0)
        done = next((k for k in range(len(children), 0, -1) if self._kept(children[:k], stamps)), 0)
        if then and keep and not done:
            return self._compose_and_extend(children, then, stamps)
        if done == len(children):
            _, p, q = self._composed[tuple(children)]
            return p, q
        below = self._composed[tuple(children[:done])] if done else None
        p, q = np.empty((n, 3)), np.empty((n, 4))
        for start in range(0, n, _ROWS):
            rows = slice(start, start + _ROWS)
            first = (below[1][rows], below[2][rows]) if below is not None else (None, None)
            p[rows], q[rows] = self._compose_rows(children[done:], stamps[rows], *first)
        if done:  # its one reuse: extended once (a foot's world pose), not kept beside the longer chain
            del self._composed[tuple(children[:done])]
        kept = sum(k[1].nbytes + k[2].nbytes for k in self._composed.values())
        if keep and kept + p.nbytes + q.nbytes <= _KEEP_BYTES:
            p.flags.writeable = q.flags.writeable = False  # kept for the next lookup: nobody may change it
            self._composed[tuple(children)] = (stamps, p, q)
        return p, q

    def _compose_and_extend(
        self, children: Sequence[str], then: Sequence[str], stamps: I64
    ) -> tuple[F64, F64]:
        """`_compose(children)`, and in the same pass over each block of rows `children + then`, the
        longer chain kept (if it fits) for the next lookup: the block's rows of the shorter chain are
        its start, as when it is extended later from the kept one (the same operations, the same
        bits), but the block's stamps are searched once for the edges of one clock, not twice, and the
        shorter chain is neither stored nor read again."""
        n = len(stamps)
        p, q = np.empty((n, 3)), np.empty((n, 4))
        longer_p, longer_q = np.empty((n, 3)), np.empty((n, 4))
        for start in range(0, n, _ROWS):
            rows = slice(start, start + _ROWS)
            at = stamps[rows]  # one array for both: its weights are found once per clock
            p[rows], q[rows] = block = self._compose_rows(children, at)
            longer_p[rows], longer_q[rows] = self._compose_rows(then, at, *block)
        kept = sum(k[1].nbytes + k[2].nbytes for k in self._composed.values())
        if kept + longer_p.nbytes + longer_q.nbytes <= _KEEP_BYTES:
            longer_p.flags.writeable = longer_q.flags.writeable = False
            self._composed[(*children, *then)] = (stamps, longer_p, longer_q)
        return p, q

    def _kept(self, children: Sequence[str], stamps: I64) -> bool:
        kept = self._composed.get(tuple(children))
        return kept is not None and kept[0] is stamps

    def _compose_rows(
        self, children: Sequence[str], stamps: I64, p: F64 | None = None, q: F64 | None = None
    ) -> tuple[F64, F64]:
        """T = T_edge · T from the frame upwards, at `stamps` (one array for every edge: the edges on
        one clock share its weights), starting from (p, q) if given. Static edges stay single rows
        (broadcast: the same values as repeated rows); without (p, q) the first edge is taken as is
        (T_edge · identity)."""
        if p is None or q is None:
            if not children:
                return np.zeros((len(stamps), 3)), np.tile([1.0, 0.0, 0.0, 0.0], (len(stamps), 1))
            p, q = self._edge_at(children[0], stamps)
            children = children[1:]
        for child in children:
            pe, qe = self._edge_at(child, stamps)
            moved = rotate(qe, p)
            moved += pe
            p, q = moved, quat_mul(qe, q)
        return p, q

    def _in_root(self, frame: str, stamps: I64, keep: bool = True) -> tuple[F64, F64]:
        return self._compose(self.chain(frame)[:-1], stamps, keep)

    def held(self, frames: Sequence[str], stamps: I64, slack_ns: int) -> list[str]:
        """Dynamic edges on the chains of `frames` that the stamps outrun by more than slack_ns (or two
        of the edge's sample intervals), where `_edge_at` holds the first or last pose: one line each."""
        out = []
        children = dict.fromkeys(c for f in frames if self.has(f) for c in self.chain(f)[:-1])
        for child in children:
            e = self.edges[child]
            if len(e.t) < 2 or not len(stamps):
                continue  # static (or one sample): constant by design
            slack = max(slack_ns, 2 * self.median_step(child))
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

    def pose_below(
        self, ancestor: str, frame: str, stamps: I64, keep: bool = True, keep_root: bool = False
    ) -> tuple[F64, F64]:
        """Pose of `frame` in `ancestor`, composed only from the edges between them (never an edge
        above `ancestor`, e.g. the robot's own odom -> base_link estimate). (N, 3), (N, 4).
        InputError if `ancestor` is not above `frame`. keep: see `_compose`. keep_root (with keep):
        the caller looks up `frame` in the root next (`pose`, the wrench's world turn): its pose there
        is composed in the same pass and kept, this one is not."""
        if frame == ancestor:
            n = len(stamps)
            return np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        chain = self.chain(frame)
        if ancestor not in chain:
            raise InputError(f"frame {ancestor!r} is not above {frame!r} in the log's TF")
        below = chain.index(ancestor)
        return self._compose(chain[:below], stamps, keep, chain[below:-1] if keep_root else ())

    def pose(self, target: str, frame: str, stamps: I64, keep: bool = True) -> tuple[F64, F64]:
        """Pose of `frame` in `target` at each stamp: position (N, 3), rotation (N, 4).
        InputError if the frames are not in one tree. keep: see `_compose`."""
        for name in (target, frame):
            if not self.has(name):
                known = ", ".join(sorted(set(self.edges) | {e.parent for e in self.edges.values()})[:20])
                raise InputError(f"frame {name!r} is not in the log's TF (frames: {known})")
        if self.root(target) != self.root(frame):
            raise InputError(f"frames {target!r} and {frame!r} are not connected in the log's TF")
        pf, qf = self._in_root(frame, stamps, keep)
        if target == self.root(frame):
            return pf, qf
        pt, qt = self._in_root(target, stamps, keep)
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


def _norms(q: F64) -> F64:
    """|q| per row, (N, 1): np.linalg.norm(q, axis=1)'s sum of squares in its order, column by column."""
    out = q[:, 0] * q[:, 0]
    for k in range(1, 4):
        out += q[:, k] * q[:, k]
    np.sqrt(out, out=out)
    norms: F64 = out[:, None]
    return norms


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
