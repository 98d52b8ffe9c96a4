"""Each foot's contact point in the IMU frame, from the encoders' TF: the fused detector's kinematics.

Frames (each can be set under [channels]; the defaults are found from the tree):
- base: `base_frame`, else the nearest frame above both feet that is not a world frame (world, map,
  odom): robot_state_publisher's root link, usually base_link.
- feet: `left_frame` / `right_frame`, else the wrench's frame_id when TF holds it below the base, else
  the one frame below the base named like that foot (l_sole, left_foot, r_ankle, ...).
- IMU: `imu_frame`, else the IMU message's frame_id. Missing from TF, or not below the base: taken as
  the base frame, with a warning (an IMU mounted away from the base link then adds ω × offset to every
  contact-point velocity). Fixed to the base away from its origin: `Kinematics.lever` (`imu_lever`
  alone for the paper's detector), with which the core carries the IMU's acceleration to the base's
  origin (core.lever).
Only the edges below the base are used. odom -> base_link is the robot's own estimate, often leg
odometry that assumes the stance foot is fixed: the very slips we look for fool it, so it is never read.
The contact point is the foot's centre of pressure, on the sole ft_sensor_height below the foot frame
(from the wrench's torques; without them the point below the frame), and its velocity that of the
foot's material point there: a stuck foot that rolls onto its toe has a still toe and a moving heel.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from functools import partial

import numpy as np

from vsfs_cli.align.tftree import TfTree
from vsfs_cli.errors import InputError
from vsfs_cli.model.frames import FOOT_WORDS, is_world, named_like_foot
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.rotation import apply_matrices, conjugate, cross, matrices, normalized, quat_mul, rotate
from vsfs_cli.model.signals import F64, I64, Bool

NO_KINEMATICS = "kinematic evidence not used"  # how every such warning starts
TF_HOLD_WARN_NS = 50_000_000
RATE_ROWS = 5  # foot velocities by central differences over at least ±5 rows (10 ms)
CONTACT_MIN_N = 10.0  # N of F_z: below it the centre of pressure is noise
MAX_COP_M = 0.3  # a centre of pressure farther than this from the foot frame is noise too
# a CoP is placed from the wrench at this share of the foot's stance load or more (about a centimetre
# off on the bench), else held from the nearest such row within COP_HOLD_NS (`_held_from_load`)
TRUSTED_SHARE = 0.5
COP_HOLD_NS = 20_000_000
_RATE_BLOCK = 32768  # rows per block of the contact-point rates
_LEG_ROWS = 16 * _RATE_BLOCK  # rows per block of a foot's kinematics (one block: a grid of 8.7 min)
COARSE_TF_NS = 12_000_000  # TF slower than ~80 Hz: the contact-point velocity is smoothed over its period
# A gap between an edge's samples longer than this many of its median intervals is a hole (a node's
# restart, a full queue, a bag split): across it the kinematics would be invented (interpolated or held
# poses), so its rows get none (NaN). The robot and bench logs' own spread stays below 2 medians (their
# longest interval: 1.05x the median at 500 Hz, 1.97x on the 5-minute robot log): 8 leaves a bursty
# publisher room, while a hole that long is still shorter than the shortest slip the label keeps.
HOLE_PERIODS = 8


@dataclass(frozen=True)
class Wrench:
    """A foot's wrench on the grid as the sensor gave it: force, torque (N, 3) or None, its frame."""

    force: F64
    torque: F64 | None
    frame: str


@dataclass(frozen=True)
class Kinematics:
    """Per foot, in the IMU frame: the contact point (N, 3), m, and the velocity of the foot's material
    point there (N, 3), m/s."""

    left: F64
    right: F64
    left_rate: F64
    right_rate: F64
    frames: str  # "base: imu, left, right"
    tf_period_ns: int  # the longest median interval of the base -> foot edges' samples (0: static)
    lever: F64 | None = None  # (3,) the base's origin in the IMU frame, m, if TF fixes the IMU away from it
    holes: Holes | None = None  # the TF's holes, whose rows have no contact point (NaN): `find_holes`


@dataclass(frozen=True)
class Holes:
    """The TF's holes on the grid: gaps of a base -> foot edge longer than `limit_ns` (HOLE_PERIODS of
    its median interval), within the log or at its start or end. spans: [first, last] stamp (ns) of the
    grid rows in each (sorted, disjoint), rows: how many rows they hold."""

    limit_ns: int
    spans: tuple[tuple[int, int], ...]
    rows: int


