"""A hole in /tf across a slide's start (tests/cut_log.py on the layouts' physics log, shared with
test_robot_layout.py): the interpolated poses across it made the fused detector start the right foot's
slide 0.3 s early, inside the hole, where the physics had it on the ground and still; with no contact
point there the slide starts where the uncut log's does, and every other event is the uncut log's."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tests.cut_log import drop_span
from vsfs_cli.cli.app import app

HOLE_S = (2.0, 2.9)  # the right foot's slide on the ice starts at 3.02 s (the truth: 3.025 s)


def _events(log: Path, out: Path) -> list[tuple[str, float, float]]:
    result = CliRunner().invoke(
        app, ["analyze", str(log), "--out", str(out), "--format", "csv", "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    with (out / f"{log.stem}.events.csv").open() as f:
        return [(e["leg"], float(e["start_s"]), float(e["end_s"])) for e in csv.DictReader(f)]


@pytest.mark.parametrize("layout", ["simple", "robot"])
def test_no_slide_starts_in_a_hole_and_the_others_are_the_uncut_logs(
    layout_logs: dict[str, Path], tmp_path: Path, layout: str
) -> None:
    whole = _events(layout_logs[layout], tmp_path / "whole")
    cut = tmp_path / "cut.mcap"
    assert drop_span(layout_logs[layout], cut, "/tf", *HOLE_S) > 0
    (tmp_path / "vsfs.toml").write_bytes((layout_logs[layout].parent / "vsfs.toml").read_bytes())
    found = _events(cut, tmp_path / "cut")
    assert whole  # the uncut log's slides, all after the hole
    assert min(start for _, start, _ in whole) > HOLE_S[1]
    assert not [e for e in found if HOLE_S[0] <= e[1] < HOLE_S[1]]  # none starts where TF has no poses
    # to 10 ms: the smoother's knots after the hole see no leg odometry inside it, which moves an
    # event's edge by a row or two (here the slide's start: 3.019 -> 3.020 s)
    assert [(leg, round(a, 2), round(b, 2)) for leg, a, b in found] == [
        (leg, round(a, 2), round(b, 2)) for leg, a, b in whole
    ]
