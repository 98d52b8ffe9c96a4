"""Foot wrenches in the world frame, and the ZMP computed from them when a log has no ZMP channel.

On the grid, after alignment (align.to_grid calls `world_feet`):
- A wrench whose frame_id is in the log's TF (and is not the world frame) is rotated into the world.
- Each foot's position is the pose topic of that foot, or from TF the frame `[channels] left_frame` /
  `right_frame` (default: the wrench's own frame_id). That frame must be where the torques are measured
  (the F/T sensor's origin); `[robot] ft_sensor_height` is its height d above the sole.
- CoP of a foot on its sole, world frame: p = r + ((−τ_y − d·f_x)/f_z, (τ_x − d·f_y)/f_z), the point where
  a pure force f and a free moment about z give the measured torque τ about r.
- ZMP = F_z-weighted mean of the CoPs of the feet in contact (f_z above CONTACT_MIN_N: a swing foot's
  torque noise would otherwise enter unweighted); rows with no foot in contact hold the last ZMP.
  A foot just below the threshold moves the ZMP by at most CONTACT_MIN_N / (m·g) of the foot spacing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from vsfs_cli.align.tftree import TfTree
from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.rotation import rotate_in_place
from vsfs_cli.model.signals import F64, I64, RawLog

CONTACT_MIN_N = 10.0
TF_HOLD_WARN_NS = 50_000_000  # TF ending (or starting) this much beyond the grid gets a warning
WORLD_NAMES = ("", "world", "map", "odom")  # frame ids taken as the world without TF
_ROWS = 2**19  # rows per block of the world poses and the ZMP (one block: a grid of 8.7 min)


@dataclass(frozen=True)
class Foot:
    """One foot on the grid: force (N, 3), torque (N, 3) or None, about its frame's origin."""

    force: F64
    torque: F64 | None
    frame_id: str
    position: F64 | None = None  # (N, 3) from a pose topic, world frame


@dataclass(frozen=True)
class WorldFeet:
    left: Foot
    right: Foot
    zmp: F64 | None  # (N, 2) when computed
    warnings: tuple[str, ...]
    looked_up: tuple[str, ...] = ()  # the TF frames (and the world) the poses, rotations and ZMP came from


def _world(tree: TfTree | None, channels: ChannelParams, frames: list[str]) -> str:
    if channels.world_frame:
        return channels.world_frame
    for f in frames:
        if tree is not None and f and tree.has(f):
            return tree.root(f)
    return "world"


def world_feet(
    stamps: I64,
    feet: Mapping[str, Foot],
    path: str,
    channels: ChannelParams,
    ft_sensor_height: float,
    need_zmp: bool,
    tree: TfTree | None,
) -> WorldFeet:
    """Rotate the wrenches into the world (in place: `feet`' arrays are the world's afterwards, the
    sensor's frame is not held beside them) and, if need_zmp, compute the ZMP. InputError naming what
    is missing (frames, TF, pose topics) when it cannot. `tree`: the log's TF (see `log_tree`), and
    `path` the log's, for messages."""
    warnings: list[str] = []
    if tree is not None and tree.reparented:
        warnings.append(
            f"TF frames with more than one parent (the last one used): {', '.join(tree.reparented)}"
        )
    foot_frame = {leg: getattr(channels, f"{leg}_frame") or feet[leg].frame_id for leg in ("left", "right")}
    world = _world(tree, channels, [foot_frame["left"], foot_frame["right"]])
    out: dict[str, Foot] = {}
    looked_up: list[str] = []  # frames whose TF the results depend on
    positions: dict[str, F64] = {}  # frame -> its position in the world, looked up once
    for leg, foot in feet.items():
        frame = foot.frame_id
        if tree is not None and frame and frame != world and tree.has(frame):
            looked_up.append(frame)
            p = _into_world(tree, world, foot, stamps, path, need_zmp)
            if p is not None:  # the ZMP needs the foot's position: the same lookup, kept for it
                positions[frame] = p
            foot = Foot(foot.force, foot.torque, frame, foot.position)
        elif frame not in WORLD_NAMES and frame != world:
            warnings.append(f"{leg} wrench is in frame {frame!r}, which the log's TF does not hold: taken as "
                            "world-aligned; log /tf or /tf_static with that frame")  # fmt: skip
        out[leg] = foot
    zmp = None
    if need_zmp:
        pos = {}
        for leg in out:
            known = positions.pop(foot_frame[leg], None) if out[leg].position is None else None
            pos[leg] = (
                known
                if known is not None
                else _position(leg, out[leg], foot_frame[leg], world, tree, stamps, path)
            )
        looked_up += [foot_frame[leg] for leg in out if out[leg].position is None]
        zmp, w = _zmp(out, pos, ft_sensor_height)
        warnings += w
    if tree is not None and looked_up:
        looked_up.append(world)
        held = tree.held(looked_up, stamps, TF_HOLD_WARN_NS)
        warnings += [f"{line}: foot positions and wrench rotations there are stale; log TF for the whole "
                     "run, or trim the log" for line in held]  # fmt: skip
    return WorldFeet(out["left"], out["right"], zmp, tuple(warnings), tuple(looked_up))


