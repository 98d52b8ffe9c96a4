"""The engine split by stage, each step once (issue 22): one hash per log, the output checks once, one
run record that batch reads for freshness, one robot object in a Result."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import vsfs_cli
from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options
from vsfs_cli.sim.logfiles import example_log
from vsfs_cli.writers import stamp

ROBOT = {"mass": 114.0, "com_height": 0.8}


@pytest.fixture(scope="module")
def walk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return example_log(tmp_path_factory.mktemp("walk"))


@pytest.fixture(scope="module")
def walk_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An MCAP walk whose robot only its metadata gives (its vsfs.toml removed)."""
    log = example_log(tmp_path_factory.mktemp("walk_mcap"), suffix=".mcap")
    (log.parent / "vsfs.toml").unlink()
    return log


def test_one_analysis_hashes_the_log_once_and_plans_the_outputs_once(
    walk: Path, tmp_path: Path, monkeypatch
) -> None:
    from vsfs_cli.engine import outputs, read, run

    hashed, planned = [], []
    real_hash, real_plan = stamp.content_hash, outputs.plan_outputs

    def counting_hash(log: Path, stop=None) -> str:  # type: ignore[no-untyped-def]
        hashed.append(log)
        return real_hash(log, stop)

    def counting_plan(*args, **kwargs):  # type: ignore[no-untyped-def]
        planned.append(args)
        return real_plan(*args, **kwargs)

    monkeypatch.setattr(read, "content_hash", counting_hash)
    monkeypatch.setattr(run, "plan_outputs", counting_plan)
    result = analyze_log(walk, Options(out_dir=tmp_path, formats=("csv",), **ROBOT))
    assert len(hashed) == 1
    assert len(planned) == 1
    record = json.loads((tmp_path / "walk.vsfs-run.json").read_text())
    assert record["input_sha256"] == real_hash(walk)  # the hash taken beside the reader
    assert record["facts"]["events_left"] == result.summary["legs"]["left"]["events"]


def test_the_robot_is_one_object(walk_mcap: Path, monkeypatch, tmp_path: Path) -> None:
    """The log's metadata gives the robot: `config.robot` and `robot` say the same."""
    monkeypatch.chdir(tmp_path)  # no vsfs.toml from the working directory
    r = vsfs_cli.analyze(walk_mcap)
    assert r.config.source is None
    assert (r.config.robot.mass, r.config.robot.com_height) == (r.robot.mass, r.robot.com_height)
    assert r.robot.mass > 0


def test_batch_reuses_the_run_record_and_writes_no_stamp(walk: Path, tmp_path: Path) -> None:
    from vsfs_cli.batch.execute import execute

    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "walk.csv").write_bytes(walk.read_bytes())
    (logs / "vsfs.toml").write_text("[robot]\nmass = 114.0\ncom_height = 0.8\n")
    out = tmp_path / "out"
    first = execute([logs], out, Options(), jobs=1, show_progress=False)
    assert [r["status"] for r in first.rows] == ["ok"], first.rows
    assert not list(out.rglob("*.vsfs-stamp.json"))
    assert len(list(out.rglob("*.vsfs-run.json"))) == 1
    again = execute([logs], out, Options(), jobs=1, show_progress=False)
    assert again.skipped == 1
    assert again.rows == first.rows  # the row rebuilt from the record's facts
    # another format is not up to date (the record does not list it), nor another detector
    assert execute([logs], out, Options(formats=("csv", "parquet")), jobs=1, show_progress=False).skipped == 0
    assert execute([logs], out, Options(detector="paper"), jobs=1, show_progress=False).skipped == 0


def test_an_mcap_of_another_library_is_a_log_and_ours_is_not(walk: Path, tmp_path: Path) -> None:
    from vsfs_cli.engine.outputs import looks_like_log
    from vsfs_cli.readers.base import mcap_library

    result = vsfs_cli.analyze(walk, **ROBOT)
    ours = next(p for p in result.write(tmp_path, formats="mcap") if p.suffix == ".mcap")
    assert mcap_library(ours.read_bytes()[:4096]) == "vsfs"
    assert not looks_like_log(ours)
    theirs = tmp_path / "walk.mcap"
    from mcap.writer import Writer

    with theirs.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="rosbag2")
        w.finish()
    assert mcap_library(theirs.read_bytes()[:4096]) == "rosbag2"
    assert looks_like_log(theirs)


def test_a_run_removes_a_killed_runs_staging_folder_keeps_a_live_ones(walk: Path, tmp_path: Path) -> None:
    import subprocess
    import sys

    from vsfs_cli.writers import atomic

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()  # its pid: a process that ran no more
    out = tmp_path / "out"
    out.mkdir()
    killed = out / f".walk.{atomic._host()}.{child.pid}.0123abcd.tmp"
    killed.mkdir()
    (killed / "walk.events.csv").write_text("partial")
    live = out / f".other.{atomic._host()}.{os.getpid()}.89abcdef.tmp"
    live.mkdir()
    vsfs_cli.analyze(walk, **ROBOT).write(out, "csv")
    assert not killed.exists()
    assert live.exists()