def _below(tree: TfTree, frame: str, base: str) -> bool:
    return tree.has(frame) and (frame == base or base in tree.ancestors(frame))


def _edges_between(tree: TfTree, base: str, frame: str) -> list[str]:
    """The children of the edges from `frame` up to `base`."""
    chain = tree.chain(frame)
    return chain[: chain.index(base)]


def _default_base(tree: TfTree, left: str, right: str) -> str | None:
    above_right = set(tree.chain(right))
    for frame in tree.chain(left):
        if frame in above_right:
            return None if is_world(frame) else frame
    return None


def _named_foot(tree: TfTree, leg: str, base: str, exclude: str = "") -> str | None:
    """The frame below `base` named like the foot of `leg`, by FOOT_WORDS preference; None if none or
    several of the best kind."""
    frames = sorted(set(tree.edges) | {e.parent for e in tree.edges.values()})
    below = [f for f in frames if f != exclude and f != base and _below(tree, f, base)]
    for word in FOOT_WORDS:
        found = [f for f in below if named_like_foot(f, leg, word)]
        if len(found) == 1:
            return found[0]
        if len(found) > 1:  # l_foot above l_sole: the lowest one is the contact
            lowest = [f for f in found if not any(f in tree.ancestors(g) for g in found)]
            return lowest[0] if len(lowest) == 1 else None
    return None


def _foot_frame(tree: TfTree, leg: str, channels: ChannelParams, wrench_frame: str) -> str | None:
    given = getattr(channels, f"{leg}_frame")
    if given:
        if not tree.has(given):
            raise InputError(f"[channels] {leg}_frame = {given!r} is not in the log's TF")
        return str(given)
    if wrench_frame and tree.has(wrench_frame) and not is_world(wrench_frame):
        return wrench_frame
    return None


def foot_kinematics(
    tree: TfTree,
    stamps: I64,
    channels: ChannelParams,
    imu_frame_id: str,
    wrenches: Mapping[str, Wrench],
    imu_quat: F64 | None,
    ft_sensor_height: float,
    keep: bool = True,
    poses: dict[str, tuple[F64, F64]] | None = None,
    given: Mapping[str, tuple[F64, F64]] | None = None,
) -> tuple[Kinematics | None, list[str]]:
    """The contact points on the grid `stamps`, or None (with the reason as a warning) when the tree
    holds no base -> foot transforms. InputError when a configured frame does not fit the tree.
    wrenches: per leg, on the grid, in the sensor's frame; imu_quat (N, 4): for wrenches in the world.
    stamps: where the TF is looked up, one per row of the wrenches (the grid's own, or the grid's on
    the TF's clock: grid.py's second pass once the TF's lag is known). keep: the tree may keep the
    chains looked up for world_feet (not for a second pass at other stamps). poses: filled with each
    leg's base -> foot pose on `stamps` when the grid is looked up in one block (`_leg_points`), for
    that second pass; given: each leg's base -> foot pose at `stamps`, used instead of composing the
    foot's chain there (the second pass's: the first pass's poses shifted, `poses_delayed`)."""
    base, feet = _base_and_feet(tree, channels, {leg: w.frame for leg, w in wrenches.items()})
    if not base:
        return None, ["kinematic evidence not used: the log's TF has no base -> foot transforms (set "
                      "[channels] base_frame, left_frame, right_frame if it does)"]  # fmt: skip
    for leg in ("left", "right"):
        frame = feet[leg]
        if not frame or not _below(tree, frame, base):
            named = _named_foot(tree, leg, base)
            if named is None:
                return None, [f"kinematic evidence not used: no {leg} foot frame below {base!r} in TF; "
                              f"set [channels] {leg}_frame"]  # fmt: skip
            feet[leg] = named
    frames = {leg: str(feet[leg]) for leg in ("left", "right")}  # all found by now
    imu, warnings = _imu_frame(tree, channels, imu_frame_id, base)
    fixed = all(len(tree.edges[c].t) == 1 for c in _edges_between(tree, base, imu))
    p_imu, q_imu = tree.pose_below(base, imu, stamps[:1] if fixed else stamps, keep=keep)  # fixed: one row
    inv = conjugate(q_imu)
    lever = _lever(tree, base, imu, p_imu[:1], inv[:1])
    period = _tf_period(tree, base, [frames["left"], frames["right"], imu])
    step_ns = int(np.median(np.diff(stamps))) if len(stamps) > 1 else 1
    h = max(RATE_ROWS, round(period / step_ns)) if period else RATE_ROWS
    points, rates = {}, {}
    for leg in ("left", "right"):
        points[leg], rates[leg] = _leg_points(tree, base, frames[leg], stamps, (p_imu, inv), wrenches[leg],
                                              imu_quat, ft_sensor_height, h, step_ns / 1e9, keep, poses,
                                              None if given is None else given[leg], leg)  # fmt: skip
    edges = [e for f in (frames["left"], frames["right"], imu) for e in _edges_between(tree, base, f)]
    if period > COARSE_TF_NS:
        warnings.append(f"base -> foot TF at {1e9 / period:.0f} Hz: contact-point velocities are smoothed "
                        f"over {period / 1e6:.0f} ms")  # fmt: skip
    for c in dict.fromkeys(edges):
        t = tree.edges[c].t
        held = max(int(stamps[-1] - t[-1]), int(t[0] - stamps[0]))
        if len(t) > 2 and held > HOLE_PERIODS * tree.median_step(c):
            continue  # a hole: no kinematics there, not held ones (the holes' own warning says so)
        if len(t) > 1 and held > max(TF_HOLD_WARN_NS, 2 * period):
            span = f"{t[0] / 1e9:.3f}..{t[-1] / 1e9:.3f} s"
            warnings.append(f"TF {tree.edges[c].parent} -> {c} covers only {span} of the log: the foot "
                            "kinematics beyond it are held, stale")  # fmt: skip
    described = f"{base}: imu {imu}, left {frames['left']}, right {frames['right']}"
    unseen, holes = find_holes(tree, dict.fromkeys(edges), stamps)
    if holes is not None:  # no contact point where TF has none; no rate where its differences reach one
        near = _dilated(unseen, h)
        for leg in ("left", "right"):
            points[leg][unseen] = np.nan
            rates[leg][near] = np.nan
    kin = Kinematics(points["left"], points["right"], rates["left"], rates["right"], described, period, lever,
                     holes)  # fmt: skip
    return kin, warnings


