"""`vsfs batch` and `vsfs check` through the CLI: exit codes and one-line errors."""

from __future__ import annotations

import builtins
from pathlib import Path

import pytest
from batch_support import good_log
from typer.testing import CliRunner

from vsfs_cli.cli.app import app

runner = CliRunner()


def one_line_error(result, *needles: str) -> None:
    lines = [line for line in result.stderr.splitlines() if line.startswith("vsfs: error:")]
    assert len(lines) == 1, result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert "Traceback" not in result.stderr


def test_bad_rule_is_exit_2_naming_the_key(tmp_path: Path) -> None:
    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\nmax_slip_events = 1\nmax_peak = 3\n")
    result = runner.invoke(app, ["check", str(tmp_path), "--rules", str(rules), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    one_line_error(result, "rules.max_peak")


def test_bad_rule_value_is_exit_2_before_any_analysis(tmp_path: Path) -> None:
    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\nmax_slip_time_fraction = 1.5\n")
    good_log(tmp_path / "logs" / "a.csv")
    result = runner.invoke(
        app, ["check", str(tmp_path / "logs"), "--rules", str(rules), "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2
    one_line_error(result, "rules.max_slip_time_fraction", "1.5")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["batch", "{tmp}/nope", "--out", "{tmp}/o"], "no such file"),
        (["batch", "{tmp}/empty", "--out", "{tmp}/o"], "no logs"),
        (["batch", "{tmp}/logs", "--out", "{tmp}/o", "--glob", "*.bag"], "--glob"),
        (["batch", "{tmp}/logs", "--out", "{tmp}/o", "--jobs", "0"], "--jobs"),
        (["batch", "{tmp}/logs", "--out", "{tmp}/o", "--mass", "-3"], "--mass"),
        (["batch", "{tmp}/logs", "--out", "{tmp}/o", "--format", "docx"], "docx"),
        (["check", "{tmp}/logs", "--rules", "{tmp}/r.toml", "--format", "html"], "--format"),
        (["check", "{tmp}/logs", "--rules", "{tmp}/missing.toml"], "missing.toml"),
    ],
)
def test_usage_errors_are_exit_2(tmp_path: Path, args: list[str], needle: str) -> None:
    good_log(tmp_path / "logs" / "a.csv")
    (tmp_path / "r.toml").write_text("[rules]\n")
    (tmp_path / "empty").mkdir()
    result = runner.invoke(app, [a.replace("{tmp}", str(tmp_path)) for a in args])
    assert result.exit_code == 2, result.output
    one_line_error(result, needle)


def test_scheduler_without_dask_is_exit_2_saying_what_to_install(tmp_path: Path, monkeypatch) -> None:
    real_import = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name == "distributed" or name.startswith(("distributed.", "dask")):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    good_log(tmp_path / "logs" / "a.csv")
    result = runner.invoke(app, ["batch", str(tmp_path / "logs"), "--out", str(tmp_path / "o"),
                                 "--scheduler", "tcp://127.0.0.1:8786"])  # fmt: skip
    assert result.exit_code == 2
    one_line_error(result, 'pip install "vsfs-cli[dask]"')


def test_cli_defaults_are_the_batch_settings_defaults(tmp_path: Path, monkeypatch) -> None:
    """The stamps hash the settings: `vsfs batch`/`vsfs check` and execute(Options()) must agree,
    or a log finished by one is redone by the other (the formats once differed: csv,mcap,rrd vs csv)."""
    import types

    from vsfs_cli.batch import check
    from vsfs_cli.batch import execute as run
    from vsfs_cli.batch import tasks as batch
    from vsfs_cli.config.options import Options

    seen = []

    def fake_execute(paths, out, settings, **kw):
        seen.append(settings)
        return batch.BatchResult(rows=[], outcomes=[], skipped=0)

    def fake_check(paths, rules, out, settings, **kw):
        seen.append(settings)
        return types.SimpleNamespace(verdicts=[], exit_code=0)

    monkeypatch.setattr(run, "execute", fake_execute)
    monkeypatch.setattr(check, "run_check", fake_check)
    (tmp_path / "r.toml").write_text("[rules]\n")
    assert runner.invoke(app, ["batch", str(tmp_path), "--out", str(tmp_path / "o")]).exit_code == 0
    args = ["check", str(tmp_path), "--rules", str(tmp_path / "r.toml"), "--out", str(tmp_path / "o")]
    assert runner.invoke(app, args).exit_code == 0
    assert seen == [Options(), Options()]
    assert batch.BATCH_FORMATS == ("csv",)  # as `vsfs batch --help` says: what formats=None means
