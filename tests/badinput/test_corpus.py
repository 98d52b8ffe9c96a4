"""Every corpus case through `vsfs analyze`: the expected exit code, one clear stderr line, no
traceback, and outputs written completely or not at all (no temporary files left either)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from make_corpus import CASES, Case
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.writers import DEFAULT_FORMATS, writer_module

runner = CliRunner()
# every default format's files, the summary and the record of the run (writers/stamp.py)
OUTPUT_SUFFIXES = (
    *(s for f in DEFAULT_FORMATS for s in writer_module(f).OUTPUTS),
    ".summary.json",
    ".vsfs-run.json",
)


def _param(case: Case) -> object:
    marks = [pytest.mark.xfail(strict=True, reason=case.xfail)] if case.xfail else []
    return pytest.param(case, id=case.name, marks=marks)


@pytest.mark.parametrize("case", [_param(c) for c in CASES])
def test_corpus_case(case: Case, corpus: dict[str, Path], tmp_path: Path) -> None:
    log = corpus[case.name]
    out = tmp_path / "out"
    before = {p: p.stat().st_mtime_ns for p in log.parent.rglob("*")}
    result = runner.invoke(app, ["analyze", str(log), "--out", str(out)])
    err = result.stderr
    assert result.exit_code == case.exit_code, err
    assert case.stderr.lower() in err.lower(), err
    assert "Traceback" not in err
    assert "unexpected" not in err, "only VsfsError may reach the CLI"
    assert "not supported yet" not in err, "the reader for this format has not landed"
    errors = [line for line in err.splitlines() if line.startswith("vsfs: error:")]
    if case.exit_code:
        assert len(errors) == 1, err
        assert str(log.name) in errors[0] or case.config is not None, "the error names the file"
        assert err.count("\n") == 1, "one line on stderr"
    else:
        assert not errors
    files = sorted(p.name for p in out.iterdir()) if out.exists() else []
    assert not [f for f in files if f.endswith(".tmp")], files
    stem = log.stem if log.is_file() else log.name
    expected = sorted(stem + s for s in OUTPUT_SUFFIXES) if case.outputs else []
    assert files == expected
    if case.outputs:
        summary = json.loads((out / f"{stem}.summary.json").read_text())
        assert summary["samples"] > 0
        assert case.stderr.lower() in " ".join(summary["warnings"]).lower(), "warnings in the summary"
    # the input is untouched
    assert {p: p.stat().st_mtime_ns for p in log.parent.rglob("*")} == before


@pytest.mark.parametrize("case", [_param(c) for c in CASES if c.exit_code], ids=lambda c: c.name)
def test_debug_shows_the_traceback(case: Case, corpus: dict[str, Path], tmp_path: Path) -> None:
    result = runner.invoke(app, ["--debug", "analyze", str(corpus[case.name]), "--out", str(tmp_path)])
    assert result.exit_code == case.exit_code
    assert "Traceback" in result.stderr
    assert "not supported yet" not in result.stderr


def test_healthy_base_logs_analyse_cleanly(corpus_base, tmp_path: Path) -> None:
    for log in (corpus_base.mcap, corpus_base.csv):
        (log.parent / "vsfs.toml").write_text("[robot]\nmass = 114.0\ncom_height = 0.8\n")
        result = runner.invoke(app, ["analyze", str(log), "--out", str(tmp_path)])
        assert result.exit_code == 0, result.stderr
        assert "error" not in result.stderr


@pytest.mark.parametrize("case", [_param(c) for c in CASES], ids=lambda c: c.name)
def test_info_explains_or_lists(case: Case, corpus: dict[str, Path]) -> None:
    """`vsfs info` on the same inputs: a listing (exit 0) or one error line, never a crash."""
    result = runner.invoke(app, ["info", str(corpus[case.name])])
    assert result.exit_code in (0, 2, 3), result.stderr
    assert "Traceback" not in result.stderr
    assert "unexpected" not in result.stderr
    assert "not supported yet" not in result.stderr
    if result.exit_code:
        assert result.stderr.count("\n") == 1, result.stderr


BATCH_CASES = ("random.mcap", "truncated_in_chunk.mcap", "bad_crc.mcap", "empty.csv", "nan_run.csv",
               "truncated.bag", "config_negative_mass", "absurd_force.mcap")  # fmt: skip


def test_batch_over_bad_inputs_fails_each_bad_log_alone(corpus_base, tmp_path: Path) -> None:
    """`vsfs batch` over a mix: exit 1, each bad log one failed row with a one-line error, the partly
    usable ones ok with their warnings, and no traceback."""
    import csv

    from make_corpus import build_case

    root = tmp_path / "logs"
    cases = {c.name: c for c in CASES if c.name in BATCH_CASES}
    logs = {name: build_case(case, root, corpus_base) for name, case in cases.items()}
    out = tmp_path / "out"
    result = runner.invoke(app, ["batch", str(root), "--out", str(out), "--jobs", "2"])
    assert result.exit_code == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert "unexpected" not in result.stderr
    with (out / "batch_summary.csv").open(newline="") as f:
        rows = {Path(r["log"]).name: r for r in csv.DictReader(f)}
    assert len(rows) == len(cases)
    for name, case in cases.items():
        row = rows[logs[name].name]
        assert row["status"] == ("ok" if case.outputs else "failed"), (name, row)
        text = row["warnings"] if case.outputs else row["error"]
        assert case.stderr.lower() in text.lower(), (name, text)
        assert "\n" not in row["error"]