def find_holes(
    tree: TfTree, edges: Iterable[str], stamps: I64, at_ends: bool = True
) -> tuple[Bool, Holes | None]:  # fmt: skip
    """The grid rows (N,) inside a hole of any of the dynamic edges (children) given, and the holes
    (None: there are none). A hole: two samples more than HOLE_PERIODS median intervals apart (its
    rows strictly between them), or (`at_ends`) the grid starting (ending) that much before the first
    (after the last) sample. The limit is each edge's own: the TF's normal spread, whatever its rate."""
    unseen = np.zeros(len(stamps), dtype=bool)
    limits = []
    clocks = set()
    for c in edges:
        t = tree.edges[c].t
        if len(t) < 3 or not len(stamps) or tree.edges[c].clock in clocks:
            continue  # static, too few samples for an interval, or a clock already looked at
        clocks.add(tree.edges[c].clock)
        limit = HOLE_PERIODS * tree.median_step(c)
        limits.append(limit)
        gaps = np.flatnonzero(np.diff(t) > limit)
        first = np.searchsorted(stamps, t[gaps], side="right")  # the first row after the gap's sample
        stop = np.searchsorted(stamps, t[gaps + 1], side="left")  # the first row on its next one
        spans = list(zip(first.tolist(), stop.tolist(), strict=True))
        if at_ends and t[0] - stamps[0] > limit:  # the grid starts before the TF: nothing to interpolate from
            spans.append((0, int(np.searchsorted(stamps, t[0], side="left"))))
        if at_ends and stamps[-1] - t[-1] > limit:
            spans.append((int(np.searchsorted(stamps, t[-1], side="right")), len(stamps)))
        for a, b in spans:
            unseen[a:b] = True
    if not unseen.any():
        return unseen, None
    edge = np.diff(unseen.astype(np.int8), prepend=0, append=0)
    firsts, ends = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)
    found = tuple((int(stamps[a]), int(stamps[b - 1])) for a, b in zip(firsts, ends, strict=True))
    return unseen, Holes(min(limits), found, int(unseen.sum()))


def _dilated(rows: Bool, h: int) -> Bool:
    """rows (N,) widened by h on either side: the rows whose ±h central differences reach one."""
    c = np.concatenate(([0], np.cumsum(rows)))
    idx = np.arange(len(rows))
    out: Bool = (c[np.minimum(idx + h + 1, len(rows))] - c[np.maximum(idx - h, 0)]) > 0
    return out


