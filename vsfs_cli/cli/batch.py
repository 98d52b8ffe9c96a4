"""`vsfs batch DIRS`: analyse every log under some directories in parallel, with one summary table."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from vsfs_cli.cli.common import (
    BatchOutOpt,
    DebugOpt,
    GlobOpt,
    JobsOpt,
    NoProgressOpt,
    PathsArg,
    SchedulerOpt,
    echo,
    echo_error,
    handled,
)
from vsfs_cli.cli.options import analysis_options
from vsfs_cli.config.options import Options


@analysis_options()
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
    formats: Annotated[
        Optional[list[str]],  # noqa: UP045
        typer.Option("--format", "-f", metavar="FMT[,FMT]", help="Output formats per log (default: csv)."),
    ] = None,
    *,
    options: Options,  # the analysis options' flags (cli/options.py), the same as `vsfs analyze`'s
    no_progress: NoProgressOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Analyse every log under DIRS in parallel; write per-log outputs and batch_summary.csv/json.

    Logs: .mcap, .bag, .csv, bare .db3 and ROS 2 bag directories. Parameters come from the nearest
    vsfs.toml up the tree from each log, then from the flags. Logs whose outputs are up to date (same
    content, same configuration) are skipped unless --force. Exit 1 if any log failed.
    """
    with handled(ctx, debug):
        from dataclasses import replace

        from vsfs_cli.batch.execute import execute
        from vsfs_cli.batch.tasks import SUMMARY_CSV, plural
        from vsfs_cli.writers import parse_formats

        if formats:
            options = replace(options, formats=parse_formats(formats))
        result = execute(
            dirs, out, options, glob=glob, force=force, jobs=jobs, scheduler=scheduler,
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
