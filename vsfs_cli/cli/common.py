"""What the commands share: the options that mean the same in several commands, and the turning of
errors into one line on stderr and an exit code (the CLI is the only place that does)."""

from __future__ import annotations

import contextlib
import sys
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from vsfs_cli.errors import ConfigError, VsfsError

# --- options of analyze, info, simulate and view ----------------------------------------------------

LogArg = Annotated[Path, typer.Argument(help="Log: .mcap, ROS 1 .bag, ROS 2 bag directory or .csv.")]
ConfigOpt = Annotated[
    Optional[Path],  # noqa: UP045 - typer reads the annotation at runtime
    typer.Option("--config", help="vsfs.toml to use (default: next to the log, else in the working dir)."),
]
DebugOpt = Annotated[bool, typer.Option("--debug", help="Show the traceback of an error.")]
MassOpt = Annotated[Optional[float], typer.Option("--mass", metavar="KG", help="Robot mass.")]  # noqa: UP045
ComHeightOpt = Annotated[
    Optional[float],  # noqa: UP045
    typer.Option("--com-height", metavar="M", help="CoM height z_c of the inverted pendulum."),
]
ThresholdOpt = Annotated[
    Optional[float],  # noqa: UP045
    typer.Option("--slip-threshold", metavar="N", help="|F_slip| that starts a slip event."),
]
MinSlipOpt = Annotated[
    Optional[float],  # noqa: UP045
    typer.Option("--min-slip-duration", metavar="S", help="Shortest slip event kept."),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of text.")]
ImuOpt = Annotated[Optional[str], typer.Option("--imu", metavar="TOPIC", help="IMU channel.")]  # noqa: UP045
LeftOpt = Annotated[Optional[str], typer.Option("--left", metavar="TOPIC", help="Left foot wrench.")]  # noqa: UP045
RightOpt = Annotated[Optional[str], typer.Option("--right", metavar="TOPIC", help="Right foot wrench.")]  # noqa: UP045
ZmpOpt = Annotated[Optional[str], typer.Option("--zmp", metavar="TOPIC", help="Measured ZMP channel.")]  # noqa: UP045
TimeSourceOpt = Annotated[
    Optional[str],  # noqa: UP045
    typer.Option("--time-source", metavar="header|log", help="Message header stamps or log receive times."),
]

# --- options of batch and check ---------------------------------------------------------------------

PathsArg = Annotated[
    list[Path], typer.Argument(help="Directories searched recursively for logs (or log files).")
]
BatchOutOpt = Annotated[
    Path,
    typer.Option("--out", "-o", help="Output root: the input tree mirrored, and batch_summary.csv/json."),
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
NoProgressOpt = Annotated[bool, typer.Option("--no-progress", help="No progress bar on stderr.")]


def batch_settings(
    config: Path | None,
    mass: float | None,
    com_height: float | None,
    slip_threshold: float | None,
    min_slip_duration: float | None,
    formats: list[str] | None = None,
) -> Any:
    from vsfs_cli.batch.settings import BATCH_FORMATS, BatchSettings
    from vsfs_cli.writers import parse_formats

    if config is not None and not config.is_file():
        raise ConfigError(f"config file {config} not found; check the --config path")
    for flag, value in (
        ("--mass", mass),
        ("--com-height", com_height),
        ("--slip-threshold", slip_threshold),
        ("--min-slip-duration", min_slip_duration),
    ):
        if value is not None and not value > 0:
            raise ConfigError(f"{flag} {value}: must be greater than 0")
    return BatchSettings(
        mass=mass,
        com_height=com_height,
        slip_threshold=slip_threshold,
        min_slip_duration=min_slip_duration,
        config=config,
        formats=parse_formats(formats) if formats else BATCH_FORMATS,
    )


# --- error handling ---------------------------------------------------------------------------------


def echo_error(message: str) -> None:
    line = " ".join(message.split()) or "failed"
    typer.echo(f"vsfs: error: {line}", err=True)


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
