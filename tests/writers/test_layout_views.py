"""Issue 21, item 16: the Foxglove layout as Lichtblick draws it, and the PlotJuggler layout beside it
(one panel list): titles under both tools' keys, a colour per series, no panel without data, and a
State Transitions panel tall enough for its rows."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from vsfs_cli.model.params import DetectParams, RobotParams
from vsfs_cli.model.signals import Analysis, Signals
from vsfs_cli.writers import OutputJob, foxglove_writer, plotjuggler_writer

# Lichtblick's State Transitions panel (packages/suite-base/src/panels/StateTransitions/index.tsx): 64 px
# per path plus a 30 px time axis, under the panel toolbar (PANEL_TOOLBAR_MIN_HEIGHT, 30 px).
ROW_PX, AXIS_PX, TOOLBAR_PX = 64, 30, 30
SCREEN_PANEL_AREA_PX = 800  # a 1080p screen below Lichtblick's app bar and above its playback bar


def _fused_without_speed(analysis: Analysis, speed_left: bool = False) -> Analysis:
    """A fused analysis whose contact-point velocities are all NaN (no kinematics), or the left's known."""
    n = len(analysis.estimate.stamp_ns)
    nan = np.full((n, 2), np.nan)
    left = np.random.default_rng(1).normal(size=(n, 2)) if speed_left else nan
    est = replace(analysis.estimate, vel_left=left, vel_right=nan, score=np.zeros((n, 2)))
    return replace(analysis, estimate=est)


def _write(tmp_path: Path, analysis: Analysis, signals: Signals) -> tuple[dict[str, Any], ET.Element]:
    job = OutputJob(analysis=analysis, out_dir=tmp_path, stem="walk", signals=signals,
                    robot=RobotParams(40.0, 0.7), detect=DetectParams(slip_threshold=15.0))  # fmt: skip
    [fox] = foxglove_writer.write(job)
    [pj] = plotjuggler_writer.write(job)
    return json.loads(fox.read_text()), ET.parse(pj).getroot()


@pytest.fixture(scope="module")
def layouts(tmp_path_factory: pytest.TempPathFactory, gait: tuple[Analysis, Signals]) -> Any:
    analysis, signals = gait
    return _write(tmp_path_factory.mktemp("views"), analysis, signals)


def test_panel_titles_are_under_foxglove_and_lichtblick_keys(layouts: Any) -> None:
    fox, _ = layouts
    for config in fox["configById"].values():
        assert config["lichtblickPanelTitle"] == config["foxglovePanelTitle"]
        assert config["lichtblickPanelTitle"]


def test_every_series_of_a_panel_has_its_own_colour(layouts: Any) -> None:
    fox, pj = layouts
    plots = [c for pid, c in fox["configById"].items() if pid.startswith("Plot!")]
    force = [c for c in plots if "estimated vs measured" in c["foxglovePanelTitle"]]
    assert len(force) == 2
    for config in plots:
        colors = [p["color"] for p in config["paths"]]
        assert len(set(colors)) == len(colors), config["foxglovePanelTitle"]
    for plot in pj.iter("plot"):
        colors = [c.get("color") for c in plot.iter("curve")]
        assert len(set(colors)) == len(colors)
    measured = {
        p["label"]: p["color"] for c in force for p in c["paths"] if p["label"].startswith("measured")
    }
    assert measured["measured x"] != measured["measured y"]


def _fox_paths(fox: dict[str, Any]) -> set[str]:
    return {p["value"] for c in fox["configById"].values() for p in c["paths"]}


def _pj_curves(pj: ET.Element) -> set[str]:
    return {c.get("name", "") for c in pj.iter("curve")}


def test_a_series_without_data_is_left_out_of_both_layouts(
    tmp_path: Path, gait: tuple[Analysis, Signals]
) -> None:
    analysis, signals = gait
    fox, pj = _write(tmp_path, _fused_without_speed(analysis), signals)
    assert not any("slip_speed" in p for p in _fox_paths(fox))
    assert not any("slip_speed" in c for c in _pj_curves(pj))
    assert all(c["paths"] for c in fox["configById"].values())
    assert all(len(list(p.iter("curve"))) for p in pj.iter("plot"))
    assert "/vsfs/slip_score/left.data" in _fox_paths(fox)  # the score has data: it stays
    titles = [c["foxglovePanelTitle"] for c in fox["configById"].values()]
    assert [a.get("name") for a in pj.iter("DockArea")] == titles  # one panel list, one order

    one = tmp_path / "one"
    one.mkdir()
    fox, pj = _write(one, _fused_without_speed(analysis, speed_left=True), signals)
    assert {p for p in _fox_paths(fox) if "slip_speed" in p} == {"/vsfs/slip_speed/left.data"}
    assert {c for c in _pj_curves(pj) if "slip_speed" in c} == {"/vsfs/slip_speed/left/data"}


def _heights(node: Any, share: float = 1.0) -> dict[str, float]:
    """Each panel's share of the layout's height, from the mosaic tree."""
    if isinstance(node, str):
        return {node: share}
    first = node["splitPercentage"] / 100 if node["direction"] == "column" else 1.0
    second = 1 - first if node["direction"] == "column" else 1.0
    return {**_heights(node["first"], share * first), **_heights(node["second"], share * second)}


def test_the_state_transitions_panel_shows_all_its_rows(layouts: Any) -> None:
    fox, _ = layouts
    heights = _heights(fox["layout"])
    [state] = [pid for pid in heights if pid.startswith("StateTransitions!")]
    rows = len(fox["configById"][state]["paths"])
    assert rows == 4
    assert heights[state] * SCREEN_PANEL_AREA_PX >= TOOLBAR_PX + rows * ROW_PX + AXIS_PX
    plots = [h for pid, h in heights.items() if pid.startswith("Plot!")]
    assert min(plots) * SCREEN_PANEL_AREA_PX >= 120  # and the plots keep room to read
