"""`vsfs analyze LOG`: estimate the slip forces of one log and write them in the chosen formats."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Optional

import typer

from vsfs_cli.cli.common import (
    ComHeightOpt,
    ConfigOpt,
    DebugOpt,
    EndOpt,
    ImuOpt,
    JsonOpt,
    LeftOpt,
    LogArg,
    MassOpt,
    MinSlipOpt,
    NoProgressOpt,
    RightOpt,
    StartOpt,
    ThresholdOpt,
    TimeSourceOpt,
    ZmpOpt,
    echo,
    echo_warning,
    handled,
    robot_flags,
)

if TYPE_CHECKING:
    from vsfs_cli.api import Result


def analyze(
    ctx: typer.Context,
    log: LogArg,
    out: Annotated[Path, typer.Option("--out", "-o", metavar="DIR", help="Output directory.")] = Path(
        "vsfs_out"
    ),
    config: ConfigOpt = None,
    mass: MassOpt = None,
    com_height: ComHeightOpt = None,
    formats: Annotated[
        Optional[list[str]],  # noqa: UP045
        typer.Option(
            "--format",
            "-f",
            metavar="FMT[,FMT]",
            help="Output formats, any of csv,mcap,rrd,png,parquet,foxglove,plotjuggler"
            " (default: csv,mcap,rrd; foxglove and plotjuggler need mcap).",
        ),
    ] = None,
    compression: Annotated[
        str,
        typer.Option(
            "--compression", metavar="zstd|lz4|none", help="MCAP chunk compression.", show_default=True
        ),
    ] = "zstd",
    mcap_include_input: Annotated[
        bool,
        typer.Option(
            "--mcap-include-input", help="Copy the input's channels into the .slip.mcap with the estimates."
        ),
    ] = False,
    slip_threshold: ThresholdOpt = None,
    min_slip_duration: MinSlipOpt = None,
    split: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--split", metavar="alpha|fz", help="How m·c̈ is shared between the legs (default: fz)."),
    ] = None,
    detector: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option(
            "--detector",
            metavar="paper|fused",
            help="paper: the VSFS slip force alone; fused: with the feet's kinematics (/tf) and friction."
            " Default: fused when the log has base -> foot TF, else paper.",
        ),
    ] = None,
    imu: ImuOpt = None,
    left: LeftOpt = None,
    right: RightOpt = None,
    zmp: ZmpOpt = None,
    time_source: TimeSourceOpt = None,
    start: StartOpt = None,
    end: EndOpt = None,
    as_json: JsonOpt = False,
    no_progress: NoProgressOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Estimate the slip force of each foot and write the results (by default CSV, MCAP and Rerun)."""
    with handled(ctx, debug):
        from vsfs_cli.api import AnalyzeOptions, analyze_log
        from vsfs_cli.cli.progress import StageProgress
        from vsfs_cli.config.loading import Overrides
        from vsfs_cli.writers import DEFAULT_FORMATS

        mass_kg, com_height_m = robot_flags(mass, com_height)
        options = AnalyzeOptions(
            out_dir=out,
            formats=tuple(formats) if formats else DEFAULT_FORMATS,
            config_path=config,
            compression=compression,
            mcap_include_input=mcap_include_input,
            overrides=Overrides(
                mass=mass_kg,
                com_height=com_height_m,
                slip_threshold=slip_threshold,
                min_slip_duration=min_slip_duration,
                split=split,
                detector=detector,
                imu=imu,
                left=left,
                right=right,
                zmp=zmp,
                time_source=time_source,
                start=start,
                end=end,
            ),
        )
        with StageProgress(enabled=not no_progress) as progress:
            result = analyze_log(log, replace(options, progress=progress, read_meter=progress.meter))
        for warning in result.warnings:
            echo_warning(warning)
        if as_json:
            from vsfs_cli.writers.summary import dumps

            echo(dumps(result.summary))
        else:
            echo(_analysis_text(result))


MAX_EVENTS_SHOWN = 20  # more go to the events table only, not the terminal


def _analysis_text(result: Result) -> str:
    s = result.summary
    segments = len(s["segments"])
    bias = s["bias"]
    lines = [
        f"{result.log_path}: {s['duration_s']:.2f} s, {s['samples']} samples in {segments} segment"
        f"{'s' if segments != 1 else ''}; detector {s['detector']}, split {s['split']},"
        f" mass {result.robot.mass:g} kg,"
        f" CoM height {result.robot.com_height:g} m, bias ({bias['x']:.3g}, {bias['y']:.3g}) m/s²",
    ]
    for leg, facts in s["legs"].items():
        n = facts["events"]
        peak = f"peak {facts['peak_slip_n']:.1f} N" if facts["peak_slip_n"] is not None else "no slip"
        lines.append(
            f"  {leg:<5} {n:>3} slip event{'s' if n != 1 else ' '}  {peak:<15}"
            f"  in contact {facts['time_in_contact_s']:.2f} s, slipping {facts['slip_time_s']:.3f} s"
        )
    events = s["events"]
    if events:
        lines.append("events:" if len(events) <= MAX_EVENTS_SHOWN else f"events (first {MAX_EVENTS_SHOWN}):")
        lines.append(f"  {'leg':<5}  {'start s':>8}  {'duration s':>10}  {'peak N':>7}")
        lines.extend(
            f"  {e['leg']:<5}  {e['start_s']:>8.3f}  {e['duration_s']:>10.3f}  {e['peak_slip_n']:>7.1f}"
            for e in events[:MAX_EVENTS_SHOWN]
        )
        if len(events) > MAX_EVENTS_SHOWN:
            lines.append(f"  ... {len(events) - MAX_EVENTS_SHOWN} more in the events table")
    lines.append("wrote:")
    lines.extend(f"  {p}" for p in result.outputs)
    if result.kept:
        lines.append("kept (from an earlier run with the same input and configuration):")
        lines.extend(f"  {p}" for p in result.kept)
    return "\n".join(lines)
