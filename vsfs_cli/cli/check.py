"""`vsfs check PATHS --rules RULES.toml`: apply slip rules to logs, for CI (exit 1 if one breaks)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from vsfs_cli.cli.common import (
    DebugOpt,
    GlobOpt,
    JobsOpt,
    NoProgressOpt,
    PathsArg,
    SchedulerOpt,
    echo,
    handled,
)
from vsfs_cli.cli.options import analysis_options
from vsfs_cli.config.options import Options
from vsfs_cli.errors import ConfigError


@analysis_options()
def check(
    ctx: typer.Context,
    paths: PathsArg,
    rules: Annotated[
        Path,
        typer.Option("--rules", metavar="RULES.toml", help="The rules file to apply (its [rules] table)."),
    ],
    junit: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--junit", metavar="FILE", help="Write JUnit XML: one testcase per log."),
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="DIR", help="Where results are (re)used and written.")
    ] = Path("vsfs_out"),
    report_style: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(
            "--report",
            metavar="text|github",
            help="How verdicts are printed: text, or github workflow ::error annotations (default: text).",
        ),
    ] = None,
    # the old name of --report, kept working; hidden, since analyze's --format means output files
    old_format: Annotated[Optional[str], typer.Option("--format", hidden=True)] = None,  # noqa: UP045
    glob: GlobOpt = None,
    jobs: JobsOpt = None,
    scheduler: SchedulerOpt = None,
    *,
    options: Options,  # the analysis options' flags (cli/options.py), the same as `vsfs analyze`'s
    no_progress: NoProgressOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Apply slip rules to logs, for CI: exit 1 if any log breaks a rule or cannot be analysed.

    Reuses up-to-date results in --out, analysing the rest."""
    with handled(ctx, debug):
        from vsfs_cli.batch.check import format_github, format_text, run_check
        from vsfs_cli.batch.junit import write_junit

        output_format = report_style or old_format or "text"
        if output_format not in ("text", "github"):
            flag = "--report" if report_style else "--format"
            raise ConfigError(f"{flag} {output_format!r}: choose text or github")
        report = run_check(
            paths, rules, out, options, glob=glob, jobs=jobs, scheduler=scheduler,
            show_progress=not no_progress,
        )  # fmt: skip
        if junit is not None:
            write_junit(junit, report.verdicts)
        lines = format_github(report.verdicts) if output_format == "github" else format_text(report.verdicts)
        for line in lines:
            echo(line)
        if report.exit_code:
            raise typer.Exit(report.exit_code)
