"""`<stem>.foxglove.json`: a Foxglove layout for `<stem>.slip.mcap` (`--format foxglove`, with mcap).

Foxglove's layout file (Layouts, Import from file) is JSON: `configById` maps panel ids (`Plot!<id>`,
`StateTransitions!<id>`) to their settings, `layout` arranges the ids as a mosaic tree (`first`,
`second`, `direction`, `splitPercentage`), plus `globalVariables`, `userNodes` and `playbackConfig`.
Plots use message paths (`/vsfs/slip_magnitude/left.data`) on the log time ("receiveTime", the grid
stamp in vsfs's MCAP). A layout names topics, not files: open the MCAP, then import this layout.

Each panel's title is written under both keys the tools read: `foxglovePanelTitle` (Foxglove) and
`lichtblickPanelTitle` (Lichtblick, the open-source Foxglove Studio). The plots stand in two columns;
the State Transitions panel spans the bottom, as tall as its rows need: Lichtblick draws 64 px per
path plus a 30 px time axis under a 30 px toolbar, of a panel area taken as LAYOUT_HEIGHT_PX high.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from vsfs_cli.model.signals import Analysis
from vsfs_cli.writers.atomic import atomic_write
from vsfs_cli.writers.base import OutputJob
from vsfs_cli.writers.layouts import Line, Panel, panels

TITLE_KEYS = ("foxglovePanelTitle", "lichtblickPanelTitle")
STATE_ROW_PX, STATE_AXIS_PX, TOOLBAR_PX = 64, 30, 30
LAYOUT_HEIGHT_PX = 800  # the panel area of a 1080p screen, below the app bar, above the playback bar
SUFFIX = ".foxglove.json"
OUTPUTS = (SUFFIX,)
REQUIRES = ("mcap",)  # the layout describes the MCAP of the same run


def write(job: OutputJob) -> list[Path]:
    path = job.out_dir / f"{job.stem}{SUFFIX}"
    with atomic_write(path) as f:
        f.write(json.dumps(layout(job.analysis), indent=2) + "\n")
    return [path]


def message_path(line: Line) -> str:
    return line.topic + "".join(f".{p}" for p in line.path)


def layout(analysis: Analysis) -> dict[str, Any]:
    """The layout as plain data: one panel per `layouts.panels`, stacked top to bottom."""
    config: dict[str, Any] = {}
    plots: list[tuple[str, int]] = []
    states: list[tuple[str, int]] = []
    for k, panel in enumerate(panels(analysis)):
        kind = "StateTransitions" if panel.states else "Plot"
        panel_id = f"{kind}!vsfs{k}"
        config[panel_id] = _state_panel(panel) if panel.states else _plot_panel(panel)
        (states if panel.states else plots).append((panel_id, len(panel.lines)))
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": _arrange([i for i, _ in plots], states),
    }


def _titles(panel: Panel) -> dict[str, str]:
    return dict.fromkeys(TITLE_KEYS, panel.title)


def _plot_panel(panel: Panel) -> dict[str, Any]:
    return {
        **_titles(panel),
        "paths": [
            {
                "value": message_path(line),
                "enabled": True,
                "timestampMethod": "receiveTime",
                "label": line.label,
                "color": line.color,
            }
            for line in panel.lines
        ],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": False,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }


def _state_panel(panel: Panel) -> dict[str, Any]:
    return {
        **_titles(panel),
        "paths": [
            {"value": message_path(line), "timestampMethod": "receiveTime", "label": line.label}
            for line in panel.lines
        ],
        "isSynced": True,
    }


def state_height_px(rows: int) -> int:
    """What a State Transitions panel of `rows` paths needs to show every row."""
    return TOOLBAR_PX + rows * STATE_ROW_PX + STATE_AXIS_PX


def _arrange(plots: list[str], states: list[tuple[str, int]]) -> Any:
    """The plots in two columns (the first half left), the state panels below them, each as tall as
    its rows need."""
    half = (len(plots) + 1) // 2
    columns = [c for c in (_stack(plots[:half]), _stack(plots[half:])) if c is not None]
    top = columns[0] if columns else None
    if len(columns) == 2:
        top = {"first": top, "second": columns[1], "direction": "row", "splitPercentage": 50.0}
    for panel_id, rows in states:
        share = min(80.0, 100 * state_height_px(rows) / LAYOUT_HEIGHT_PX)
        if top is None:
            top = panel_id
            continue
        top = {
            "first": top,
            "second": panel_id,
            "direction": "column",
            "splitPercentage": round(100 - share, 3),
        }
    return top


def _stack(ids: list[str]) -> Any:
    """Panels stacked in a column, each the same height: a chain of splits, the first at 1/n."""
    if not ids:
        return None
    if len(ids) == 1:
        return ids[0]
    return {
        "first": ids[0],
        "second": _stack(ids[1:]),
        "direction": "column",
        "splitPercentage": round(100 / len(ids), 3),
    }
