"""Issue 21.13: a command's output piped into a reader that stops early (`vsfs info LOG | head`) is
normal use: the command ends with its own exit code and prints no traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOG = SAMPLES / "slow_gait_slips.mcap"


def _into_a_closed_pipe(args: list[str], cwd: Path) -> subprocess.CompletedProcess[bytes]:
    """Run vsfs with stdout a pipe whose reader has already gone: its first write fails with EPIPE,
    as it does when `head` has read its lines and exited."""
    read, write = os.pipe()
    os.close(read)
    try:
        return subprocess.run([sys.executable, "-m", "vsfs_cli", *args], stdout=write,
                              stderr=subprocess.PIPE, cwd=cwd, timeout=120, check=False)  # fmt: skip
    finally:
        os.close(write)


@pytest.mark.parametrize(
    ("command", "code"),
    [
        (["info", str(LOG)], 0),
        (["analyze", str(LOG), "--out", "out", "--format", "csv"], 0),
        (["batch", "logs", "--out", "out", "--no-progress", "--jobs", "1"], 0),
        (["check", "logs", "--rules", "rules.toml", "--out", "out", "--no-progress", "--jobs", "1"], 0),
        (["check", "logs", "--rules", "strict.toml", "--out", "out", "--no-progress", "--jobs", "1"], 1),
        (["simulate", "sim/walk.csv", "--steps", "1"], 0),
    ],
    ids=["info", "analyze", "batch", "check", "check-failing", "simulate"],
)
def test_a_reader_that_stops_early_is_no_error(tmp_path: Path, command: list[str], code: int) -> None:
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / LOG.name).write_bytes(LOG.read_bytes())
    (tmp_path / "rules.toml").write_text("[rules]\nmax_slip_events = 10\n")
    (tmp_path / "strict.toml").write_text("[rules]\nmax_slip_events = 0\n")
    done = _into_a_closed_pipe(command, tmp_path)
    assert done.stderr == b"", done.stderr.decode()
    assert done.returncode == code  # the command's own code: a failing check still fails
