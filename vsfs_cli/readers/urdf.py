"""Kinematics without /tf: the URDF's joints and /joint_states -> the same `Transforms` table TF gives.

Many robots log /joint_states and /robot_description (the URDF, a latched std_msgs/String) and leave
TF out; robot_state_publisher would have turned the two into /tf. Here the same happens offline, for
every sample at once: `parse_urdf` reads the kinematic tree (joint types, axes, origins, parents, mimic
joints), `joint_transforms` computes each joint's transform for all the messages with numpy and
returns them as TF rows (fixed joints as static edges), so align/tftree.py and align/kinematics.py
read them exactly as they read a robot's TF. Only the joints on the chains above the frames the
analysis may look up (`model.frames.needed_edges`: the feet, the IMU, the wrench frames) are kept.

The URDF is parsed with the standard library's XML parser: its kinematic part is a handful of
elements (README, Kinematics from joint states, says why no URDF library is a dependency;
tests/readers/test_urdf_fk.py checks the parse and the transforms against yourdfpy's).

A joint's transform, child link to parent link (URDF convention): x_parent = T_origin · T_motion(q)
· x_child, T_origin = (xyz, R = Rz(yaw) Ry(pitch) Rx(roll)); revolute and continuous: a rotation by q
about the unit axis; prismatic: a translation by q along it; fixed: identity.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from vsfs_cli.model.frames import maybe_foot, needed_edges
from vsfs_cli.model.rotation import quat_mul, rotate
from vsfs_cli.model.signals import F64, I64, JointStates, Transforms

MOVING = ("revolute", "continuous", "prismatic")
JOINT_TYPES = (*MOVING, "fixed", "floating", "planar")


class UrdfError(ValueError):
    """The URDF cannot be used; the message says what and where (the caller adds the source)."""


@dataclass(frozen=True)
class Joint:
    """One URDF joint: child link `child` in parent link `parent`."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    quat: tuple[float, float, float, float]  # the origin's rotation, w, x, y, z
    axis: tuple[float, float, float]  # unit vector in the joint frame
    mimic: tuple[str, float, float] | None = None  # (joint, multiplier, offset): q = m·q_joint + offset

    def same_as(self, other: Joint, tol: float = 1e-6) -> bool:
        """The same joint, its numbers to `tol` (text rounding), the origin's rotation up to its sign."""
        names = (self.name, self.type, self.parent, self.child, self.mimic and self.mimic[0])
        if names != (other.name, other.type, other.parent, other.child, other.mimic and other.mimic[0]):
            return False

        def close(a: Iterable[float], b: Iterable[float]) -> bool:
            return bool(np.allclose(tuple(a), tuple(b), rtol=0, atol=tol))

        mimic = self.mimic is None or other.mimic is None or close(self.mimic[1:], other.mimic[1:])
        turn = close(self.quat, other.quat) or close(self.quat, (-q for q in other.quat))
        return mimic and turn and close(self.xyz, other.xyz) and close(self.axis, other.axis)


@dataclass(frozen=True)
class Urdf:
    name: str
    joints: tuple[Joint, ...]

    def joint(self, child: str) -> Joint | None:
        return next((j for j in self.joints if j.child == child), None)

    def differences(self, other: Urdf) -> list[str]:
        """What of the kinematics differs from `other`'s, in words (empty: the same robot to 1e-6: a
        copy written with other rounding or formatting is the same)."""
        out = [f"robot {self.name!r} against {other.name!r}"] if self.name != other.name else []
        mine, theirs = {j.name: j for j in self.joints}, {j.name: j for j in other.joints}
        for what, names in (("joints only here", mine.keys() - theirs.keys()),
                            ("joints only there", theirs.keys() - mine.keys()),
                            ("joints that differ", {n for n in mine.keys() & theirs.keys()
                                                    if not mine[n].same_as(theirs[n])})):  # fmt: skip
            if names:
                out.append(f"{what}: {', '.join(sorted(names)[:3])}{' ...' if len(names) > 3 else ''}")
        return out


