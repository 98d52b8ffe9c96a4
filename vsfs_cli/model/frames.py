"""TF frame names the analysis may look up: the naming rules shared by the readers and align.

The readers keep only the TF edges on the chains above these frames (the feet, the IMU, the wrench
sensors, the frames set in [channels]); align/kinematics.py picks the base and the feet among them by
the same rules, so what a reader drops is never what the analysis would have chosen.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

WORLD_FRAMES = ("", "world", "map", "odom", "earth")
SIDE = {"left": re.compile(r"(^|[_/])(l|left|lf)([_/]|$)|^left|^l(?=[a-z]*foot)", re.I),
        "right": re.compile(r"(^|[_/])(r|right|rf)([_/]|$)|^right|^r(?=[a-z]*foot)", re.I)}  # fmt: skip
FOOT_WORDS = ("sole", "foot", "ankle", "ft")  # in order of preference


def is_world(frame: str) -> bool:
    return frame.lower().lstrip("/") in WORLD_FRAMES


def named_like_foot(frame: str, leg: str, word: str) -> bool:
    """Is `frame` named like the foot of `leg` with `word` (one of FOOT_WORDS)?"""
    return word in frame.lower() and SIDE[leg].search(frame.rsplit("/", 1)[-1]) is not None


def maybe_foot(frame: str) -> bool:
    """Could kinematics take `frame` for a foot by its name (either leg, any word)?"""
    return any(named_like_foot(frame, leg, w) for leg in SIDE for w in FOOT_WORDS)


def needed_edges(parents: Iterable[str], children: Iterable[str], frames: Iterable[str]) -> set[str]:
    """The children of the edges (parent -> child, names as in TF) on the chains from every frame the
    analysis may look up up to its root: `frames` (those the log's channels and the configuration
    name) and every frame named like a foot. Arms, head and cameras fall outside."""
    above: dict[str, set[str]] = {}
    for p, c in zip(parents, children, strict=True):
        above.setdefault(c, set()).add(p)
    todo = [f for f in {*frames, *(c for c in above if maybe_foot(c))} if f in above]
    out: set[str] = set()
    while todo:
        c = todo.pop()
        if c in out:
            continue
        out.add(c)
        todo += [p for p in above[c] if p in above and p not in out]
    return out
