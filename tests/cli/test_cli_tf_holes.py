"""A hole in /tf (a node's restart, a full queue, a bag split), cut out of a real log with the mcap
library (tests/cut_log.py): analyze warns once on stderr, the summary's `kinematic_gaps` says the same,
the hole's rows have no contact-point velocity, and the fused detector invents no slip there while it
still finds the slips outside it."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tests.cut_log import drop_span
from vsfs_cli.cli.app import app

runner = CliRunner()


def _analyze(log: Path, out: Path):  # type: ignore[no-untyped-def]
    result = runner.invoke(app, ["analyze", str(log), "--out", str(out), "--format", "csv", "--no-progress"])
    assert result.exit_code == 0, result.output
    return result


def _gap_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "/tf has" in line and "without kinematics" in line]


def test_a_tf_hole_is_warned_once_summarised_and_has_no_velocity(tf_walk, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The session's TF walk (tests/conftest.py: TF through base_link at 200 Hz) without 0.5 s of /tf."""
    log = tmp_path / "walk.mcap"
    assert drop_span(tf_walk.log("mcap"), log, "/tf", 2.0, 2.5) == 100
    shutil.copy(tf_walk.log("mcap").parent / "vsfs.toml", tmp_path)
    result = _analyze(log, tmp_path / "o")
    lines = _gap_lines(result.stderr)
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("vsfs: warning: /tf has 1 gap over 40 ms (longest 0.5")  # 8 periods of 5 ms
    gaps = json.loads((tmp_path / "o" / "walk.summary.json").read_text())["kinematic_gaps"]
    assert gaps["topic"] == "/tf"
    assert gaps["gaps"] == 1
    assert gaps["over_s"] == pytest.approx(0.04, abs=1e-4)
    assert 0.49 < gaps["longest_s"] < 0.52
    assert 1.9 < gaps["longest_at_s"] < 2.1
    assert gaps["without_kinematics_s"] == pytest.approx(gaps["longest_s"], abs=1e-9)
    with (tmp_path / "o" / "walk.slip.csv").open() as f:
        rows = list(csv.DictReader(f))
    t0 = gaps["longest_at_s"]
    inside = [r for r in rows if t0 + 0.01 < float(r["time_s"]) < t0 + gaps["longest_s"] - 0.01]
    outside = [r for r in rows if abs(float(r["time_s"]) - t0 - gaps["longest_s"] / 2) > 0.4]
    assert inside
    assert all(math.isnan(float(r["vel_left_x"])) for r in inside)
    assert all(math.isfinite(float(r["vel_left_x"])) for r in outside)
    assert all(math.isfinite(float(r["score_left"])) for r in rows)  # the paper's evidence there
    whole = _analyze(tf_walk.log("mcap"), tmp_path / "whole")
    assert not _gap_lines(whole.stderr)
    summary = json.loads((tmp_path / "whole" / "log.summary.json").read_text())
    assert summary["kinematic_gaps"] is None


@pytest.mark.slow
def test_no_slip_is_invented_in_a_hole_and_the_others_are_still_found(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The bench's patch_one (MuJoCo, ~5 s to simulate) without /tf from 9.5 s on: held poses there made
    the fused detector find two slips in 9.5-10.4 s that the physics never had (truth: none after 7.6
    s); now those rows have no kinematics, and the slips before the hole are the uncut log's."""
    monkeypatch.chdir(tmp_path)
    made = runner.invoke(app, ["simulate", "walk.mcap", "--engine", "physics", "--scenario", "patch_one"])
    assert made.exit_code == 0, made.output
    drop_span(tmp_path / "walk.mcap", tmp_path / "cut.mcap", "/tf", 9.5, 1e3)
    _analyze(tmp_path / "walk.mcap", tmp_path / "o")
    result = _analyze(tmp_path / "cut.mcap", tmp_path / "o")
    assert len(_gap_lines(result.stderr)) == 1

    def events(name: str) -> list[tuple[str, float, float]]:
        with (tmp_path / "o" / f"{name}.events.csv").open() as f:
            return [(e["leg"], float(e["start_s"]), float(e["end_s"])) for e in csv.DictReader(f)]

    whole, cut = events("walk"), events("cut")
    assert whole
    assert max(e[1] for e in whole) < 9.0
    assert cut == whole
