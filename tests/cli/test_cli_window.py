"""--start / --end on the commands (issue 15): analyze, batch, check and view all read only the window,
and a batch's stamp holds it, so a log analysed with another window is analysed again."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

runner = CliRunner()


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("cli_window") / "logs"
    sim = simulate(GaitSpec(steps=2, seed=9))
    write_simulation(sim, root / "a" / "walk.mcap")
    write_simulation(sim, root / "b" / "walk.bag")
    return root


def _rows(path: Path) -> int:
    return len(pd.read_csv(path))


def test_analyze_reads_the_window(logs: Path, tmp_path: Path) -> None:
    got = runner.invoke(app, ["analyze", str(logs / "a" / "walk.mcap"), "--out", str(tmp_path), "-f", "csv",
                              "--start", "1", "--end", "3.5"])  # fmt: skip
    assert got.exit_code == 0, got.output
    assert 2490 <= _rows(tmp_path / "walk.slip.csv") <= 2501


def test_batch_takes_the_window_and_stamps_it(logs: Path, tmp_path: Path) -> None:
    args = ["batch", str(logs), "--out", str(tmp_path), "--no-progress", "--jobs", "1"]
    first = runner.invoke(app, [*args, "--start", "1", "--end", "3"])
    assert first.exit_code == 0, first.output
    for sub in ("a", "b"):
        assert 1990 <= _rows(tmp_path / sub / "walk.slip.csv") <= 2001
    again = runner.invoke(app, [*args, "--start", "1", "--end", "3"])
    assert "(2 up to date)" in again.output
    wider = runner.invoke(app, [*args, "--start", "1", "--end", "4"])
    assert "(0 up to date)" in wider.output, wider.output
    assert 2990 <= _rows(tmp_path / "a" / "walk.slip.csv") <= 3001


def test_batch_refuses_a_bad_bound_before_any_log(logs: Path, tmp_path: Path) -> None:
    got = runner.invoke(app, ["batch", str(logs), "--out", str(tmp_path), "--start", "later"])
    assert got.exit_code == 2
    assert "--start 'later' is not a time" in got.output


def test_check_fails_a_log_whose_window_is_outside(logs: Path, tmp_path: Path) -> None:
    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\nmax_slip_events = 100\n")
    args = ["check", str(logs / "a"), "--rules", str(rules), "--out", str(tmp_path / "o"), "--no-progress"]
    ok = runner.invoke(app, [*args, "--start", "0.5", "--end", "4"])
    assert ok.exit_code == 0, ok.output
    outside = runner.invoke(app, [*args, "--start", "500"])
    assert outside.exit_code == 1
    assert "lies after the log's end" in outside.output


def test_view_analyses_the_window_instead_of_reusing(logs: Path, tmp_path: Path) -> None:
    log = logs / "a" / "walk.mcap"
    args = ["view", str(log), "--out", str(tmp_path), "--no-open"]
    assert "wrote" in runner.invoke(app, args).output
    assert "reusing" in runner.invoke(app, args).output
    windowed = runner.invoke(app, [*args, "--start", "1", "--end", "2"])
    assert windowed.exit_code == 0, windowed.output
    assert "wrote" in windowed.output