def _base_and_feet(
    tree: TfTree, channels: ChannelParams, wrench_frames: Mapping[str, str]
) -> tuple[str | None, dict[str, str | None]]:
    """The base frame (None: the tree has no base -> foot transforms) and each foot's frame as far as
    found (`_foot_frame`, or by name below the base). InputError when a configured base is not in TF."""
    feet = {leg: _foot_frame(tree, leg, channels, wrench_frames[leg]) for leg in ("left", "right")}
    base = channels.base_frame
    if base and not tree.has(base):
        raise InputError(f"[channels] base_frame = {base!r} is not in the log's TF")
    if not base and feet["left"] and feet["right"]:
        base = _default_base(tree, feet["left"], feet["right"])
    if not base:  # find the feet by name below each candidate base: the root links of the robot
        for cand in sorted({e.parent for e in tree.edges.values()}):
            if is_world(cand):
                continue
            left, right = _named_foot(tree, "left", cand), _named_foot(tree, "right", cand)
            if left and right and _default_base(tree, left, right) == cand:
                return cand, {"left": left, "right": right}
    return base or None, feet


def _imu_frame(tree: TfTree, channels: ChannelParams, imu_frame_id: str, base: str) -> tuple[str, list[str]]:
    """The IMU's frame below `base`, or the base itself (with the warning why) when TF does not hold it
    there."""
    imu = channels.imu_frame or imu_frame_id
    if imu and _below(tree, imu, base):
        return imu, []
    why = "has no frame_id" if not imu else f"frame {imu!r} is not below {base!r} in the log's TF"
    fix = "set [channels] imu_frame if the IMU sits elsewhere"
    if imu and not tree.has(imu):  # a mount the log lost (a recorder that missed /tf_static): say the stake
        why = f"frame {imu!r} is not in the log's TF"
        fix = (f"if it is mounted turned or away from {base!r}, the feet's velocities are wrong and slips"
               f" invented: publish {base} -> {imu} (/tf_static) or set [channels] imu_frame")  # fmt: skip
    return base, [f"the IMU {why}: taken as the base frame {base!r}; {fix}"]


def imu_lever(
    tree: TfTree, channels: ChannelParams, imu_frame_id: str, wrench_frames: Mapping[str, str], stamps: I64
) -> F64 | None:
    """The base's origin in the IMU frame (3,) when TF fixes the IMU to the base away from it, else
    None; found as foot_kinematics finds it (the same base and IMU frames; stamps: the grid's, one
    row used), without the feet's kinematics: the paper's filter wants the base's acceleration too
    (core.lever), whichever detector runs."""
    base, _ = _base_and_feet(tree, channels, wrench_frames)
    if not base:
        return None
    imu, _ = _imu_frame(tree, channels, imu_frame_id, base)
    if imu == base:
        return None
    p_imu, q_imu = tree.pose_below(base, imu, stamps[:1])  # _lever: None unless fixed (one row holds)
    return _lever(tree, base, imu, p_imu[:1], conjugate(q_imu)[:1])


