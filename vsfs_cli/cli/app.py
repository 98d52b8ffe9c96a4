"""The `vsfs` command line: the typer app, its global options and the registration of the commands,
one module each (cli/analyze.py, info.py, simulate.py, view.py, batch.py, check.py). Errors become
exit codes only in the CLI (cli/common.py): 0 ok, 1 check failed, 2 usage or configuration, 3 input
that cannot be analysed.

Heavy modules (numpy, pandas, readers, writers) are imported inside the commands, so `vsfs --help`
stays fast.
"""

from __future__ import annotations

from typing import Annotated

import typer

from vsfs_cli.cli import analyze, batch, check, info, simulate, view
from vsfs_cli.cli.common import DebugOpt
from vsfs_cli.cli.compat_typer import FastGroup
from vsfs_cli.version import __version__

app = typer.Typer(
    name="vsfs",
    cls=FastGroup,  # values coerced without importing pydantic: ~0.1 s off every start
    help="Virtual Slip Force Sensor: find foot slip in walking-biped logs (MCAP, ROS 1/2 bags, CSV).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: no word taken for markup, no boxes around errors
    context_settings={"help_option_names": ["-h", "--help"]},
    epilog="Exit codes: 0 ok, 1 a check failed, 2 usage or configuration error, 3 input that cannot be"
    " analysed. Add --debug (before or after the command) to see the traceback of an error.",
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"vsfs {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    ctx: typer.Context,
    debug: DebugOpt = False,
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    ctx.obj = {"debug": debug}


# The order here is the order of `vsfs --help`.
for _command in (analyze.analyze, info.info, simulate.simulate, view.view, batch.batch, check.check):
    app.command()(_command)


def main() -> None:
    app(prog_name="vsfs")