def log_tree(raw: RawLog, channels: ChannelParams) -> TfTree | None:
    """The log's TF as a tree (None if it has none), on the time source chosen for TF."""
    if raw.transforms is None or not len(raw.transforms):
        return None
    return TfTree(raw.transforms, channels.time_source_of("tf") == "log")


def _pose(
    tree: TfTree, world: str, frame: str, stamps: I64, path: str, keep: bool = True
) -> tuple[F64, F64]:  # fmt: skip
    try:
        return tree.pose(world, frame, stamps, keep)
    except InputError as err:
        raise InputError(f"{path}: {err}; set [channels] world_frame / left_frame / right_frame") from err


def _into_world(
    tree: TfTree, world: str, foot: Foot, stamps: I64, path: str, position: bool
) -> F64 | None:  # fmt: skip
    """Rotate the foot's wrench (in its frame_id) into `world` in place, and return that frame's world
    position (N, 3) if `position`. In blocks of _ROWS rows: the pose's rotation, 0.1 GB on an hour's
    grid, is then a block's size (the same bits: each row is its own lookup). A grid of one block is
    looked up whole, so a chain the kinematics left in the tree is extended, not composed again."""
    n = len(stamps)
    out = np.empty((n, 3)) if position and n > _ROWS else None
    for start in range(0, n, _ROWS):
        rows = slice(start, start + _ROWS)
        whole = start == 0 and n <= _ROWS
        p, q = _pose(tree, world, foot.frame_id, stamps if whole else stamps[rows], path, keep=whole)
        turned = [foot.force[rows]] + ([] if foot.torque is None else [foot.torque[rows]])
        rotate_in_place(q, *turned)  # views of the foot's arrays: turned in place
        if whole:
            return p if position else None
        if out is not None:
            out[rows] = p
    return out


def _position(
    leg: str, foot: Foot, frame: str, world: str, tree: TfTree | None, stamps: I64, path: str
) -> F64:
    if foot.position is not None:
        return foot.position
    if tree is None or not frame or frame == world:
        raise InputError(
            f"{path}: no ZMP channel, and the {leg} foot's position is unknown: log its pose "
            f"(geometry_msgs/msg/PoseStamped, [channels] {leg}_pose) or its frame in /tf "
            f'([channels] {leg}_frame = "..."), or give a ZMP topic with --zmp'
        )
    return _pose(tree, world, frame, stamps, path)[0]


def _zmp(feet: Mapping[str, Foot], pos: Mapping[str, F64], d: float) -> tuple[F64, list[str]]:
    n = len(feet["left"].force)
    warnings = [f"{leg} wrench has no torques: its CoP is taken at its frame's origin"
                for leg, foot in feet.items() if foot.torque is None]  # fmt: skip
    zmp = np.full((n, 2), np.nan)
    ok = np.zeros(n, dtype=bool)
    for start in range(0, n, _ROWS):  # in blocks: each temporary a block's size, the same bits
        rows = slice(start, start + _ROWS)
        num = np.zeros((len(ok[rows]), 2))
        den = np.zeros(len(num))
        for leg, foot in feet.items():
            f = foot.force[rows]
            t = foot.torque[rows] if foot.torque is not None else np.zeros_like(f)
            fz = f[:, 2]
            on = fz > CONTACT_MIN_N
            moment = np.column_stack([-t[:, 1] - d * f[:, 0], t[:, 0] - d * f[:, 1]])  # f_z·(p − r)
            num += np.where(on[:, None], fz[:, None] * pos[leg][rows, :2] + moment, 0.0)
            den += np.where(on, fz, 0.0)
        has = den > 0
        ok[rows] = has
        zmp[rows][has] = num[has] / den[has][:, None]
    if not ok.all():
        warnings.append(
            f"{int((~ok).sum())} rows with no foot in contact: the computed ZMP holds its last value"
        )
        idx = np.where(ok, np.arange(len(ok)), 0)
        np.maximum.accumulate(idx, out=idx)
        first = int(np.argmax(ok)) if ok.any() else 0
        idx[:first] = first
        zmp = zmp[idx] if ok.any() else np.zeros((len(ok), 2))
    return zmp, warnings