def _leg_points(
    tree: TfTree, base: str, foot: str, stamps: I64, imu: tuple[F64, F64], wrench: Wrench,
    imu_quat: F64 | None, d: float, h: int, T: float, keep: bool = True,
    poses: dict[str, tuple[F64, F64]] | None = None, given: tuple[F64, F64] | None = None, leg: str = "",
) -> tuple[F64, F64]:  # fmt: skip
    """One foot's contact point in the IMU frame and its material velocity (`_material_point`), in
    blocks of _LEG_ROWS rows, each with the h rows either side its differences reach: the foot's pose,
    its turn into the IMU frame and the wrench's into the foot frame are a block's size, not the
    grid's (on the 1-hour log each whole-grid one was 0.1-0.2 GB, and they made align's peak). Every
    value is a row's own operations, so the blocks give the same bits as one pass over all rows. A
    grid of one block is looked up whole, so the tree keeps its chains for world_feet (`_compose`;
    keep=False: it does not). poses: the whole grid's foot pose (base frame) stored there under `leg`
    (a grid of one block only: a longer one's would be a whole-grid array again); given: the foot's
    pose on every row of the grid, read instead of the tree's.
    imu: the IMU's position in the base frame and the inverse of its rotation, (1, k) if fixed, or one
    row per stamp. An IMU fixed to the base (the usual mount): the material point and its rate are made
    in the base frame and turned into the IMU's by its one pose at the end, rather than every row of
    the foot's pose turned first (a quaternion product a row saved; the same values to rounding, ~1e-16
    m, tests/align compare them with the row-by-row turn, which an IMU on a moving link still takes)."""
    n = len(stamps)
    p_imu, inv = imu
    r, rate = np.empty((n, 3)), np.empty((n, 3))
    trusted_n = _trusted_load(tree, base, foot, wrench, stamps[:1])  # the whole grid's: blocks alike
    for start in range(0, n, _LEG_ROWS):
        stop = min(start + _LEG_ROWS, n)
        whole = start == 0 and stop == n
        # the rows the block's differences reach, and those its CoPs may be held from (`_held_from_load`)
        lo = min(start - h, int(np.searchsorted(stamps, stamps[start] - COP_HOLD_NS)))
        hi = max(stop + h, int(np.searchsorted(stamps, stamps[stop - 1] + COP_HOLD_NS, side="right")))
        near = slice(max(lo, 0), min(hi, n))
        rows = slice(start, stop)
        at = stamps if whole else stamps[near]
        # the sensor's frame is the foot's: world_feet looks it up in the world next (its chain on top)
        kept = keep and whole
        if given is not None:
            p, q = given[0][near], given[1][near]
        else:
            p, q = tree.pose_below(base, foot, at, keep=kept, keep_root=kept and wrench.frame == foot)
            if poses is not None and whole:
                poses[leg] = (p, q)  # read-only from here on: the next lines make new arrays
        inner = slice(start - near.start, stop - near.start)  # the block's own rows among `near`
        fixed = len(p_imu) == 1
        if not fixed:  # an IMU on a moving link: the foot frame in the IMU frame, row by row
            p, q = rotate(inv[near], p - p_imu[near]), quat_mul(inv[near], q)
        torque = None if wrench.torque is None else wrench.torque[near]
        block = Wrench(wrench.force[near], torque, wrench.frame)
        quat = None if imu_quat is None else imu_quat[near]
        q_foot = partial(_in_imu, inv, q) if fixed else partial(_as_is, q)
        cop = _contact_offset(tree, base, foot, block, q_foot, quat, d, stamps if whole else stamps[near],
                              keep=kept, trusted_n=trusted_n)[inner]  # fmt: skip
        # fixed: found in the base frame, the IMU's one pose turns them into its frame
        _material_rows(
            p, q, cop, h, T, n, near.start, rows, r, rate, (p_imu, matrices(inv)) if fixed else None
        )
        del p, q, cop
    return r, rate


def poses_delayed(p: F64, q: F64, rows: float) -> tuple[F64, F64]:
    """A pose known on an evenly spaced grid (p (N, 3), q (N, 4)) `rows` (fractional) earlier on each
    row: linear in p, q blended linearly and normalised, between the two rows about that instant (the
    ends held). The TF itself is blended so between its samples, so this differs from looking the
    chain up there only where a TF sample falls between two grid rows (the chain's slope changes
    within that row: at most a quarter of its change in velocity times the grid's period) and by the
    composition's curvature, second order in a row's motion. Adjacent rows' q must be on one side (a
    composed chain of continuous edges is)."""
    return _delayed(p, rows), normalized(_delayed(q, rows))


def _delayed(x: F64, rows: float) -> F64:
    """lag.shifted's values (out[k] = x[k − rows], linear between rows, the ends held), the rows away
    from the ends by slices rather than gathers: one weight for all of them on an even grid."""
    n = len(x)
    m = math.floor(rows)
    f = rows - m
    out: F64 = np.empty_like(x)
    lo, hi = max(m + 1, 0), min(n + m, n)  # rows whose k − m − 1 and k − m are both on the grid
    if lo < hi:
        np.multiply(x[lo - m : hi - m], 1.0 - f, out=out[lo:hi])
        out[lo:hi] += f * x[lo - m - 1 : hi - m - 1]
    ends = np.r_[0 : min(lo, n), max(hi, lo, 0) : n]
    if len(ends):
        src = np.clip(ends - rows, 0, n - 1)
        i0 = np.floor(src).astype(np.int64)
        i1 = np.minimum(i0 + 1, n - 1)
        g = (src - i0)[:, None]
        out[ends] = x[i0] * (1 - g) + x[i1] * g
    return out


def _in_imu(inv: F64, q: F64) -> F64:
    """The foot frame's orientation (N, 4) in the base frame turned into the IMU's (inv: the inverse of
    the IMU's fixed orientation there, (1, 4))."""
    return quat_mul(inv, q)


def _as_is(q: F64) -> F64:
    return q


