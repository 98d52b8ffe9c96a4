"""What the commands share: the options that mean the same in several commands, and the turning of
errors into one line on stderr and an exit code (the CLI is the only place that does)."""

from __future__ import annotations

import contextlib
import os
import sys
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from vsfs_cli.errors import VsfsError

# --- arguments and options of analyze, info, simulate and view -------------------------------------

LogArg = Annotated[
    Path, typer.Argument(metavar="LOG", help="Log: .mcap, ROS 1 .bag, ROS 2 bag directory or .csv.")
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show the traceback of an error.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of text.")]
# (the analysis options, --config, --mass, ...: one table, config/options.py; flags: cli/options.py)

# --- options of batch and check ---------------------------------------------------------------------

PathsArg = Annotated[
    list[Path],
    typer.Argument(metavar="DIR...", help="Directories searched recursively for logs (or log files)."),
]
BatchOutOpt = Annotated[
    Path,
    typer.Option(
        "--out", "-o", metavar="DIR", help="Output root: the input tree mirrored, and batch_summary.csv/json."
    ),
]
GlobOpt = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option("--glob", metavar="PATTERN", help="Only logs whose path (under DIR) or name matches."),
]
JobsOpt = Annotated[
    Optional[int],  # noqa: UP045
    typer.Option("--jobs", "-j", metavar="N", help="Worker processes (default: all cores)."),
]
SchedulerOpt = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help='Run on a Dask cluster (pip install "vsfs-cli[dask]"); workers must see the same paths.',
    ),
]
NoProgressOpt = Annotated[
    bool, typer.Option("--no-progress", help="No progress bar on stderr (shown only on a terminal).")
]


# --- error handling ---------------------------------------------------------------------------------


def echo(text: str) -> None:
    """A line (or lines) of a command's output on stdout. A reader that has gone (`vsfs info LOG | head`)
    is normal use, not an error: the rest of the output is dropped and the command ends as it would
    have, with its own exit code (a failed `vsfs check` still exits 1), and no traceback."""
    try:
        typer.echo(text)
    except BrokenPipeError:
        # Python still holds the unwritten bytes; pointed at /dev/null, every later write and the
        # flush at exit succeed silently
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def echo_error(message: str) -> None:
    line = " ".join(message.split()) or "failed"
    typer.echo(f"vsfs: error: {line}", err=True)


def usage_error_line(err: Any, args: list[str]) -> str:
    """A click usage error as the one documented line: the flag, the value given, what is wrong,
    and where the help is (click prints a usage block and typer a box instead)."""
    ctx = getattr(err, "ctx", None)
    where = f"; see `{ctx.command_path} --help`" if ctx is not None else "; see `vsfs --help`"
    param = getattr(err, "param", None)
    message = " ".join(str(err.format_message()).split()).rstrip(".")
    if param is not None and getattr(param, "opts", None) and message.startswith("Invalid value"):
        flag = max(param.opts, key=len)
        given = _given(args, param.opts)
        reason = message.split(":", 1)[1].strip() if ":" in message else message
        value = f" {given!r}" if given is not None else ""
        return f"{flag}{value}: {reason}{where}"
    return f"{message}{where}"


def _given(args: list[str], opts: list[str]) -> str | None:
    """The value the command line gave an option (`--mass 114kg` or `--mass=114kg`), the last one."""
    found = None
    for i, arg in enumerate(args):
        name, eq, value = arg.partition("=")
        if name in opts:
            found = value if eq else (args[i + 1] if i + 1 < len(args) else None)
    return found


def echo_warning(message: str) -> None:
    typer.echo(f"vsfs: warning: {' '.join(message.split())}", err=True)


@contextlib.contextmanager
def handled(ctx: typer.Context, debug: bool, unexpected_code: int = 3) -> Iterator[None]:
    """VsfsError -> its exit code with one line on stderr; anything else -> one line and exit 3."""
    debug = debug or bool((ctx.obj or {}).get("debug"))
    try:
        yield
    except (typer.Exit, typer.Abort, BrokenPipeError):
        raise
    except VsfsError as err:
        if debug:
            traceback.print_exc(file=sys.stderr)
        echo_error(str(err))
        raise typer.Exit(err.exit_code) from None
    except KeyboardInterrupt:
        echo_error("interrupted")
        raise typer.Exit(130) from None
    except Exception as err:
        if debug:
            traceback.print_exc(file=sys.stderr)
            echo_error(f"unexpected {type(err).__name__}: {err}")
        else:
            echo_error(f"unexpected {type(err).__name__}: {err} (rerun with --debug for the traceback)")
        raise typer.Exit(unexpected_code) from None
