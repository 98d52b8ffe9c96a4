"""Where the base -> foot kinematics come from: the log's TF, or /joint_states with a URDF.

`read_log` reads the mapped channels and TF first (without /joint_states when TF is mapped, so a robot
log with both pays nothing for the joints). If TF holds no frame of either foot, and the log has
/joint_states and a URDF (`--urdf FILE` / `[channels] urdf`, else the log's /robot_description),
the joints are read and turned into TF rows (readers/urdf.py) beside the log's own. `RawLog.
kinematics_source` says which it was and why; `describe` says the same for `vsfs info` from the
mapping alone, reading TF only when that is what decides.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from vsfs_cli.errors import ConfigError, InputError, VsfsError
from vsfs_cli.model.frames import SIDE, maybe_foot
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import RawLog, Transforms
from vsfs_cli.model.window import LogWindow
from vsfs_cli.readers.base import OpenLog
from vsfs_cli.readers.mapping import plan_mapping
from vsfs_cli.readers.transforms import configured_frames, frame
from vsfs_cli.readers.urdf import Urdf, UrdfError, edges_table, joint_edges, parse_urdf

JOINT_ROLES = ("joint_states", "robot_description")
TF = "tf"


def first_read(mapping: Mapping[str, str], urdf: bool = False) -> dict[str, str]:
    """The roles of the first read: /joint_states when there is a URDF or no TF (else it is read only
    if TF lacks the feet: a robot log with TF and joints pays nothing for them), /robot_description
    never (`find_urdf` reads it whole, on its own)."""
    has_tf = "tf" in mapping or "tf_static" in mapping
    skip = {"robot_description"} | ({"joint_states"} if has_tf and not urdf else set())
    return {r: t for r, t in mapping.items() if r not in skip}


def tf_has_feet(tf: Transforms | None, raw: RawLog, channels: ChannelParams) -> bool:
    """Does TF hold a frame of each foot: the one [channels] names, the wrench's frame_id, or one named
    like that foot (the frames align.kinematics would look for)?"""
    if tf is None or not len(tf):
        return False
    children = {tf.frames[i] for i in np.unique(tf.child).tolist()}
    for leg in SIDE:
        wrench = raw.channels.get(leg)
        named = [f for f in (getattr(channels, f"{leg}_frame"), wrench.frame_id if wrench else None) if f]
        if not any(frame(f) in children for f in named) and not any(
            maybe_foot(c) and SIDE[leg].search(c.rsplit("/", 1)[-1]) for c in children
        ):
            return False
    return True


def _urdf_file(channels: ChannelParams) -> tuple[Urdf, str]:
    path = Path(str(channels.urdf))
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        why = err.strerror if isinstance(err, OSError) else "not UTF-8 text"
        raise ConfigError(f"--urdf {path}: cannot read it ({why}); give the robot's URDF file") from err
    try:
        return parse_urdf(text), str(path)
    except UrdfError as err:
        raise ConfigError(f"--urdf {path}: not a usable URDF: {err}; fix the file or give another") from err


def _urdf_topic(log: OpenLog, topic: str, path: str) -> tuple[Urdf, str]:
    text = log.read({"robot_description": topic}).robot_description or ""
    try:
        return parse_urdf(text), topic
    except UrdfError as err:
        raise InputError(f"{path}: {topic} is not a usable URDF: {err}; give the robot's URDF with "
                         "--urdf FILE") from None  # fmt: skip


def _urdf(
    log: OpenLog, mapping: Mapping[str, str], channels: ChannelParams, path: str
) -> tuple[Urdf, str] | None:
    """The URDF and where it came from (--urdf / [channels] urdf first), or None."""
    if channels.urdf:
        return _urdf_file(channels)
    if "robot_description" in mapping:
        return _urdf_topic(log, mapping["robot_description"], path)
    return None


def find_urdf(log: OpenLog, channels: ChannelParams, path: str) -> tuple[Urdf, str] | None:
    """The URDF and where it came from when the log maps /joint_states and there is one (--urdf /
    [channels] urdf, else /robot_description); None otherwise, reading nothing."""
    mapping = plan_mapping(log.topics(), channels, path).roles
    if "joint_states" not in mapping:
        return None
    return _urdf(log, mapping, channels, path)


def roots(urdf: Urdf) -> tuple[str, ...]:
    """The URDF's root links (TF's edges above them are kept beside the joints': odom -> base_link)."""
    tree = [j for j in urdf.joints if j.type not in ("floating", "planar")]  # left out, as in urdf.py
    children = {j.child for j in tree}
    return tuple(dict.fromkeys(j.parent for j in tree if j.parent not in children))