def _lever(tree: TfTree, base: str, imu: str, p_imu: F64, inv: F64) -> F64 | None:
    """The base frame's origin in the IMU frame (3,) when the IMU is fixed to the base (static edges
    between them) away from that origin; else None. The fused detector then estimates the velocity of
    the base's origin, so that where the IMU is mounted does not change what it finds."""
    fixed = all(len(tree.edges[c].t) == 1 for c in _edges_between(tree, base, imu))
    if not fixed or not len(p_imu) or not np.any(p_imu[0]):
        return None
    lever: F64 = rotate(inv, -p_imu)[0]
    return lever


def _tf_period(tree: TfTree, base: str, frames: list[str]) -> int:
    """The longest median sample interval (ns) of the dynamic edges between base and the frames."""
    edges = [c for f in frames for c in _edges_between(tree, base, f)]
    periods = [tree.median_step(c) for c in edges if len(tree.edges[c].t) > 2]
    return max(periods) if periods else 0


def _contact_offset(
    tree: TfTree, base: str, foot: str, wrench: Wrench, q_foot: Callable[[], F64], imu_quat: F64 | None,
    d: float, stamps: I64, keep: bool = True, trusted_n: float | None = None,
) -> F64:  # fmt: skip
    """The centre of pressure in the foot frame (N, 3): on the sole, d below the frame's origin, where
    a pure force and a free moment about z give the measured torque. Without torques, or with too
    little load to tell (F_z below CONTACT_MIN_N), the point below the origin. The wrench is brought
    into the foot frame through TF (a sensor frame) or, given in the world, through the IMU's
    orientation and the kinematics (never through odom); q_foot() gives the foot frame's orientation in
    the IMU frame (N, 4), made only for that. trusted_n: the F_z (N, foot frame) that places it
    (`_trusted_load`); a row loaded less takes the CoP of the nearest row loaded that much
    (`_held_from_load`); None: every row its own. keep: the tree may keep the chains looked up
    (`TfTree.pose_below`)."""
    n = len(stamps)
    if wrench.torque is None:
        return np.tile([0.0, 0.0, -d], (n, 1))
    f, t = wrench.force, wrench.torque
    if wrench.frame == foot:
        pass
    elif wrench.frame and tree.has(wrench.frame) and _below(tree, wrench.frame, base):
        common = _fixed_between(tree, foot, wrench.frame)
        at = stamps[:1] if common else stamps  # fixed: the one pose for every row (broadcast)
        pf, qf = tree.pose_below(common or base, foot, at, keep=keep and not common)
        pw, qw = tree.pose_below(common or base, wrench.frame, at, keep=keep and not common)
        qfw = quat_mul(conjugate(qf), qw)  # the wrench frame in the foot frame
        offset = rotate(conjugate(qf), pw - pf)
        f = rotate(qfw, f)
        t = rotate(qfw, t) + cross(offset, f)
    elif imu_quat is not None:  # world-aligned axes, torque about the foot frame's origin
        to_foot = conjugate(quat_mul(imu_quat, q_foot()))
        f, t = rotate(to_foot, f), rotate(to_foot, t)
    else:
        return np.tile([0.0, 0.0, -d], (n, 1))
    fz = f[:, 2]
    ok = fz > CONTACT_MIN_N
    out: F64 = np.zeros((n, 3))  # a row loaded too little: the point below the origin
    cx = np.negative(t[:, 1])
    cx -= d * f[:, 0]
    cy = t[:, 0] - d * f[:, 1]
    for k, c in enumerate((cx, cy)):  # each column divided and clipped in place, in the result
        np.divide(c, fz, out=out[:, k], where=ok)
        np.clip(out[:, k], -MAX_COP_M, MAX_COP_M, out=out[:, k])
    out[:, 2] = -d
    return out if trusted_n is None else _held_from_load(out, ok & (fz >= trusted_n), stamps)


