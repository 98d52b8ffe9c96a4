"""`vsfs simulate --engine physics`: its errors, and (-m slow) a log that `vsfs analyze` reads."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app

runner = CliRunner()
SCENARIOS = Path(__file__).resolve().parents[2] / "benchmarks" / "physics" / "scenarios.toml"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--engine", "warp"], "use lipm or physics"),
        (["--engine", "physics", "--slip", "left:1:0.2:40"], "--slip and --com-height are for --engine lipm"),
        (["--engine", "physics", "--scenario", "nope", "--scenarios", str(SCENARIOS)], "no scenario 'nope'"),
        (
            ["--engine", "physics", "--clean", "--scenario", "clean", "--scenarios", str(SCENARIOS)],
            "contradict",
        ),
    ],
)
def test_usage_errors_are_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    result = runner.invoke(app, ["simulate", str(tmp_path / "x.mcap"), *args])
    assert result.exit_code == 2
    assert message in result.output
    assert not (tmp_path / "x.mcap").exists()


def test_a_scenario_file_with_unknown_keys_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "s.toml"
    bad.write_text("[scenario.a]\nsteps = 2\nfriction = 0.1\n")
    result = runner.invoke(app, ["simulate", str(tmp_path / "x.mcap"), "--engine", "physics",
                                 "--scenario", "a", "--scenarios", str(bad)])  # fmt: skip
    assert result.exit_code == 2
    assert "unknown keys friction" in result.output


@pytest.mark.slow
def test_simulate_then_analyze(tmp_path: Path) -> None:
    log = tmp_path / "walk.mcap"
    result = runner.invoke(app, ["simulate", str(log), "--engine", "physics", "--scenario", "no_zmp",
                                 "--scenarios", str(SCENARIOS), "--steps", "3"])  # fmt: skip
    assert result.exit_code == 0, result.output
    truth = pd.read_csv(tmp_path / "walk.truth_events.csv")
    assert len(truth) > 0
    out = tmp_path / "out"
    result = runner.invoke(app, ["analyze", str(log), "--out", str(out), "--format", "csv", "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary  # the analysis ran through the TF path (no /zmp in this log)
    slip = pd.read_csv(out / "walk.slip.csv")
    assert slip["zmp_x"].abs().max() > 0.1  # a CoP built from the feet, moving along the walk


@pytest.mark.slow
def test_a_vsfs_toml_for_another_robot_is_not_overridden(tmp_path: Path) -> None:
    first = runner.invoke(app, ["simulate", str(tmp_path / "a.mcap"), "--engine", "physics", "--clean",
                                "--steps", "1"])  # fmt: skip
    assert first.exit_code == 0, first.output
    again = runner.invoke(app, ["simulate", str(tmp_path / "b.mcap"), "--engine", "physics", "--clean",
                                "--steps", "1"])  # fmt: skip
    assert again.exit_code == 0, again.output  # the same robot: its vsfs.toml agrees
    heavier = runner.invoke(app, ["simulate", str(tmp_path / "c.mcap"), "--engine", "physics", "--clean",
                                  "--steps", "1", "--mass", "80"])  # fmt: skip
    assert heavier.exit_code == 2
    assert "mass 60 (the simulation: 80)" in heavier.output
    assert not (tmp_path / "c.mcap").exists()