def attach(
    log: OpenLog, raw: RawLog, mapping: Mapping[str, str], channels: ChannelParams, path: str,
    window: LogWindow | None, found: tuple[Urdf, str] | None,
) -> RawLog:  # fmt: skip
    """`raw` with the kinematics source decided, and the joints' TF rows added when they are the source.
    `found`: `find_urdf`'s. InputError for a joint the URDF moves that /joint_states lacks."""
    if tf_has_feet(raw.transforms, raw, channels):
        return dataclasses.replace(raw, kinematics_source=f"tf ({_tf_topics(mapping)})")
    joints = mapping.get("joint_states")
    why_not = "/tf has no foot frames" if raw.transforms is not None else "the log has no /tf"
    if joints is None:
        return dataclasses.replace(raw, kinematics_source=f"none: {why_not} and no /joint_states")
    if found is None:
        why = f"none: {why_not}, and {joints} comes without a URDF"
        why += " (record /robot_description or give --urdf FILE)"
        return dataclasses.replace(raw, kinematics_source=why)
    urdf, source = found
    decode = raw.joint_states
    if decode is None:
        decode = log.read({"joint_states": joints}, window).joint_states
    assert decode is not None
    states = decode()
    frames = configured_frames(channels) | {ch.frame_id for ch in raw.channels.values() if ch.frame_id}
    try:
        edges = joint_edges(urdf, states, frames, joints)
    except UrdfError as err:
        raise InputError(f"{path}: {err}") from err
    del states  # the edges hold what they need of it (views of its columns)
    merged = edges_table(edges, raw.transforms)  # the log's TF and the joints' rows in one table
    note = f"joint_states+urdf ({joints}, URDF from {source}): {why_not}"
    warnings = (*raw.warnings, *_urdf_against_log(log, mapping, channels, urdf, path))
    return dataclasses.replace(
        raw, transforms=merged, joint_states=None, kinematics_source=note, warnings=warnings
    )


def _urdf_against_log(
    log: OpenLog, mapping: Mapping[str, str], channels: ChannelParams, urdf: Urdf, path: str
) -> list[str]:
    """A warning when the URDF file given (--urdf / [channels] urdf) describes another robot than the
    log's own /robot_description (one latched message, found by the index: cheap); an unusable
    description in the log is what the file is for, so it says nothing."""
    topic = mapping.get("robot_description")
    if not channels.urdf or topic is None:
        return []
    try:
        logged, _ = _urdf_topic(log, topic, path)
    except InputError:
        return []
    differ = urdf.differences(logged)
    if not differ:
        return []
    return [f"the URDF {channels.urdf} disagrees with the log's {topic} ({'; '.join(differ)});"
            f" the analysis uses {channels.urdf}"]  # fmt: skip


def _tf_topics(mapping: Mapping[str, str]) -> str:
    return ", ".join(t for r, t in mapping.items() if r in ("tf", "tf_static"))


def describe(mapping: Mapping[str, str], channels: ChannelParams, read_tf: Callable[[], RawLog]) -> str:
    """What `attach` would decide, for `vsfs info`, from the mapping; `read_tf()` -> (RawLog of the TF
    topics) is called only when TF and joints with a URDF are both there, and TF's frames decide."""
    has_tf = "tf" in mapping or "tf_static" in mapping
    joints = mapping.get("joint_states")
    urdf = str(channels.urdf) if channels.urdf else mapping.get("robot_description")
    if has_tf and (joints is None or urdf is None):
        return f"tf ({_tf_topics(mapping)})"
    if has_tf:
        try:
            raw = read_tf()
        except VsfsError as err:
            return f"not known: the TF topics cannot be read ({err})"
        if tf_has_feet(raw.transforms, raw, channels):
            return f"tf ({_tf_topics(mapping)}): it holds both feet, so {joints} is not read"
        return f"joint_states+urdf ({joints}, URDF from {urdf}): /tf has no foot frames"
    if joints is None:
        return "none: the log has neither /tf nor /joint_states (the fused detector's kinematics)"
    if urdf is None:
        return (f"none: the log has no /tf, and {joints} comes without a URDF (record /robot_description "
                "or give --urdf FILE)")  # fmt: skip
    return f"joint_states+urdf ({joints}, URDF from {urdf}): the log has no /tf"