def _trusted_load(tree: TfTree, base: str, foot: str, wrench: Wrench, at: I64) -> float:
    """The F_z (N) from which a foot's wrench places its CoP: TRUSTED_SHARE of its stance load, the
    median load of its rows above CONTACT_MIN_N, over the whole grid (so that every block of rows
    trusts the same ones). The load: F_z in the foot frame when the wrench is there or in a sensor
    frame fixed to the foot (one rotation), the vertical force when it is in the world (a standing
    foot's F_z); else |F|. A swing foot's sensor reads its weight hanging below it, negative there, and
    |F| counts it: a walk's median |F| fell from 0.48 to 0.25 of the weight on one foot. inf when no
    row is loaded: no CoP is trusted. at: a stamp (a fixed pose is one for every row)."""
    f = wrench.force
    if wrench.frame == foot:
        load = f[:, 2]
    elif wrench.frame and tree.has(wrench.frame) and _below(tree, wrench.frame, base):
        common = _fixed_between(tree, foot, wrench.frame)
        if common:
            _, qf = tree.pose_below(common, foot, at, keep=False)
            _, qw = tree.pose_below(common, wrench.frame, at, keep=False)
            load = rotate(quat_mul(conjugate(qf), qw), f)[:, 2]
        else:
            load = np.sqrt(np.einsum("ij,ij->i", f, f))
    else:  # world-aligned axes
        load = f[:, 2]
    loaded = load > CONTACT_MIN_N
    return TRUSTED_SHARE * float(np.median(load[loaded])) if loaded.any() else math.inf


def _held_from_load(cop: F64, trusted: Bool, stamps: I64) -> F64:
    """The contact offsets `cop` (N, 3; changed in place, and returned) with each row that is not `trusted`
    (N,: loaded too little to place its CoP, `_trusted_load`) given the CoP of the nearest trusted row
    within COP_HOLD_NS; rows with no such row that near keep their own. Why: the foot hangs below the
    sensor, so its inertia is in the wrench: its mass times the touch-down's deceleration, the push of a
    lift-off. That error divided by F_z moves the CoP. On the bench it is 125 mm off below a tenth of the
    stance load (the point below the frame, while the foot lands on its heel), 35-45 mm at 10-25 %, 10 mm
    at half and 1 mm above 80 %. A foot lands on one point of its sole and rolls off from one: the first
    well-loaded CoP of a touch-down is that point, and so is the last one before a lift-off. The contact
    point's velocity over its ±h rows (and the ω × r the core averages over them) is then taken at one
    point of the sole. Without the hold it jumps by a foot's length across the window where a landing
    slides fastest."""
    if trusted.all() or not trusted.any():
        return cop
    # only the untrusted rows are looked at (a swing is half the grid): each one's trusted neighbours
    # by a search among the trusted rows, not running maxima and minima over every row
    good, other = np.flatnonzero(trusted), np.flatnonzero(~trusted)
    k = np.searchsorted(good, other)  # the first trusted row after each untrusted one, in `good`
    b, a = good[np.maximum(k - 1, 0)], good[np.minimum(k, len(good) - 1)]
    far = np.iinfo(np.int64).max
    t = stamps[other]
    since = np.where(k > 0, t - stamps[b], far)
    until = np.where(k < len(good), stamps[a] - t, far)
    use = np.minimum(since, until) <= COP_HOLD_NS
    cop[other[use]] = cop[np.where(since <= until, b, a)[use]]  # from trusted rows: none overwritten
    return cop


def _fixed_between(tree: TfTree, foot: str, frame: str) -> str | None:
    """The nearest frame above both `foot` and `frame` when only static edges lie between it and each
    (an F/T sensor fixed to the foot's link, beside the sole): the wrench frame is then one constant
    pose in the foot frame, found once rather than through the moving joints on every row (the same
    pose to rounding, ~1e-16). None if the frames are not in one tree or a moving edge lies between."""
    above_foot = tree.chain(foot)
    common = next((c for c in tree.chain(frame) if c in above_foot), None)
    if common is None:
        return None
    between = _edges_between(tree, common, foot) + _edges_between(tree, common, frame)
    return common if all(len(tree.edges[c].t) == 1 for c in between) else None


def _material_point(p: F64, q: F64, c: F64, h: int, T: float) -> tuple[F64, F64]:
    """The foot's material point at the contact point c (N, 3, foot frame) in the IMU frame, r = p + R c,
    and its velocity there, ṙ = ṗ + Ṙ c with c held: central differences over ±h rows (the CoP moving
    across the sole is not motion of the foot). p (N, 3), q (N, 4): the foot frame in the IMU frame."""
    n = len(p)
    if n < 2:
        return p + rotate(q, c), np.zeros((n, 3))
    r, rate = np.empty((n, 3)), np.empty((n, 3))
    _material_rows(p, q, c, h, T, n, 0, slice(0, n), r, rate)
    return r, rate