def rpy_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """URDF's rpy (fixed axes x, then y, then z: R = Rz Ry Rx) as a w, x, y, z quaternion."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)  # fmt: skip


def _floats(text: str | None, n: int, default: tuple[float, ...], where: str) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"{where}: {text!r} is not {n} numbers")
    return values


@lru_cache(maxsize=8)
def parse_urdf(text: str) -> Urdf:
    """The kinematic tree of a URDF document. UrdfError naming the bad element."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise UrdfError(f"not valid XML ({err})") from None
    if root.tag != "robot":
        raise UrdfError(f"the root element is <{root.tag}>, a URDF's is <robot>")
    links = {link.get("name") for link in root.findall("link")}
    joints: list[Joint] = []
    parent_of: dict[str, str] = {}
    for el in root.findall("joint"):
        name = el.get("name") or ""
        where = f"joint {name!r}"
        kind = el.get("type") or ""
        if not name or kind not in JOINT_TYPES:
            raise UrdfError(f"{where}: type {kind!r} (use one of {', '.join(JOINT_TYPES)})" if name
                            else "a <joint> without a name")  # fmt: skip
        parent, child = el.find("parent"), el.find("child")
        p = parent.get("link") if parent is not None else None
        c = child.get("link") if child is not None else None
        if not p or not c:
            raise UrdfError(f"{where}: needs <parent link=...> and <child link=...>")
        for link in (p, c):
            if link not in links:
                raise UrdfError(f"{where}: link {link!r} is not a <link> of the robot")
        if c in parent_of:
            raise UrdfError(f"link {c!r} is the child of two joints")
        parent_of[c] = p
        origin = el.find("origin")
        xyz = _floats(origin.get("xyz") if origin is not None else None, 3, (0.0, 0.0, 0.0), f"{where} xyz")
        rpy = _floats(origin.get("rpy") if origin is not None else None, 3, (0.0, 0.0, 0.0), f"{where} rpy")
        axis_el = el.find("axis")
        axis = np.asarray(_floats(axis_el.get("xyz") if axis_el is not None else None, 3, (1.0, 0.0, 0.0),
                                  f"{where} axis"))  # fmt: skip
        norm = float(np.linalg.norm(axis))
        if kind in MOVING and norm < 1e-9:
            raise UrdfError(f"{where}: the axis is zero")
        mimic_el = el.find("mimic")
        mimic = None
        if mimic_el is not None:
            of = mimic_el.get("joint")
            if not of:
                raise UrdfError(f"{where}: <mimic> names no joint")
            m = _floats(mimic_el.get("multiplier"), 1, (1.0,), f"{where} mimic multiplier")[0]
            off = _floats(mimic_el.get("offset"), 1, (0.0,), f"{where} mimic offset")[0]
            mimic = (of, m, off)
        unit = tuple(float(v) for v in axis / norm) if norm > 0 else (1.0, 0.0, 0.0)
        joints.append(Joint(name, kind, p, c, xyz, rpy_quat(*rpy), unit, mimic))  # type: ignore[arg-type]
    for c in parent_of:  # a cycle: walking up never ends at a root
        seen = {c}
        while c in parent_of:
            c = parent_of[c]
            if c in seen:
                raise UrdfError(f"the joints form a cycle through link {c!r}")
            seen.add(c)
    names = {j.name for j in joints}
    for j in joints:
        if j.mimic is not None and j.mimic[0] not in names:
            raise UrdfError(f"joint {j.name!r} mimics {j.mimic[0]!r}, which is not a joint of the robot")
    return Urdf(root.get("name") or "", tuple(joints))


def needed_joints(urdf: Urdf, frames: Iterable[str]) -> list[Joint]:
    """The joints on the chains from `frames` (and every link named like a foot) up to the root."""
    keep = needed_edges([j.parent for j in urdf.joints], [j.child for j in urdf.joints], frames)
    return [j for j in urdf.joints if j.child in keep]


