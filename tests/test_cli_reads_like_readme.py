"""Issue 14, the CLI items: help with defaults and units, one-line usage errors, the events in the
terminal, a clear word for a folder or a display that is not there."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app

SAMPLES = Path(__file__).resolve().parent.parent / "sample_logs"


def _vsfs(*args: object, env: dict[str, str] | None = None):
    return CliRunner().invoke(app, [str(a) for a in args], env=env)


@pytest.mark.parametrize("command", ["analyze", "info", "simulate", "view", "batch", "check"])
def test_help_has_no_placeholders_and_every_option_a_default(command: str) -> None:
    text = _vsfs(command, "--help").stdout
    assert not re.search(r"<\w+(\[\w+\])?>|\{\w+\}", text), text  # <bool>, <list[Path]>, {log}
    assert "The  to" not in text
    for flag in ("--slip-threshold", "--min-slip-duration", "--split", "--time-source", "--steps", "--seed"):
        if flag in text:
            entry = text[text.index(flag) :].split("\n  -", 1)[0]
            assert "default" in entry, entry


def test_the_dask_extra_is_named_in_the_help() -> None:
    assert "cli[dask]" in _vsfs("batch", "--help").stdout


def test_a_bad_value_is_one_line_naming_the_flag_and_the_value() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "vsfs_cli", "analyze", "x.mcap", "--mass", "114kg"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("vsfs: error: --mass '114kg'")


def test_analyze_prints_the_events(tmp_path: Path) -> None:
    out = _vsfs("analyze", SAMPLES / "slow_gait_slips.mcap", "--out", tmp_path, "--format", "csv").stdout
    assert "events:" in out
    assert re.search(r"right\s+2\.15\d\s+0\.\d+\s+\d+\.\d", out), out


def test_analyze_of_a_folder_suggests_batch_and_a_storage_file_the_bag_folder() -> None:
    folder = _vsfs("analyze", SAMPLES)
    assert folder.exit_code == 2
    assert "vsfs batch" in folder.stderr
    storage = _vsfs("analyze", SAMPLES / "short_gait_ros2_mcap" / "short_gait_ros2_mcap.mcap.zstd")
    assert storage.exit_code == 2
    assert "pass the bag folder" in storage.stderr


def test_view_without_a_display_says_web_or_no_open(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    done = _vsfs("view", SAMPLES / "slow_gait_slips.mcap", "--out", tmp_path)
    assert done.exit_code == 2
    assert "--web" in done.stderr
    assert "--no-open" in done.stderr


def test_check_takes_report_and_the_old_format_name(tmp_path: Path) -> None:
    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\nmax_slip_events = 10\n")
    log = tmp_path / "logs" / "walk.mcap"
    log.parent.mkdir()
    log.write_bytes((SAMPLES / "slow_gait_slips.mcap").read_bytes())
    check = ("check", log.parent, "--rules", rules, "--out", tmp_path / "o", "--no-progress")
    new = _vsfs(*check, "--report", "text")
    old = _vsfs(*check, "--format", "text")
    assert new.exit_code == old.exit_code == 0, new.output + old.output
    assert "1 log," in new.stdout
    assert "--format" not in _vsfs("check", "--help").stdout


def test_info_opens_with_a_header_like_mcap_info() -> None:
    out = _vsfs("info", SAMPLES / "slow_gait_slips.mcap").stdout
    head = dict(line.split(":", 1) for line in out.split("\n\n", 1)[0].splitlines())
    assert head["format"].strip() == "mcap, compression zstd"
    assert head["start"].strip().startswith("2025-12-06 05:46:40.001 UTC")
    assert head["duration"].strip() == "7.000 s"
    assert head["messages"].strip() == "12250"
    assert head["metadata"].strip() == "mass 114, com_height 0.8"
