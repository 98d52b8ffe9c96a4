"""The fast command-line coercion (vsfs_cli/cli/compat_typer.py) against typer's own, and that a normal
`vsfs analyze` start no longer imports pydantic."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer import _coercion
from typer._click.exceptions import BadParameter

from vsfs_cli.cli import compat_typer as cli_startup
from vsfs_cli.cli.app import app

ROOT = Path(__file__).resolve().parents[2]
VALUES = ["1", "1.5", "-2", "+3", "1e3", "1E-3", ".5", "5.", "1e999", "-0", "0.0", "1_0", "inf", "nan",
          " 1", "1 ", "0x10", "012", "1e", "", "abc", "12345678901234567890", "csv", "/tmp/x", "a//b/",
          "-", "~/log.mcap", "./walk.mcap", "vsfs_out"]  # fmt: skip


def _params() -> list[tuple[str, typer.core._TyperParameter]]:
    group = typer.main.get_command(app)
    out = [(f"vsfs {p.name}", p) for p in group.params]
    for name, cmd in group.commands.items():
        out += [(f"{name} {p.name}", p) for p in cmd.params]
    return out


def _coerce(runtime: _coercion.RuntimeParam, value: object, param: typer.core._TyperParameter) -> object:
    try:
        return ("ok", runtime.coerce(value, param=param, ctx=None))
    except BadParameter as err:
        return ("error", str(err))


def test_every_plain_parameter_gets_the_fast_coercion() -> None:
    fast = {name for name, p in _params() if isinstance(p._runtime_param, cli_startup._FastRuntimeParam)}
    assert {"analyze log", "analyze out", "analyze mass", "analyze formats", "analyze compression"} <= fast
    assert len(fast) > 40  # every command's options


@pytest.mark.parametrize("value", VALUES)
def test_fast_coercion_gives_typers_results_and_errors(value: str) -> None:
    """Same value (and type) or the same BadParameter message as typer's pydantic coercion."""
    seen = 0
    for name, param in _params():
        fast = param._runtime_param
        if not isinstance(fast, cli_startup._FastRuntimeParam):
            continue
        typers = _coercion.build_runtime_param(param.type_descriptor)
        assert not isinstance(typers, cli_startup._FastRuntimeParam)
        multi = param.multiple or param.nargs == -1
        given: object = (value, value) if multi else value
        want, got = _coerce(typers, given, param), _coerce(fast, given, param)
        assert repr(got) == repr(want), name  # repr: nan == nan
        assert type(got[1]) is type(want[1]), name
        if want[0] == "ok" and multi:
            assert all(type(a) is type(b) for a, b in zip(got[1], want[1], strict=True)), name
        seen += 1
    assert seen > 40


def test_plain_spellings_are_taken_directly() -> None:
    """The spellings the fast path must not hand to typer (the whole point), and those it must."""
    assert cli_startup._plain(float, "1e-3") == 1e-3
    assert cli_startup._plain(int, "-12") == -12
    assert cli_startup._plain(Path, "a/b.mcap") == Path("a/b.mcap")
    assert cli_startup._plain(str, "x") == "x"
    for annotation, value in [(float, "1_0"), (float, " 1"), (int, "0.0"), (Path, "a//b"), (Path, ""),
                              (bool, "true"), (str, b"x")]:  # fmt: skip
        assert cli_startup._plain(annotation, value) is cli_startup._NO


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)


def test_analyze_starts_without_pydantic(tmp_path: Path) -> None:
    log = tmp_path / "walk.mcap"
    log.write_bytes(b"x")
    code = f"""
import sys
import vsfs_cli.api as A
def stop(log, options, **progress):
    print("pydantic" in sys.modules, options.mass, options.out_dir, options.formats)
    raise SystemExit(0)
A.analyze_log = stop
from vsfs_cli.cli.app import main
sys.argv = ["vsfs", "analyze", {str(log)!r}, "--out", "o", "-f", "csv", "--mass", "3.5", "--debug"]
main()
"""
    done = _run(code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "3.5", "o", "('csv',)"]


def test_bad_value_still_gets_typers_message() -> None:
    done = _run(
        "import sys; from vsfs_cli.cli.app import main; "
        "sys.argv = ['vsfs', 'simulate', 'x.mcap', '--com-height', 'heavy']; main()"
    )  # a float flag (the analysis options are text, read by the options table's rule)
    assert done.returncode == 2
    assert done.stderr.startswith("vsfs: error: --com-height 'heavy': ")  # one line, flag and value
    assert "valid number" in done.stderr  # pydantic's wording: typer's own coercion ran


def test_without_typer_internals_nothing_is_changed(monkeypatch) -> None:
    """If a typer release drops the internals used, FastGroup leaves typer's coercion alone."""
    from typer.testing import CliRunner

    monkeypatch.setattr(cli_startup, "_coercion", None)
    assert not any(isinstance(p._runtime_param, cli_startup._FastRuntimeParam) for _, p in _params())
    done = CliRunner().invoke(app, ["simulate", "x.mcap", "--com-height", "heavy"])
    assert done.exit_code == 2
    assert "valid number" in done.output


def test_contract_typer_internals_are_there() -> None:
    """compat_typer's contract: the typer internals it builds on exist (else it silently falls back)."""
    assert cli_startup._coercion is not None
    assert cli_startup._param_types is not None
    assert callable(cli_startup._coercion.build_runtime_param)
    assert callable(cli_startup._param_types.coerce_cli_path)
    assert hasattr(typer.core._TyperParameter, "_runtime_param") or any(
        hasattr(p, "_runtime_param") for _, p in _params()
    )
