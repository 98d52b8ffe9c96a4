"""Topic -> role auto-mapping (README, Inputs), format-neutral.

`plan_mapping` never raises: it annotates every topic with the role it got or why not, and collects
one problem per role it could not fill, so `vsfs info` can show all of it. `ChannelMap.require()`
turns the problems into one InputError for `read_log`.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Sequence
from dataclasses import dataclass

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.roles import SIGNAL_ROLES
from vsfs_cli.model.signals import TopicInfo
from vsfs_cli.readers.messages import (
    IMU,
    JOINT_STATE,
    POINT,
    POSE,
    ROLE_TYPES,
    STRING,
    TF,
    VECTOR,
    WRENCH,
    WRENCH_UNSTAMPED,
    normalize_msgtype,
)

# Roles a log must provide. The ZMP may instead come from the foot wrenches and foot positions
# (TF or pose topics): see `_zmp_problem`.
REQUIRED_ROLES: tuple[str, ...] = SIGNAL_ROLES
CSV_TYPE = "csv"  # CSV "topics" are csv:<role>; the reader already knows their role

ROLE_LABEL = {
    "imu": "IMU", "left": "left-foot wrench", "right": "right-foot wrench", "zmp": "ZMP",
    "left_pose": "left-foot pose", "right_pose": "right-foot pose", "tf": "TF", "tf_static": "static TF",
    "joint_states": "joint states", "robot_description": "robot description (URDF)",
}  # fmt: skip
# Optional roles of which a log may have several candidates: the one named like the role is taken,
# else none (never a problem: TF may give the kinematics anyway)
NAMED_ROLES = ("joint_states", "robot_description")

_FOOT_WORDS = frozenset({"f", "ft", "fs", "foot", "sole", "ankle", "leg", "wrench", "cop", "zmp"})
_ARM_WORDS = frozenset({"hand", "arm", "wrist", "gripper", "elbow", "shoulder", "finger"})
_NOT_MEASURED = frozenset(
    {"ref", "reference", "des", "desired", "target", "cmd", "command", "plan", "planned", "goal",
     "setpoint", "est", "estimate", "estimated"}
)  # fmt: skip
_MAX_LISTED = 12
FLAG_ROLES = ("imu", "left", "right", "zmp")  # the roles with a command-line flag (cli.py)


def chooser(role: str, topic: str = "TOPIC") -> str:
    """How a user names the topic of a role: `--left TOPIC`, or for config-only roles the vsfs.toml line."""
    return f"--{role} {topic}" if role in FLAG_ROLES else f'[channels] {role} = "{topic}"'


def _named(role: str) -> str:
    """How a problem refers to a role's chosen topic: the flag, or the config key."""
    return f"--{role}" if role in FLAG_ROLES else f"[channels] {role}"


def tokens(name: str) -> list[str]:
    """'/LeftFoot/ft_sensor' -> ['left', 'foot', 'ft', 'sensor']."""
    name = re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", name)
    return [t for t in re.split(r"[^a-z0-9]+", name.lower()) if t]


def _side_token(tok: str, letter: str, word: str) -> bool:
    # 'left', 'leftfoot', 'l', 'lf', 'lfoot', 'l_sole' (split), 'foot_l' (split)
    return tok.startswith(word) or tok == letter or (tok[:1] == letter and tok[1:] in _FOOT_WORDS)


def side(name: str) -> str | None:
    """'left', 'right', 'both' or None, judged from the topic name."""
    toks = tokens(name)
    left = any(_side_token(t, "l", "left") for t in toks)
    right = any(_side_token(t, "r", "right") for t in toks)
    if left and right:
        return "both"
    return "left" if left else "right" if right else None


def _has_word(toks: list[str], words: frozenset[str]) -> bool:
    return any(t in words or (t[:1] in "lr" and t[1:] in words) for t in toks)


def _looks_like_zmp(toks: list[str]) -> bool:
    joined = "".join(toks)
    return (
        any("zmp" in t or t == "cop" or t.endswith("cop") for t in toks)
        or "centerofpressure" in joined
        or "centreofpressure" in joined
    )


