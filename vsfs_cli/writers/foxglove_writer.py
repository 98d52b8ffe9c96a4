"""`<stem>.foxglove.json`: a Foxglove layout for `<stem>.slip.mcap` (`--format foxglove`, with mcap).

Foxglove's layout file (Layouts, Import from file) is JSON: `configById` maps panel ids (`Plot!<id>`,
`StateTransitions!<id>`) to their settings, `layout` arranges the ids as a mosaic tree (`first`,
`second`, `direction`, `splitPercentage`), plus `globalVariables`, `userNodes` and `playbackConfig`.
Plots use message paths (`/vsfs/slip_magnitude/left.data`) on the log time ("receiveTime", the grid
stamp in vsfs's MCAP). A layout names topics, not files: open the MCAP, then import this layout.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from vsfs_cli.model.signals import Analysis
from vsfs_cli.writers.atomic import atomic_write
from vsfs_cli.writers.base import OutputJob
from vsfs_cli.writers.layouts import Line, Panel, panels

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
    ids = []
    for k, panel in enumerate(panels(analysis)):
        kind = "StateTransitions" if panel.states else "Plot"
        panel_id = f"{kind}!vsfs{k}"
        config[panel_id] = _state_panel(panel) if panel.states else _plot_panel(panel)
        ids.append(panel_id)
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": _mosaic(ids),
    }


def _plot_panel(panel: Panel) -> dict[str, Any]:
    return {
        "foxglovePanelTitle": panel.title,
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
        "foxglovePanelTitle": panel.title,
        "paths": [
            {"value": message_path(line), "timestampMethod": "receiveTime", "label": line.label}
            for line in panel.lines
        ],
        "isSynced": True,
    }


def _mosaic(ids: list[str]) -> Any:
    """Panels stacked in a column, each the same height: a chain of splits, the first at 1/n."""
    if len(ids) == 1:
        return ids[0]
    return {
        "first": ids[0],
        "second": _mosaic(ids[1:]),
        "direction": "column",
        "splitPercentage": round(100 / len(ids), 3),
    }
