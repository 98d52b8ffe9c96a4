"""`vsfs view LOG|RRD`: open the analysis of a log in the Rerun viewer (the viewer itself: viewer.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from vsfs_cli.cli.common import DebugOpt, echo, echo_warning, handled
from vsfs_cli.cli.options import analysis_options
from vsfs_cli.config.options import Options


@analysis_options(
    only=(
        "config",
        "mass",
        "com_height",
        "detector",
        "imu",
        "left",
        "right",
        "zmp",
        "time_source",
        "start",
        "end",
        "urdf",
    )
)
def view(
    ctx: typer.Context,
    target: Annotated[
        Path,
        typer.Argument(
            metavar="LOG|RRD",
            help="A log (analysed first unless its .rrd is of this log and configuration) or a .rrd.",
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", metavar="DIR", help="Output directory.")] = Path(
        "vsfs_out"
    ),
    *,
    options: Options,  # --config, the robot and the window (cli/options.py)
    web: Annotated[
        bool,
        typer.Option(
            "--web", help="Serve the web viewer on 127.0.0.1 and print its address (and open a browser)."
        ),
    ] = False,
    web_port: Annotated[
        Optional[int],  # noqa: UP045
        typer.Option("--web-port", metavar="PORT", help="Port of the web viewer (default: a free one)."),
    ] = None,
    no_open: Annotated[
        bool,
        typer.Option(
            "--no-open", help="Open no window: only write the .rrd (with --web: serve, no browser)."
        ),
    ] = False,
    debug: DebugOpt = False,
) -> None:
    """Open the analysis of a log in the Rerun viewer (servers bind 127.0.0.1 only)."""
    with handled(ctx, debug):
        from dataclasses import replace

        from vsfs_cli.api import analyze_log
        from vsfs_cli.cli import viewer
        from vsfs_cli.engine.record import fresh_outputs, outputs_at_stake, view_dir

        viewer.require_display(web, open_viewer=not no_open)
        if web:
            viewer.require_free_port(web_port)
        options = replace(options, out_dir=out, formats=("rrd",))

        def fresh_rrd(log: Path) -> Path | None:
            here = replace(options, out_dir=view_dir(log, options))
            for found in (fresh_outputs(log, options), fresh_outputs(log, here)):
                rrd = next((p for p in found or () if p.suffix == ".rrd"), None)
                if rrd is not None:
                    return rrd
            return None

        def run_analysis(log: Path) -> Path:
            # Viewing never deletes results: beside another run's outputs, view analyses elsewhere.
            at_stake = outputs_at_stake(log, options)
            run = replace(options, out_dir=view_dir(log, options)) if at_stake else options
            if at_stake:
                more = f" and {len(at_stake) - 1} more" if len(at_stake) > 1 else ""
                typer.echo(
                    f"vsfs: {out} holds outputs of another run of {log.name} ({at_stake[0].name}{more}),"
                    f" left as they are; this view analyses into {run.out_dir}",
                    err=True,
                )
            result = analyze_log(log, run)
            for warning in result.warnings:
                echo_warning(warning)
            return next(p for p in result.outputs if p.suffix == ".rrd")

        p = viewer.plan(
            target, out, run_analysis, fresh=fresh_rrd, web=web, open_viewer=not no_open, web_port=web_port
        )
        echo(f"{'reusing' if p.reused else 'wrote'} {p.rrd}")
        if p.url:
            echo(f"web viewer: {p.url}  (Ctrl-C to stop)")
        raise typer.Exit(viewer.run(p))
