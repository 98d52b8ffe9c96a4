"""The progress display of `vsfs analyze` on stderr: bytes read, then the stages; only on a terminal,
never with --no-progress, never on stdout, and cleared when the work ends."""

from __future__ import annotations

from io import StringIO
from pathlib import Path

import pytest
from rich.console import Console
from rich.text import Text
from typer.testing import CliRunner

from vsfs_cli.cli import progress as progress_mod
from vsfs_cli.cli.app import app
from vsfs_cli.cli.progress import PhaseProgress

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "slow_gait_slips.mcap"
ERASE_LINE = "\x1b[2K"
runner = CliRunner()


def _terminal() -> tuple[StringIO, Console]:
    buf = StringIO()
    return buf, Console(file=buf, force_terminal=True, width=120)


def test_bytes_while_reading_then_the_stage() -> None:
    buf, console = _terminal()
    with PhaseProgress(console=console, delay=0) as p:
        p("reading log.mcap")
        p.meter.total, p.meter.reading = 2_000_000, True
        p.meter.read("log.mcap", 0, 500_000)
        p.refresh()
        quarter = buf.getvalue()
        p.meter.read("log.mcap", 500_000, 1_000_000)
        p.refresh()
        three_quarters = buf.getvalue()[len(quarter) :]
        p.meter.reading = False  # as read_log leaves it
        p("aligning the channels")
        p.refresh()
        aligning = buf.getvalue()[len(quarter) + len(three_quarters) :]
    assert "reading log.mcap" in quarter
    assert "0.5/2.0 MB" in quarter
    assert "1.5/2.0 MB" in three_quarters
    assert "aligning the channels" in aligning
    assert "MB" not in aligning  # the bytes columns go with the reading
    assert buf.getvalue().endswith(ERASE_LINE)  # cleared: the last thing written erases its line


def test_shown_in_the_middle_of_a_read() -> None:
    """The usual case: the delay ends while the reader reads."""
    buf, console = _terminal()
    p = PhaseProgress(console=console, delay=0)
    p("reading log.mcap")
    p.meter.total, p.meter.reading = 4_000_000, True
    p.meter.read("log.mcap", 0, 1_000_000)
    with p:
        p.refresh()
    assert "1.0/4.0 MB" in buf.getvalue()


@pytest.mark.parametrize(("enabled", "terminal"), [(False, True), (True, False)])
def test_nothing_without_a_terminal_or_with_no_progress(enabled, terminal) -> None:
    buf = StringIO()
    console = Console(file=buf, force_terminal=terminal, width=120)
    with PhaseProgress(enabled, console=console, delay=0) as p:
        p("reading log.mcap")
        p.refresh()
    assert buf.getvalue() == ""


def test_not_shown_before_the_delay() -> None:
    buf, console = _terminal()
    with PhaseProgress(console=console, delay=60) as p:
        p("reading log.mcap")
        p.refresh()
    assert buf.getvalue() == ""


class _OnTerminal(PhaseProgress):
    """What `vsfs analyze` shows, as if stderr were a terminal and the work slow."""

    made: list[_OnTerminal] = []  # noqa: RUF012

    def __init__(self, enabled: bool = True) -> None:
        self.buf, console = _terminal()
        super().__init__(enabled, delay=0, console=console)
        self.made.append(self)


@pytest.fixture
def on_terminal(monkeypatch) -> list[_OnTerminal]:
    _OnTerminal.made = []
    monkeypatch.setattr(progress_mod, "PhaseProgress", _OnTerminal)
    return _OnTerminal.made


def test_analyze_feeds_the_bar_the_bytes_read(tmp_path, on_terminal) -> None:
    r = runner.invoke(app, ["analyze", str(SAMPLE), "--out", str(tmp_path), "--format", "csv"])
    assert r.exit_code == 0, r.output
    (shown,) = on_terminal
    size = SAMPLE.stat().st_size
    assert shown.meter.total == size
    assert shown.meter.done == size
    assert not shown.meter.reading
    drawn = shown.buf.getvalue()
    assert "vsfs analyze:" in drawn
    assert drawn.endswith(ERASE_LINE)  # cleared when done
    assert "vsfs analyze:" not in r.stdout  # nothing of it on stdout


def test_no_progress_draws_nothing(tmp_path, on_terminal) -> None:
    args = ["analyze", str(SAMPLE), "--out", str(tmp_path), "--format", "csv", "--no-progress"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    (shown,) = on_terminal
    assert shown.buf.getvalue() == ""


def test_not_a_terminal_prints_nothing_on_stderr(tmp_path) -> None:
    """CliRunner's stderr is no terminal (as a pipe or CI): stderr stays empty for a clean sample."""
    r = runner.invoke(app, ["analyze", str(SAMPLE), "--out", str(tmp_path), "--format", "csv"])
    assert r.exit_code == 0, r.output
    assert r.stderr == ""
    assert "events" in r.stdout or "slip" in r.stdout


def test_a_pass_over_the_messages_then_fits_80_columns() -> None:
    """Once the bytes are read, a decoding pass shows its messages; one line of at most 80 columns,
    the counts whole (the description gives way)."""
    buf = StringIO()
    console = Console(file=buf, force_terminal=True, width=80)
    with PhaseProgress(console=console, delay=0) as p:
        p("reading a_log_with_a_rather_long_name_from_the_robot_fleet.mcap")
        p.meter.total, p.meter.reading = 70_700_000, True
        p.meter.read("log.mcap", 0, 70_700_000)
        p.refresh()
        bytes_drawn = buf.getvalue()
        p.meter.begin("decoding /tf", 149_502)
        p.meter.advance(48_000)
        p.refresh()
        decoding = buf.getvalue()[len(bytes_drawn) :]
    assert "70.7/70.7 MB" in bytes_drawn
    assert "decoding /tf" in decoding
    assert "48000/149502" in decoding
    assert "MB" not in decoding
    plain = Text.from_ansi(buf.getvalue()).plain
    lines = [line for chunk in plain.split("\r") for line in chunk.split("\n") if line.strip()]
    assert lines
    assert max(len(line) for line in lines) <= 80