def classify(topic: TopicInfo) -> tuple[str | None, str]:
    """The role a topic would get by auto-mapping, or None, and why."""
    msgtype = normalize_msgtype(topic.msgtype)
    toks = tokens(topic.topic)
    if msgtype == CSV_TYPE:
        role = topic.topic.partition(":")[2]
        return (role, "csv columns") if role in ROLE_TYPES else (None, "unknown csv channel")
    if topic.count == 0:
        return None, "no messages"
    if msgtype == IMU:
        return "imu", f"auto: {IMU}"
    if msgtype in (WRENCH, WRENCH_UNSTAMPED):
        if _has_word(toks, _ARM_WORDS):
            return None, "wrench named like an arm or hand, not a foot"
        if _has_word(toks, _NOT_MEASURED):
            return None, "wrench named like a reference or estimate, not a measurement"
        where = side(topic.topic)
        if where in ("left", "right"):
            return where, f"auto: {msgtype} named like {where}"
        if where == "both":
            return None, "wrench name says both left and right; use --left/--right"
        return None, "wrench name says neither left nor right; use --left/--right"
    if msgtype in (POINT, VECTOR):
        if not _looks_like_zmp(toks):
            return None, "point not named like zmp/cop; use --zmp"
        if _has_word(toks, _NOT_MEASURED):
            return None, "zmp named like a reference or estimate, not a measurement; use --zmp"
        if side(topic.topic) is not None:
            return None, "per-foot CoP, not the ZMP of the robot; use --zmp"
        return "zmp", f"auto: {msgtype} named like zmp/cop"
    if msgtype == POSE:
        if _has_word(toks, _NOT_MEASURED) or _has_word(toks, _ARM_WORDS):
            return None, "pose named like a reference, estimate or arm, not a foot"
        where = side(topic.topic)
        if where in ("left", "right") and _has_word(toks, _FOOT_WORDS):
            return f"{where}_pose", f"auto: {POSE} named like a {where} foot"
        return None, "pose not named like a left/right foot; set [channels] left_pose/right_pose"
    if msgtype == JOINT_STATE:
        return "joint_states", f"auto: {JOINT_STATE}"
    if msgtype == STRING:
        if "robot" in toks and "description" in toks:
            return "robot_description", f"auto: {STRING} named like robot_description"
        return None, "type not used"
    if msgtype == TF:
        return ("tf_static", f"auto: {TF} named like static") if "static" in toks else ("tf", f"auto: {TF}")
    return None, "type not used"


@dataclass(frozen=True)
class ChannelMap:
    """The outcome of mapping: role -> topic, every topic annotated, and what could not be mapped."""

    roles: dict[str, str]
    topics: tuple[TopicInfo, ...]
    problems: tuple[str, ...]

    def require(self) -> dict[str, str]:
        """role -> topic, or InputError with every problem on one line."""
        if self.problems:
            raise InputError("; ".join(self.problems))
        return self.roles


def _listing(topics: Sequence[TopicInfo], types: bool = True) -> str:
    shown = [
        (f"{t.topic} [{t.msgtype or 'no schema'}]" if types else t.topic)
        + ("" if t.count else " (no messages)")
        for t in topics[:_MAX_LISTED]
    ]
    if len(topics) > _MAX_LISTED:
        shown.append(f"... ({len(topics) - _MAX_LISTED} more)")
    return ", ".join(shown) if shown else "none"


def _missing(role: str, topics: Sequence[TopicInfo], source: str) -> str:
    wanted = ROLE_TYPES[role]
    of_type = [t for t in topics if normalize_msgtype(t.msgtype) in wanted]
    if any(normalize_msgtype(t.msgtype) == CSV_TYPE for t in topics):
        return f"{source}: no {ROLE_LABEL[role]} columns"
    hint = {"left": " named like left (left, l_, _l, lf, lfoot)",
            "right": " named like right (right, r_, _r, rf, rfoot)",
            "zmp": " named like zmp/cop", "imu": ""}[role]  # fmt: skip
    seen = (
        f"{wanted[0]} topics seen: {_listing(of_type, types=False)}"
        if of_type
        else f"topics seen: {_listing(topics)}"
    )
    return f"{source}: no {ROLE_LABEL[role]} ({wanted[0]}{hint}); {seen}; name one with {chooser(role)}"


def _override(
    role: str, name: str, by_name: dict[str, TopicInfo], source: str, custom: bool = False
) -> str | None:
    """A problem with `--role name`, or None."""
    topic = by_name.get(name)
    flag = _named(role)
    if topic is None:
        return f"{flag} {name!r}: no such topic in {source}; topics seen: {_listing(list(by_name.values()))}"
    msgtype = normalize_msgtype(topic.msgtype)
    if msgtype != CSV_TYPE and msgtype not in ROLE_TYPES[role] and not custom:
        fix = (
            f'; or give field paths: [channels] {role} = {{ topic = "{name}", ... }}'
            if role not in ("tf", "tf_static")
            else ""
        )
        return f"{flag} {name!r} is {topic.msgtype}, the {ROLE_LABEL[role]} needs {ROLE_TYPES[role][0]}{fix}"
    if topic.count == 0:
        return f"{flag} {name!r} has no messages in {source}"
    return None


