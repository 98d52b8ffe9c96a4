"""`vsfs simulate --engine physics`: its errors, and (-m slow) a log that `vsfs analyze` reads."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app

runner = CliRunner()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--engine", "warp"], "use lipm or physics"),
        (["--engine", "physics", "--slip", "left:1:0.2:40"], "--slip and --com-height are for --engine lipm"),
        (["--engine", "physics", "--scenario", "nope"], "no scenario 'nope'"),
        (
            ["--engine", "physics", "--clean", "--scenario", "clean"],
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
                                 "--steps", "3"])  # fmt: skip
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


def test_scenarios_ship_with_the_package_and_load_from_any_folder(tmp_path: Path, monkeypatch) -> None:
    """Issue 21.6: --scenario NAME with no --scenarios reads the package's own file, wherever vsfs runs
    (an installed vsfs has no benchmarks/ folder beside it)."""
    import tomllib

    from vsfs_cli.sim.physics.scenarios import load_scenario

    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["simulate", "x.mcap", "--engine", "physics", "--scenario", "nope"])
    assert result.exit_code == 2
    assert "no scenario 'nope'; scenarios: clean, " in result.stderr, result.stderr  # the file was read
    assert load_scenario(None, "patch_several").patches
    pyproject = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    assert "scenarios.toml" in pyproject["tool"]["setuptools"]["package-data"]["vsfs_cli.sim.physics"]


def test_a_users_scenarios_file_is_still_taken(tmp_path: Path) -> None:
    mine = tmp_path / "mine.toml"
    mine.write_text("[scenario.mine]\nsteps = 2\n")
    result = runner.invoke(app, ["simulate", str(tmp_path / "x.mcap"), "--engine", "physics",
                                 "--scenario", "clean", "--scenarios", str(mine)])  # fmt: skip
    assert result.exit_code == 2
    assert f"{mine}: no scenario 'clean'; scenarios: mine" in result.stderr


def test_a_conflicting_vsfs_toml_is_refused_before_simulating(tmp_path: Path, monkeypatch) -> None:
    """Issue 21.8: the check comes first, not after the seconds of MuJoCo."""
    import vsfs_cli.sim.physics as physics

    def never(*args: object) -> None:
        raise AssertionError("simulated although the vsfs.toml was going to be refused")

    monkeypatch.setattr(physics, "simulate_physics", never)
    (tmp_path / "vsfs.toml").write_text("[robot]\nmass = 99.0\ncom_height = 0.7\n")
    result = runner.invoke(app, ["simulate", str(tmp_path / "w.mcap"), "--engine", "physics"])
    assert result.exit_code == 2, result.output
    assert "mass 99 (the simulation: 60)" in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vsfs.toml"]


def test_the_summary_line_gives_the_logs_length_and_the_time_taken(tmp_path: Path) -> None:
    """Issue 21.8: `simulated clean: log of 4.9 s, ...`: 3 s standing, one 0.9 s step, 1 s standing."""
    result = runner.invoke(app, ["simulate", str(tmp_path / "w.csv"), "--engine", "physics", "--clean",
                                 "--steps", "1"])  # fmt: skip
    assert result.exit_code == 0, result.output
    line = result.stdout.splitlines()[0]
    assert line.startswith("simulated clean: log of 4.9 s, 0 slips (simulating took "), line
    stamps = pd.read_csv(tmp_path / "w.truth.csv", usecols=["time_s"])["time_s"]
    assert stamps.iloc[-1] == pytest.approx(4.9)
