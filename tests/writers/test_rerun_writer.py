"""`<stem>.rrd` verifies with Rerun's own CLI and holds the entities and rows we logged."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from vsfs_cli.model.signals import Analysis, Signals
from vsfs_cli.writers import rerun_writer
from vsfs_cli.writers.base import OutputJob

RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or "rerun"
CHUNK = re.compile(r"with (\d+) rows .* - (/\S+) - data columns: \[(.*)\]")


@pytest.fixture(scope="module")
def analysis(gait_analysis: Analysis) -> Analysis:
    """The walking gait of conftest.make_gait (not the random table of make_analysis)."""
    return gait_analysis


@pytest.fixture(scope="module")
def signals(gait_signals: Signals) -> Signals:
    return gait_signals


def rows_by_entity(path: Path) -> Counter[tuple[str, str]]:
    """(entity, first data column) -> rows, summed over the recording's chunks (blueprint excluded)."""
    out = subprocess.run(
        [RERUN, "rrd", "print", str(path)], capture_output=True, text=True, check=True
    ).stdout
    rows: Counter[tuple[str, str]] = Counter()
    for n, entity, cols in CHUNK.findall(out):
        if not entity.startswith(
            (
                "/view",
                "/container",
                "/viewport",
                "/time_panel",
                "/blueprint_panel",
                "/selection_panel",
                "/top_panel",
            )
        ):
            rows[(entity, cols.split()[0])] += int(n)
    return rows


@pytest.fixture(scope="module")
def rrd(tmp_path_factory: pytest.TempPathFactory, analysis: Analysis, signals: Signals) -> Path:
    out_dir = tmp_path_factory.mktemp("rrd")
    [path] = rerun_writer.write(OutputJob(analysis, out_dir, "walk", signals=signals, timeline="header_time"))
    return path


def test_rrd_verifies(rrd: Path) -> None:
    result = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "verified without error" in result.stdout + result.stderr


def test_entities_and_row_counts(rrd: Path, analysis: Analysis) -> None:
    n = len(analysis.estimate.stamp_ns)
    rows = rows_by_entity(rrd)
    for leg in ("left", "right"):
        assert rows[(f"/forces/{leg}/estimated", "Scalars:scalars")] == n
        assert rows[(f"/forces/{leg}/measured", "Scalars:scalars")] == n
        assert rows[(f"/forces/{leg}/slip", "Scalars:scalars")] == n
        assert rows[(f"/forces/{leg}/threshold", "Scalars:scalars")] == 2
        assert rows[(f"/forces/{leg}/events", "Scalars:scalars")] == sum(
            ev.leg == leg for ev in analysis.events
        )
        assert rows[(f"/top/feet/{leg}", "Boxes3D:centers")] == n
        assert rows[(f"/top/force/{leg}", "Arrows3D:origins")] == n
        assert rows[(f"/contact/{leg}", "StateChange:state")] > 2
    assert rows[("/top/com", "Points3D:positions")] == n
    assert rows[("/top/zmp", "Points3D:positions")] == n
    assert rows[("/events", "TextLog:level")] == len(analysis.events)
    assert rows[("/phase", "StateChange:state")] > 4


def test_events_are_warnings_with_the_peak(rrd: Path, analysis: Analysis) -> None:
    out = subprocess.run([RERUN, "rrd", "print", "-vvv", str(rrd)], capture_output=True, text=True).stdout
    ev = analysis.events[0]
    assert f"{ev.leg} foot slip" in out
    assert f"peak {ev.peak_n:.1f} N" in out
    assert "WARN" in out


def test_timeline_is_named_after_the_time_base(rrd: Path) -> None:
    out = subprocess.run([RERUN, "rrd", "print", "-vv", str(rrd)], capture_output=True, text=True).stdout
    assert "header_time" in out


def test_log_time_is_refused_as_a_timeline(tmp_path: Path, analysis: Analysis) -> None:
    with pytest.raises(ValueError, match="log_time"):
        rerun_writer.write(OutputJob(analysis, tmp_path, "x", timeline="log_time"))
    assert list(tmp_path.iterdir()) == []


def test_footprints_follow_single_support(analysis: Analysis) -> None:
    left, right = rerun_writer.footprints(analysis.estimate)
    assert left.shape == right.shape == analysis.estimate.zmp.shape
    assert (left[:, 1] > 0.05).mean() > 0.9  # the left foot lies left of the walking line
    assert (right[:, 1] < -0.05).mean() > 0.9


@pytest.mark.slow  # speed is measured by benchmarks; run with -m slow
def test_300k_steps_write_within_budget(tmp_path: Path, gait_factory, budget) -> None:
    """A 5-minute 1 kHz log writes in at most 3 s (including importing rerun)."""
    analysis, signals = gait_factory(300_000)
    job = OutputJob(analysis, tmp_path, "big", signals=signals)
    elapsed = budget(lambda: rerun_writer.write(job), 3.0, "rrd 300k steps")
    assert elapsed <= 3.0


PER_STEP = (("/top/com", "Points3D:positions"), ("/top/feet/left", "Boxes3D:centers"),
            ("/top/force/right", "Arrows3D:origins"), ("/forces/left/estimated", "Scalars:scalars"),
            ("/forces/right/slip", "Scalars:scalars"), ("/lateral/com_y", "Scalars:scalars"))  # fmt: skip


def test_per_step_entities_go_in_blocks_of_rows(
    tmp_path: Path, analysis: Analysis, signals: Signals, rrd: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An hour's grid sent whole per entity held ~2.5 GB beside the analysis: each per-step entity
    goes in chunks of at most SEND_ROWS rows, and the rows are those of one whole send."""
    monkeypatch.setattr(rerun_writer, "SEND_ROWS", 1000)
    job = OutputJob(analysis, tmp_path, "walk", signals=signals, timeline="header_time")
    [path] = rerun_writer.write(job)
    printed = subprocess.run([RERUN, "rrd", "print", str(path)], capture_output=True, text=True, check=True)
    sizes: dict[tuple[str, str], list[int]] = {}
    for n, entity, cols in CHUNK.findall(printed.stdout):
        sizes.setdefault((entity, cols.split()[0]), []).append(int(n))
    n = len(analysis.estimate.stamp_ns)
    assert n > 3000  # several blocks
    for key in PER_STEP:
        assert len(sizes[key]) == -(-n // 1000), (key, sizes[key])
        assert max(sizes[key]) <= 1000, (key, sizes[key])
    assert rows_by_entity(path) == rows_by_entity(rrd)