def _axis_angle(axis: tuple[float, float, float], angle: F64) -> F64:
    q = np.empty((len(angle), 4))
    half = angle / 2
    q[:, 0] = np.cos(half)
    s = np.sin(half)
    for k in range(3):
        q[:, 1 + k] = axis[k] * s
    return q


def _source(
    joint: Joint, states: JointStates, column: dict[str, int], where: str
) -> tuple[F64, float, float]:
    """The column of `states` that moves `joint` (a view), and its mimic multiplier and offset."""
    source, m, off = joint.mimic if joint.mimic is not None else (joint.name, 1.0, 0.0)
    j = column.get(source)
    if j is None:
        shown = ", ".join(states.names[:12]) + (" ..." if len(states.names) > 12 else "")
        raise UrdfError(f"joint {source!r} ({joint.parent} -> {joint.child}) moves a foot or the IMU, but "
                        f"{where} has no such joint (it has: {shown or 'none'}); log it, or give the "
                        f"URDF that matches the log with --urdf")  # fmt: skip
    return states.position[:, j], m, off


FK_BLOCK = 1 << 16  # rows of one edge made at a time: the temporaries stay small on an hour (1.8M rows)


@dataclass(eq=False)
class JointEdge:
    """One edge of the joints' TF: a joint, or two edges composed into one (`of`), at its samples
    (`stamp`, `log`; a static edge has one row). Its values are made on demand, a block of rows at
    a time, so no joint's transforms are held whole: only the table's rows are (`edges_table`)."""

    parent: str
    child: str
    stamp: I64
    log: I64
    static: bool
    joint: Joint | None = None
    q: tuple[F64, float, float, I64 | None] | None = None  # a moving joint's column, mimic, its rows
    of: tuple[JointEdge, JointEdge] | None = None

    def values(self, a: int, b: int) -> tuple[F64, F64]:
        """Translation and rotation of rows a:b, (b - a, 3) and (b - a, 4), or one row of each where
        they are the same at every row (a static edge, a revolute joint's translation)."""
        if self.of is not None:
            first, then = self.of
            p1, q1 = first.values(0, 1) if first.static else first.values(a, b)
            p2, q2 = then.values(0, 1) if then.static else then.values(a, b)
            return p1 + rotate(q1, p2), quat_mul(q1, q2)  # the second edge in the first's frame
        assert self.joint is not None
        origin_p, origin_q = np.asarray(self.joint.xyz)[None, :], np.asarray(self.joint.quat)[None, :]
        if self.q is None:  # fixed
            return origin_p, origin_q
        column, m, off, rows = self.q
        angle: F64 = (column[a:b] if rows is None else column[rows[a:b]]) * m + off
        if self.joint.type == "prismatic":
            rot = np.broadcast_to(origin_q, (len(angle), 4))
            return origin_p + rotate(origin_q, np.outer(angle, self.joint.axis)), rot
        turn = _axis_angle(self.joint.axis, angle)
        # most joints have no turn of their own at the origin
        return origin_p, turn if self.joint.quat == (1.0, 0.0, 0.0, 0.0) else quat_mul(origin_q, turn)


def _collapse(edges: list[JointEdge], keep: set[str]) -> list[JointEdge]:
    """Chains of joints through links nobody looks up (thigh, shank: not in `keep`, one joint below
    them) composed into one edge at the joints' common samples: the same poses at every sample, and
    half the edges for align to interpolate and compose on the 1 kHz grid. Between samples the
    composed rotation is interpolated as one (as a robot's TF of a multi-axis joint link is)."""
    edges = list(edges)
    while True:
        below: dict[str, list[int]] = {}
        for k, edge in enumerate(edges):
            below.setdefault(edge.parent, []).append(k)
        for k, first in enumerate(edges):
            under = below.get(first.child, [])
            if first.child in keep or len(under) != 1:
                continue
            then = edges[under[0]]
            if not (first.static or then.static or np.array_equal(first.stamp, then.stamp)):
                continue  # samples of their own (a joint some messages leave out): kept apart
            at = then if first.static else first
            merged = JointEdge(first.parent, then.child, at.stamp, at.log, first.static and then.static,
                               of=(first, then))  # fmt: skip
            edges = [x for j, x in enumerate(edges) if j not in (k, under[0])] + [merged]
            break
        else:
            return edges


