"""`vsfs batch DIRS`: analyse every log under some directories in parallel, with one summary table."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from vsfs_cli.cli.common import (
    BatchOutOpt,
    ComHeightOpt,
    DebugOpt,
    EndOpt,
    GlobOpt,
    JobsOpt,
    MassOpt,
    MinSlipOpt,
    NoProgressOpt,
    PathsArg,
    SchedulerOpt,
    StartOpt,
    ThresholdOpt,
    batch_settings,
    echo,
    echo_error,
    handled,
)


def batch(
    ctx: typer.Context,
    dirs: PathsArg,
    out: BatchOutOpt = Path("vsfs_out"),
    glob: GlobOpt = None,
    jobs: JobsOpt = None,
    force: Annotated[
        bool, typer.Option("--force", help="Analyse even the logs that are up to date.")
    ] = False,
    scheduler: SchedulerOpt = None,
    config: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option(
            "--config", metavar="FILE", help="One vsfs.toml for every log (default: the nearest up the tree)."
        ),
    ] = None,
    mass: MassOpt = None,
    com_height: ComHeightOpt = None,
    slip_threshold: ThresholdOpt = None,
    min_slip_duration: MinSlipOpt = None,
    start: StartOpt = None,
    end: EndOpt = None,
    formats: Annotated[
        Optional[list[str]],  # noqa: UP045
        typer.Option("--format", "-f", metavar="FMT[,FMT]", help="Output formats per log (default: csv)."),
    ] = None,
    no_progress: NoProgressOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Analyse every log under DIRS in parallel; write per-log outputs and batch_summary.csv/json.

    Logs: .mcap, .bag, .csv, bare .db3 and ROS 2 bag directories. Parameters come from the nearest
    vsfs.toml up the tree from each log, then from the flags. Logs whose outputs are up to date (same
    content, same configuration) are skipped unless --force. Exit 1 if any log failed.
    """
    with handled(ctx, debug):
        from vsfs_cli.batch.run import execute
        from vsfs_cli.batch.tasks import SUMMARY_CSV, plural

        settings = batch_settings(
            config, mass, com_height, slip_threshold, min_slip_duration, formats, start=start, end=end
        )
        result = execute(
            dirs, out, settings, glob=glob, force=force, jobs=jobs, scheduler=scheduler,
            show_progress=not no_progress,
        )  # fmt: skip
        for row in result.rows:
            if row["status"] != "ok":
                error = row["error"]
                echo_error(error if error.startswith(row["log"]) else f"{row['log']}: {error}")
        ok = len(result.rows) - result.failed
        echo(
            f"{plural(len(result.rows), 'log')}: {ok} ok ({result.skipped} up to date),"
            f" {result.failed} failed;"
            f" table: {out / SUMMARY_CSV}"
        )
        if result.exit_code:
            raise typer.Exit(result.exit_code)
