"""Each foot's contact point in the IMU frame, from the encoders' TF: the fused detector's kinematics.

Frames (each can be set under [channels]; the defaults are found from the tree):
- base: `base_frame`, else the nearest frame above both feet that is not a world frame (world, map,
  odom): robot_state_publisher's root link, usually base_link.
- feet: `left_frame` / `right_frame`, else the wrench's frame_id when TF holds it below the base, else
  the one frame below the base named like that foot (l_sole, left_foot, r_ankle, ...).
- IMU: `imu_frame`, else the IMU message's frame_id. Missing from TF, or not below the base: taken as
  the base frame, with a warning (an IMU mounted away from the base link then adds ω × offset to every
  contact-point velocity).
Only the edges below the base are used. odom -> base_link is the robot's own estimate, often leg
odometry that assumes the stance foot is fixed: the very slips we look for fool it, so it is never read.
The contact point is the sole below the foot frame: r + R_foot·(0, 0, −ft_sensor_height).
"""
# ruff: noqa: RUF002, RUF003  (the maths is written as maths: −, ·, ω)

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from vsfs_cli.errors import InputError
from vsfs_cli.params import ChannelParams
from vsfs_cli.signals import F64, I64
from vsfs_cli.tftree import TfTree, rotate

NO_KINEMATICS = "kinematic evidence not used"  # how every such warning starts
WORLD_FRAMES = ("", "world", "map", "odom", "earth")
TF_HOLD_WARN_NS = 50_000_000
COARSE_TF_NS = 12_000_000  # TF slower than ~80 Hz: the contact-point velocity is smoothed over its period
_SIDE = {"left": re.compile(r"(^|[_/])(l|left|lf)([_/]|$)|^left|^l(?=[a-z]*foot)", re.I),
         "right": re.compile(r"(^|[_/])(r|right|rf)([_/]|$)|^right|^r(?=[a-z]*foot)", re.I)}  # fmt: skip
_FOOT_WORDS = ("sole", "foot", "ankle", "ft")  # in order of preference


@dataclass(frozen=True)
class Kinematics:
    left: F64  # (N, 3) contact point in the IMU frame, m
    right: F64
    frames: str  # "base: imu, left, right"
    tf_period_ns: int  # median interval of the foot edges' samples (0: static)
    warnings: tuple[str, ...]


def _is_world(frame: str) -> bool:
    return frame.lower().lstrip("/") in WORLD_FRAMES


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
            return None if _is_world(frame) else frame
    return None


def _named_foot(tree: TfTree, leg: str, base: str, exclude: str = "") -> str | None:
    """The frame below `base` named like the foot of `leg`, by _FOOT_WORDS preference; None if none or
    several of the best kind."""
    frames = sorted(set(tree.edges) | {e.parent for e in tree.edges.values()})
    below = [f for f in frames if f != exclude and f != base and _below(tree, f, base)]
    for word in _FOOT_WORDS:
        found = [f for f in below if word in f.lower() and _SIDE[leg].search(f.rsplit("/", 1)[-1])]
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
    if wrench_frame and tree.has(wrench_frame) and not _is_world(wrench_frame):
        return wrench_frame
    return None


def foot_kinematics(
    tree: TfTree,
    stamps: I64,
    channels: ChannelParams,
    imu_frame_id: str,
    wrench_frames: Mapping[str, str],
    ft_sensor_height: float,
) -> tuple[Kinematics | None, list[str]]:
    """The contact points on the grid `stamps`, or None (with the reason as a warning) when the tree
    holds no base -> foot transforms. InputError when a configured frame does not fit the tree."""
    feet = {leg: _foot_frame(tree, leg, channels, wrench_frames.get(leg, "")) for leg in ("left", "right")}
    base = channels.base_frame
    if base and not tree.has(base):
        raise InputError(f"[channels] base_frame = {base!r} is not in the log's TF")
    if not base and feet["left"] and feet["right"]:
        base = _default_base(tree, feet["left"], feet["right"])
    if not base:  # find the feet by name below each candidate base: the root links of the robot
        for cand in sorted({e.parent for e in tree.edges.values()}):
            if _is_world(cand):
                continue
            left, right = _named_foot(tree, "left", cand), _named_foot(tree, "right", cand)
            if left and right and _default_base(tree, left, right) == cand:
                base, feet = cand, {"left": left, "right": right}
                break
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
    warnings: list[str] = []
    imu = channels.imu_frame or imu_frame_id
    if not imu or not _below(tree, imu, base):
        why = "has no frame_id" if not imu else f"frame {imu!r} is not below {base!r} in the log's TF"
        warnings.append(f"the IMU {why}: taken as the base frame {base!r}; set [channels] imu_frame if "
                        "the IMU sits elsewhere")  # fmt: skip
        imu = base
    p_imu, q_imu = tree.pose_below(base, imu, stamps)
    inv = q_imu * np.array([1.0, -1.0, -1.0, -1.0])
    out = {}
    down = np.array([0.0, 0.0, -ft_sensor_height])
    for leg in ("left", "right"):
        p, q = tree.pose_below(base, feet[leg], stamps)
        sole = p + rotate(q, np.broadcast_to(down, p.shape))
        out[leg] = rotate(inv, sole - p_imu)
    edges = [c for f in (feet["left"], feet["right"], imu) for c in _edges_between(tree, base, f)]
    periods = [int(np.median(np.diff(tree.edges[c].t))) for c in edges if len(tree.edges[c].t) > 2]
    period = max(periods) if periods else 0
    if period > COARSE_TF_NS:
        warnings.append(f"base -> foot TF at {1e9 / period:.0f} Hz: contact-point velocities are smoothed "
                        f"over {period / 1e6:.0f} ms")  # fmt: skip
    for c in dict.fromkeys(edges):
        t = tree.edges[c].t
        if len(t) > 1 and max(int(stamps[-1] - t[-1]), int(t[0] - stamps[0])) > max(
            TF_HOLD_WARN_NS, 2 * period
        ):
            span = f"{t[0] / 1e9:.3f}..{t[-1] / 1e9:.3f} s"
            warnings.append(f"TF {tree.edges[c].parent} -> {c} covers only {span} of the log: the foot "
                            "kinematics beyond it are held, stale")  # fmt: skip
    described = f"{base}: imu {imu}, left {feet['left']}, right {feet['right']}"
    return Kinematics(out["left"], out["right"], described, period, tuple(warnings)), warnings