def _material_rows(
    p: F64, q: F64, c: F64, h: int, T: float, n: int, first: int, rows: slice, r: F64, rate: F64,
    turn: tuple[F64, F64] | None = None,
) -> None:  # fmt: skip
    """`_material_point` of the grid's rows `rows` (of n) into r[rows], rate[rows]: p, q hold the grid's
    rows from `first` on (at least h rows either side of `rows`, where the grid has them), c those of
    `rows`. Each row's R(q) is made once, for r and for the rows ±h away that use it (`rotate` thrice).
    turn: (p₀ (1, 3), `matrices` of q₀* (9, 1)) of a frame fixed in p's: r and its rate are then given
    in that frame, R(q₀*) (r − p₀) and R(q₀*) ṙ, each block turned while it is in cache (the same bits
    as `rotate` afterwards)."""
    if n < 2:
        r[rows], rate[rows] = p[rows.start - first : rows.stop - first] + rotate(q, c), 0.0
        _turned(turn, r[rows], rate[rows])
        return
    for start in range(rows.start, rows.stop, _RATE_BLOCK):  # the rows gathered ahead and behind stay small
        block = slice(start, min(start + _RATE_BLOCK, rows.stop))
        _material_block(p, q, c[block.start - rows.start : block.stop - rows.start], h, T, n, first, block,
                        r, rate, turn)  # fmt: skip


def _turned(turn: tuple[F64, F64] | None, r: F64, rate: F64) -> None:
    """r <- R(q₀*) (r − p₀), rate <- R(q₀*) rate, in place, for turn = (p₀, R(q₀*)) (`_material_rows`)."""
    if turn is not None:
        np.subtract(r, turn[0], out=r)
        apply_matrices(turn[1], r, out=r)
        apply_matrices(turn[1], rate, out=rate)


def _material_block(
    p: F64, q: F64, own: F64, h: int, T: float, n: int, first: int, block: slice, r: F64, rate: F64,
    turn: tuple[F64, F64] | None = None,
) -> None:  # fmt: skip
    """`_material_rows` of the rows `block` (own: their contact points): p + R c at the block's rows and
    at the rows ±h away, column by column (`_moved`: apply_matrices' terms in its order, c's columns
    copied once for the three), the rate their difference, both turned (`_turned_columns`) before the
    one write of each into r and rate: the same operations as whole (N, 3) rows, the same bits."""
    lo_row = max(block.start - h, 0)  # the first row the block reaches, of the grid; `first` is p's
    m = matrices(q[lo_row - first : min(block.stop + h, n) - first])  # every row the block reaches
    c = [np.ascontiguousarray(own[:, k]) for k in range(3)]
    size = block.stop - block.start
    at = _moved(p[block.start - first : block.stop - first], m[:, block.start - lo_row :][:, :size], c)
    if block.start >= h and block.stop + h <= n:  # the rows ±h away are there: slices, not gathers
        a0, b0 = block.start + h, block.start - h
        ahead = _moved(p[a0 - first : a0 - first + size], m[:, a0 - lo_row :][:, :size], c)
        behind = _moved(p[b0 - first : b0 - first + size], m[:, b0 - lo_row :][:, :size], c)
        span: float | F64 = 2 * h * T
    else:
        idx = np.arange(block.start, block.stop)
        hi, lo = np.minimum(idx + h, n - 1), np.maximum(idx - h, 0)
        ahead = _moved(p[hi - first], m.take(hi - lo_row, axis=1), c)
        behind = _moved(p[lo - first], m.take(lo - lo_row, axis=1), c)
        span = (hi - lo) * T
    for k in range(3):
        ahead[k] -= behind[k]
        ahead[k] /= span
    if turn is not None:
        at = _turned_columns(turn, [a - turn[0][0, k] for k, a in enumerate(at)])
        ahead = _turned_columns(turn, ahead)
    for k in range(3):
        r[block, k] = at[k]
        rate[block, k] = ahead[k]


def _moved(p: F64, m: F64, c: list[F64]) -> list[F64]:
    """The columns of p + R c, R by `matrices` m (9, N), p (N, 3), c three columns (N,)."""
    out = []
    for k in range(3):
        row = m[3 * k] * c[0]
        row += m[3 * k + 1] * c[1]
        row += m[3 * k + 2] * c[2]
        np.add(p[:, k], row, out=row)
        out.append(row)
    return out


def _turned_columns(turn: tuple[F64, F64], v: list[F64]) -> list[F64]:
    """R(q₀*) v of three columns (N,), by turn's `matrices` (9, 1) (apply_matrices' terms in its order)."""
    m = turn[1]
    out = []
    for k in range(3):
        row = m[3 * k] * v[0]
        row += m[3 * k + 1] * v[1]
        row += m[3 * k + 2] * v[2]
        out.append(row)
    return out
