"""The panels of the viewer layouts for `<stem>.slip.mcap`, once, for the Foxglove and PlotJuggler writers.

A panel is a title and its series; a series is one field of one topic of the MCAP (`mcap_writer`), named
by its topic and its field path (`("wrench", "force", "x")`). Each tool spells a path its own way:
Foxglove's message path is `/topic.wrench.force.x`, PlotJuggler's curve `/topic/wrench/force/x`.
Only topics the MCAP of this analysis holds are listed (the slip score and speed exist only where the
detector made them), and only series with data: a line whose values are all NaN (the contact-point
speed of a log without kinematics) is left out, and a panel left without lines with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.model.signals import LEGS, Analysis
from vsfs_cli.writers.mcap_writer import (
    MAGNITUDE_TOPIC,
    SCORE_TOPIC,
    SPEED_TOPIC,
    SUFFIX,
    THRESHOLD_TOPIC,
    magnitude_series,
)

LEG_COLORS = {"left": ("#1f77b4", "#aec7e8"), "right": ("#ff7f0e", "#ffbb78")}  # dark, light
THRESHOLD_COLOR = "#d62728"
MEASURED_COLORS = {"x": "#525252", "y": "#bdbdbd"}
OTHER_COLORS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2")


@dataclass(frozen=True)
class Line:
    """One plotted field: `topic`, `path` inside its message, a legend label and a colour."""

    topic: str
    path: tuple[str, ...]
    label: str
    color: str


@dataclass(frozen=True)
class Panel:
    title: str
    lines: tuple[Line, ...]
    states: bool = False  # discrete values (contact, slip flags): a state panel where the tool has one


def mcap_name(stem: str) -> str:
    """The MCAP a layout of `stem` belongs to; layouts are written beside it and name it relatively."""
    return f"{stem}{SUFFIX}"


def panels(analysis: Analysis) -> list[Panel]:
    """The issue's views: per leg estimated vs measured force; |F_slip| with the threshold (and the
    slip score and contact speed when the MCAP has them); lateral CoM and ZMP; contact state."""
    out: list[Panel] = []
    for leg in LEGS:
        dark, light = LEG_COLORS[leg]
        lines = []
        for axis, shade in (("x", dark), ("y", light)):
            lines.append(
                Line(f"/vsfs/estimated/{leg}", ("wrench", "force", axis), f"estimated {axis}", shade)
            )
            lines.append(
                Line(
                    f"/vsfs/measured/{leg}",
                    ("wrench", "force", axis),
                    f"measured {axis}",
                    MEASURED_COLORS[axis],
                )
            )
        out.append(Panel(f"{leg} foot: estimated vs measured force (N)", tuple(lines)))
    scalars = {s.topic for s in magnitude_series(analysis, np.zeros(0, dtype=np.int64))}
    mags = [
        Line(MAGNITUDE_TOPIC.format(leg=leg), ("data",), f"|F_slip| {leg}", LEG_COLORS[leg][0])
        for leg in LEGS
    ]
    mags.append(Line(THRESHOLD_TOPIC, ("data",), "threshold", THRESHOLD_COLOR))
    score_speed = []
    for topic, title in ((SCORE_TOPIC, "slip score (0-1)"), (SPEED_TOPIC, "contact point speed (m/s)")):
        lines = [
            Line(topic.format(leg=leg), ("data",), f"{leg}", LEG_COLORS[leg][0])
            for leg in LEGS
            if topic.format(leg=leg) in scalars
        ]
        score_speed.append(Panel(title, tuple(lines)))
    if analysis.from_score:  # the score decided: it leads
        out += [*score_speed, Panel("|F_slip| (supporting evidence) and the paper's threshold", tuple(mags))]
    else:
        out += [Panel("|F_slip| and the slip threshold (N)", tuple(mags)), *score_speed]
    out.append(
        Panel(
            "lateral CoM and ZMP, world y (m)",
            (
                Line("/vsfs/com", ("point", "y"), "CoM y (corrected)", OTHER_COLORS[0]),
                Line("/vsfs/zmp", ("point", "y"), "ZMP y (measured)", OTHER_COLORS[1]),
            ),
        )
    )
    out.append(
        Panel(
            "contact and slip (1 = yes)",
            tuple(
                Line("/vsfs/contact", (field,), field.replace("_", " "), color)
                for field, color in (
                    ("left", LEG_COLORS["left"][0]),
                    ("right", LEG_COLORS["right"][0]),
                    ("slip_left", LEG_COLORS["left"][1]),
                    ("slip_right", LEG_COLORS["right"][1]),
                )
            ),
            states=True,
        )
    )
    return [panel for panel in (_with_data(analysis, p) for p in out) if panel.lines]


def _with_data(analysis: Analysis, panel: Panel) -> Panel:
    """The panel without its lines whose every value is NaN (a viewer would draw them empty)."""
    kept = []
    for line in panel.lines:
        values = line_values(analysis, line)
        if values is None or np.isfinite(values).any():
            kept.append(line)
    return Panel(panel.title, tuple(kept), panel.states)


def line_values(analysis: Analysis, line: Line) -> NDArray[np.float64] | None:
    """The values a line plots, from the analysis the MCAP was written from (None: not a per-row
    series of numbers, like the contact states and the threshold)."""
    e = analysis.estimate
    leg = line.topic.rsplit("/", 1)[-1]
    axis = {"x": 0, "y": 1}.get(line.path[-1], 0)
    if line.topic.startswith(("/vsfs/estimated/", "/vsfs/measured/")):
        forces = e.leg(leg)
        return (forces.est if "estimated" in line.topic else forces.meas)[:, axis]
    if line.topic == MAGNITUDE_TOPIC.format(leg=leg):
        slip = e.leg(leg).slip
        return np.hypot(slip[:, 0], slip[:, 1])
    if line.topic == SCORE_TOPIC.format(leg=leg) and e.score is not None:
        return e.score[:, LEGS.index(leg)]
    if line.topic == SPEED_TOPIC.format(leg=leg):
        vel = e.vel_left if leg == "left" else e.vel_right
        return None if vel is None else np.hypot(vel[:, 0], vel[:, 1])
    if line.topic == "/vsfs/com":
        return e.com[:, 1]
    if line.topic == "/vsfs/zmp":
        return e.zmp[:, 1]
    return None


def extent(analysis: Analysis, panel: Panel, threshold: float | None) -> tuple[float, float]:
    """The y range a panel's lines span (for a tool that saves a starting view), with a 5 % margin."""
    if panel.states:
        return -0.1, 1.1
    parts = [v for v in (line_values(analysis, line) for line in panel.lines) if v is not None]
    if threshold is not None and any(line.topic == THRESHOLD_TOPIC for line in panel.lines):
        parts.append(np.array([0.0, threshold]))
    values = np.concatenate(parts) if parts else np.zeros(0)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return (0.0, 1.0)
    lo, hi = float(values.min()), float(values.max())
    pad = 0.05 * (hi - lo) or 1.0
    return lo - pad, hi + pad