def _zmp_problem(
    roles: dict[str, str], topics: Sequence[TopicInfo], source: str, ambiguous: bool, channels: ChannelParams
) -> str:
    """Without a ZMP channel the ZMP is computed from the feet: that needs TF or both foot poses."""
    if ambiguous:
        return ""  # the ambiguity is already a problem
    if "tf" in roles or "tf_static" in roles or ("left_pose" in roles and "right_pose" in roles):
        return ""
    if "joint_states" in roles and ("robot_description" in roles or channels.urdf):
        return ""  # the foot frames from the joints and the URDF (readers/urdf.py)
    return (
        _missing("zmp", topics, source)
        + ", or let vsfs compute it from the foot wrenches: log /tf (foot frames) or foot poses "
        "(geometry_msgs/msg/PoseStamped, [channels] left_pose/right_pose)"
    )


def plan_mapping(topics: Sequence[TopicInfo], channels: ChannelParams, source: str) -> ChannelMap:
    """Map roles to topics: flags first, then auto-mapping among the topics the flags left."""
    by_name = {t.topic: t for t in topics}
    roles: dict[str, str] = {}
    reasons: dict[str, tuple[str | None, str]] = {}
    problems: list[str] = []

    for role in ROLE_TYPES:
        name = getattr(channels, role)
        if name is None:
            continue
        problem = _override(role, name, by_name, source, bool(channels.paths_of(role)))
        other = next((r for r, t in roles.items() if t == name), None)
        # One message may carry several roles (a robot-state type), each read by its own field paths.
        shared = other is not None and bool(channels.paths_of(role)) and bool(channels.paths_of(other))
        if problem is None and other is not None and not shared:
            problem = (
                f"{_named(role)} and {_named(other)} both name {name!r}; each role needs its own topic, "
                "unless both give field paths"
            )
        if problem:
            problems.append(problem)
        elif shared:
            roles[role] = name
            first, why = reasons[name]
            reasons[name] = (first, f"{why} + {_named(role)} (field paths)")
        else:
            roles[role] = name
            reasons[name] = (role, _named(role))

    candidates: dict[str, list[TopicInfo]] = {role: [] for role in ROLE_TYPES}
    for topic in topics:
        if topic.topic in reasons:
            continue
        got, why = classify(topic)
        reasons[topic.topic] = (None, why)
        if got is not None and getattr(channels, got) is None:
            candidates[got].append(topic)
        elif got is not None:
            reasons[topic.topic] = (None, f"{got} chosen by {_named(got)}")

    for role, found in candidates.items():
        if role in roles or getattr(channels, role) is not None:
            continue
        if len(found) > 1 and role in NAMED_ROLES:
            found = [t for t in found if "_".join(tokens(t.topic)).endswith(role)] or found
            if len(found) > 1:
                for t in found:
                    reasons[t.topic] = (None, f"one of several {ROLE_LABEL[role]} topics; choose with "
                                              f"{chooser(role)}")  # fmt: skip
                continue
        if len(found) == 1:
            roles[role] = found[0].topic
            reasons[found[0].topic] = (role, classify(found[0])[1])
        elif len(found) > 1:
            names = ", ".join(t.topic for t in found)
            problems.append(
                f"{source}: {len(found)} candidates for the {ROLE_LABEL[role]}: {names}; "
                f"choose one with {chooser(role)}"
            )
            for t in found:
                reasons[t.topic] = (None, f"ambiguous {role} candidate; choose with {chooser(role)}")
        elif role in REQUIRED_ROLES and role != "zmp":
            problems.append(_missing(role, topics, source))
    if "zmp" not in roles and channels.zmp is None:
        problem = _zmp_problem(roles, topics, source, ambiguous=bool(candidates["zmp"]), channels=channels)
        if problem:
            problems.append(problem)

    annotated = tuple(
        dataclasses.replace(t, role=reasons[t.topic][0], reason=reasons[t.topic][1]) for t in topics
    )
    return ChannelMap(roles=roles, topics=annotated, problems=tuple(problems))
