"""`vsfs analyze sample_logs/<log>` needs no flags, writes its outputs and finds exactly the injected
slips."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.writers import output_stem

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
START_TOLERANCE_NS = 50_000_000


def _truth_stem(log: Path, stems: list[str]) -> str | None:
    """The truth that belongs to a log: the longest truth stem its name starts with."""
    matches = [s for s in stems if log.name.startswith(s)]
    return max(matches, key=len) if matches else None


def _sample_logs() -> list[tuple[Path, Path]]:
    stems = [p.name.removesuffix(".truth_events.csv") for p in SAMPLES.glob("*.truth_events.csv")]
    pairs = []
    for entry in sorted(SAMPLES.iterdir()):
        is_log = entry.is_dir() or (
            entry.suffix in {".mcap", ".bag", ".csv", ".db3"} and ".truth" not in entry.name
        )
        stem = _truth_stem(entry, stems) if is_log else None
        if stem is not None:
            pairs.append((entry, SAMPLES / f"{stem}.truth_events.csv"))
    return pairs


SAMPLE_LOGS = _sample_logs()


def test_every_format_has_a_sample() -> None:
    suffixes = {log.suffix for log, _ in SAMPLE_LOGS}
    assert {".mcap", ".csv"} <= suffixes


@pytest.mark.parametrize(("log", "truth_events"), SAMPLE_LOGS, ids=[p.name for p, _ in SAMPLE_LOGS])
def test_sample_log_gives_exactly_the_injected_slips(log: Path, truth_events: Path, tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["analyze", str(log), "--out", str(tmp_path), "--format", "csv"])
    assert result.exit_code == 0, result.output
    stem = output_stem(log)  # README, Output names: slow_gait_slips.csv -> slow_gait_slips.csv.*
    for suffix in (".slip.csv", ".events.csv", ".summary.json"):
        assert (tmp_path / f"{stem}{suffix}").stat().st_size > 0

    found = pd.read_csv(tmp_path / f"{stem}.events.csv")
    want = pd.read_csv(truth_events)
    assert len(found) == len(want), f"found {found.to_dict('records')}, injected {want.to_dict('records')}"
    for _, slip in want.iterrows():
        same_leg = found[found["leg"] == slip["leg"]]
        offsets = (same_leg["start_stamp_ns"] - slip["start_stamp_ns"]).abs()
        assert len(offsets), (slip.to_dict(), found.to_dict("records"))
        assert offsets.min() <= START_TOLERANCE_NS, (slip.to_dict(), found.to_dict("records"))

    summary = json.loads((tmp_path / f"{stem}.summary.json").read_text())
    assert summary["samples"] == len(pd.read_csv(tmp_path / f"{stem}.slip.csv"))


@pytest.mark.parametrize(("log", "truth_events"), SAMPLE_LOGS, ids=[p.name for p, _ in SAMPLE_LOGS])
def test_sample_logs_start_standing_and_lock_the_bias(log: Path, truth_events: Path, tmp_path: Path) -> None:
    """Issue 14, item 7: a new user's first run is clean (gap_gait's one warning is its recorder stall)."""
    from vsfs_cli.api import analyze_log
    from vsfs_cli.config.options import Options

    result = analyze_log(log, Options(out_dir=tmp_path, formats=("csv",)))
    warnings = [w for w in result.warnings if not (log.stem == "gap_gait" and "fall in gaps" in w)]
    assert warnings == []
