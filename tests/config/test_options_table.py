"""One options object from one table (issue 22): every analysis option is a field of `Options`, a
keyword of `vsfs_cli.analyze` and the same flag in `vsfs analyze`, `vsfs batch` and `vsfs check`."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import pytest
import typer

import vsfs_cli
from vsfs_cli.cli.app import app
from vsfs_cli.config.options import OPTIONS, Options
from vsfs_cli.errors import ConfigError


def _params(command: str) -> dict[str, object]:
    click_app = typer.main.get_command(app)
    cmd = click_app.commands[command]  # type: ignore[attr-defined]
    return {p.name: p for p in cmd.params}


def test_every_row_is_a_field_of_options_and_a_keyword_of_analyze() -> None:
    fields = {f.name for f in dataclasses.fields(Options)}
    keywords = set(inspect.signature(vsfs_cli.analyze).parameters)
    frame_keywords = set(inspect.signature(vsfs_cli.analyze_frame).parameters)
    for option in OPTIONS:
        assert option.name in fields, option.name
        assert option.name in keywords, option.name
        assert option.name in frame_keywords, option.name


@pytest.mark.parametrize("command", ["analyze", "batch", "check"])
def test_the_analysing_commands_have_every_flag_of_the_table(command: str) -> None:
    params = _params(command)
    for option in (o for o in OPTIONS if o.flag):
        param = params[option.name]
        assert param.opts == [option.flag_name], (command, option.name)  # type: ignore[attr-defined]
        assert param.help == option.help, (command, option.name)  # type: ignore[attr-defined]
        assert param.metavar == option.metavar, (command, option.name)  # type: ignore[attr-defined]
        assert param.default is None, (command, option.name)  # type: ignore[attr-defined]


def test_batch_and_check_take_what_they_lacked(tmp_path: Path) -> None:
    """--detector, --split and --time-source reach every log's analysis, checked as analyze checks them."""
    from typer.testing import CliRunner

    runner = CliRunner()
    (tmp_path / "logs").mkdir()
    (tmp_path / "rules.toml").write_text("[rules]\n")
    for args in (["batch", str(tmp_path / "logs")], ["check", str(tmp_path / "logs"), "--rules",
                                                      str(tmp_path / "rules.toml")]):  # fmt: skip
        got = runner.invoke(app, [*args, "--out", str(tmp_path / "o"), "--split", "beta"])
        assert got.exit_code == 2
        assert "--split 'beta': choose one of alpha, fz" in got.output
        got = runner.invoke(app, [*args, "--out", str(tmp_path / "o"), "--detector", "paper",
                                  "--time-source", "log", "--split", "alpha"])  # fmt: skip
        assert got.exit_code == 2  # no logs there: the options were accepted, the folder is empty
        assert "no logs under" in got.output


def test_options_are_validated_once_when_made() -> None:
    with pytest.raises(ConfigError, match=r"--mass '114kg': must be a number"):
        Options(mass="114kg")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"--detector 'fast': choose one of auto, paper, fused"):
        Options(detector="fast")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"--end 'soon'"):
        Options(end="soon")
    assert Options(mass="114").mass == 114.0  # type: ignore[arg-type]  # a flag's text, as a number
    assert Options(start="1.5").start == 1.5
    with pytest.raises(dataclasses.FrozenInstanceError):
        Options().mass = 3.0  # type: ignore[misc]