def joint_edges(urdf: Urdf, states: JointStates, frames: Iterable[str], where: str) -> list[JointEdge]:
    """The edges of the joints on the needed chains (see `needed_joints`), composed along the chains
    (`_collapse`): the moving ones at every message that gives their position, the fixed ones as
    static rows; a floating or planar joint (a world link above the base) is left out. UrdfError when
    a moving joint on those chains is not in `states` (`where`: the topic, for the message)."""
    joints = needed_joints(urdf, frames)
    column = {name: j for j, name in enumerate(states.names)}
    edges: list[JointEdge] = []
    for joint in joints:
        if joint.type in ("floating", "planar"):
            continue  # world -> base: the robot's estimate (TF's odom -> base_link if logged), not a joint
        if joint.type == "fixed":
            t0 = states.stamp_ns[:1] if len(states) else np.zeros(1, np.int64)
            edges.append(JointEdge(joint.parent, joint.child, t0, states.log_ns[:1], True, joint))
            continue
        source, m, off = _source(joint, states, column, where)
        ok = np.isfinite(source * m + off)
        if ok.all():  # the common case: the joint in every message, its samples the messages'
            edges.append(JointEdge(joint.parent, joint.child, states.stamp_ns, states.log_ns, False, joint,
                                   (source, m, off, None)))  # fmt: skip
            continue
        rows = np.flatnonzero(ok)
        edges.append(JointEdge(joint.parent, joint.child, states.stamp_ns[rows], states.log_ns[rows], False,
                               joint, (source, m, off, rows)))  # fmt: skip
    return _collapse(edges, {*frames, *(j.child for j in joints if maybe_foot(j.child))})


def edges_table(edges: list[JointEdge], tf: Transforms | None = None) -> Transforms:
    """The edges' rows as a TF table, after `tf`'s rows if given (an edge whose child `tf` already
    has keeps `tf`'s rows). Built in one allocation, each edge's rows made block by block."""
    names = dict.fromkeys(n for e in edges for n in (e.parent, e.child))
    if tf is not None:
        have = {tf.frames[i] for i in np.unique(tf.child).tolist()}
        edges = [e for e in edges if e.child not in have]
        names = dict.fromkeys(tf.frames) | names
    index = {n: i for i, n in enumerate(names)}
    first = len(tf) if tf is not None else 0
    total = first + sum(len(e.stamp) for e in edges)
    parent, child = np.empty(total, np.int32), np.empty(total, np.int32)
    stamp, log = np.empty(total, np.int64), np.empty(total, np.int64)
    trans, rot, static = np.empty((total, 3)), np.empty((total, 4)), np.empty(total, bool)
    if tf is not None:  # its frames come first, in its order: its ids stand
        for out, col in ((parent, tf.parent), (child, tf.child), (stamp, tf.stamp_ns), (log, tf.log_ns),
                         (trans, tf.translation), (rot, tf.rotation), (static, tf.static)):  # fmt: skip
            out[:first] = col
    at = first
    for e in edges:
        k = len(e.stamp)
        parent[at : at + k], child[at : at + k] = index[e.parent], index[e.child]
        stamp[at : at + k], log[at : at + k], static[at : at + k] = e.stamp, e.log, e.static
        for a in range(0, k, FK_BLOCK):
            b = min(k, a + FK_BLOCK)
            trans[at + a : at + b], rot[at + a : at + b] = e.values(a, b)
        at += k
    return Transforms(tuple(names), parent, child, stamp, log, trans, rot, static)


def joint_transforms(urdf: Urdf, states: JointStates, frames: Iterable[str], where: str) -> Transforms:
    """TF rows of the joints on the needed chains: `joint_edges` as a table (`edges_table`)."""
    return edges_table(joint_edges(urdf, states, frames, where))
