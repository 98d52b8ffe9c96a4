"""Crash safety of `vsfs analyze`: SIGKILL it at random moments while it writes; whatever is left in
--out is either a complete, valid output or a hidden temporary file (`.<name>.<random>.tmp`) that no
output glob matches; a rerun then completes every output."""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import SeekingReader

from vsfs_cli.writers.csv_writer import EVENT_COLUMNS, SLIP_COLUMNS, STEP_COLUMNS

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sample_logs" / "slow_gait_slips.mcap"  # 10 s at 1 kHz: a write takes a moment
# the default formats, the summary and the record of the run
OUTPUTS = ("slip.csv", "events.csv", "steps.csv", "slip.mcap", "rrd", "summary.json", "vsfs-run.json")


def _start(log: Path, out: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    cmd = [sys.executable, "-m", "vsfs_cli", "analyze", str(log), "--out", str(out),
           "--mass", "114", "--com-height", "0.8"]  # fmt: skip
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _kill_while_writing(log: Path, out: Path, rng: random.Random) -> bool:
    """Start an analysis; SIGKILL it a random 0-30 ms after its first temporary file appears (or at a
    random moment if `rng` says so). True if it was killed before finishing."""
    proc = _start(log, out)
    at_random = rng.random() < 0.25
    deadline = time.monotonic() + (rng.uniform(0.3, 3.0) if at_random else 60.0)
    while proc.poll() is None and time.monotonic() < deadline:
        if not at_random and out.exists() and any(n.endswith(".tmp") for n in os.listdir(out)):
            time.sleep(rng.uniform(0.0, 0.03))
            break
        time.sleep(0.0005)
    killed = proc.poll() is None
    if killed:
        proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert proc.stderr is not None
    proc.stderr.close()
    return killed


def _check_outputs(out: Path, stem: str) -> set[str]:
    """Every file in out: a complete output, or a hidden .tmp. Returns the outputs present."""
    present = set()
    for path in out.iterdir():
        name = path.name
        if name.startswith(".") and name.endswith(".tmp"):
            assert not any(name.endswith(o) for o in OUTPUTS), name
            continue
        kind = name.removeprefix(f"{stem}.")
        assert kind in OUTPUTS, f"unexpected file {name}"
        present.add(kind)
        if kind in ("summary.json", "vsfs-run.json"):
            json.loads(path.read_text())  # complete JSON
            continue
        if kind == "slip.mcap":  # complete: footer and summary there, every chunk readable
            with path.open("rb") as f:
                reader = SeekingReader(f, validate_crcs=True)
                assert reader.get_summary() is not None, f"{name} has no summary"
                assert sum(1 for _ in reader.iter_messages()) > 0
            continue
        if kind == "rrd":  # Rerun's file header and footer magic
            data = path.read_bytes()
            assert data.startswith(b"RRF2"), name
            assert b"RRF2FOOT" in data[-16:], f"{name} is cut off"
            continue
        text = path.read_text()
        assert text.endswith("\n"), f"{name} is cut off"
        rows = list(csv.reader(text.splitlines()))
        columns = {"slip.csv": SLIP_COLUMNS, "steps.csv": STEP_COLUMNS}.get(kind, EVENT_COLUMNS)
        assert tuple(rows[0]) == columns
        assert all(len(r) == len(columns) for r in rows[1:]), f"{name} has a short row"
    if "summary.json" in present:  # written last: the others are there, and agree with it
        summary = json.loads((out / f"{stem}.summary.json").read_text())
        assert set(OUTPUTS) - {"vsfs-run.json"} <= present  # the record comes after the summary
        n_rows = sum(1 for _ in (out / f"{stem}.slip.csv").open()) - 1
        assert n_rows == summary["samples"]
    return present


def _kill_and_rerun(tmp_path: Path, runs: int, seed: int) -> int:
    rng = random.Random(seed)
    log = tmp_path / "walk.mcap"
    log.write_bytes(SAMPLE.read_bytes())
    out = tmp_path / "out"
    killed = 0
    for _ in range(runs):
        killed += _kill_while_writing(log, out, rng)
        if out.exists():
            _check_outputs(out, "walk")
    proc = _start(log, out)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err.decode()
    assert _check_outputs(out, "walk") == set(OUTPUTS)
    assert log.read_bytes() == SAMPLE.read_bytes()
    return killed


def test_sigkill_during_analyze_leaves_only_complete_outputs(tmp_path: Path) -> None:
    killed = _kill_and_rerun(tmp_path, runs=2, seed=7)
    assert killed >= 1, "the kills should land while the analysis runs"


@pytest.mark.slow
def test_sigkill_during_analyze_many_times(tmp_path: Path) -> None:
    killed = _kill_and_rerun(tmp_path, runs=25, seed=11)
    assert killed >= 15
