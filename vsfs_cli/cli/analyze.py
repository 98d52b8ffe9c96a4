"""`vsfs analyze LOG`: estimate the slip forces of one log and write them in the chosen formats."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Optional

import typer

from vsfs_cli.cli.common import (
    DebugOpt,
    JsonOpt,
    LogArg,
    NoProgressOpt,
    echo,
    echo_warning,
    handled,
)
from vsfs_cli.cli.options import analysis_options
from vsfs_cli.config.options import Options

if TYPE_CHECKING:
    from vsfs_cli.api import Result


@analysis_options()
def analyze(
    ctx: typer.Context,
    log: LogArg,
    out: Annotated[Path, typer.Option("--out", "-o", metavar="DIR", help="Output directory.")] = Path(
        "vsfs_out"
    ),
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
    *,
    options: Options,  # the analysis options' flags (cli/options.py)
    as_json: JsonOpt = False,
    no_progress: NoProgressOpt = False,
    debug: DebugOpt = False,
) -> None:
    """Estimate the slip force of each foot and write the results (by default CSV, MCAP and Rerun)."""
    with handled(ctx, debug):
        from vsfs_cli.api import analyze_log
        from vsfs_cli.cli.progress import PhaseProgress

        options = replace(options, out_dir=out, formats=tuple(formats) if formats else None,
                          compression=compression, include_input=mcap_include_input)  # fmt: skip
        with PhaseProgress(enabled=not no_progress) as progress:
            result = analyze_log(log, options, on_phase=progress, meter=progress.meter)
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
    fused = s["detector"] == "fused" and "kinematic" in s["evidence"]
    lines = [
        f"{result.log_path}: {s['duration_s']:.2f} s, {s['samples']} samples in {segments} segment"
        f"{'s' if segments != 1 else ''}; detector {s['detector']}, split {s['split']},"
        f" mass {result.robot.mass:g} kg,"
        f" CoM height {result.robot.com_height:g} m, bias ({bias['x']:.3g}, {bias['y']:.3g}) m/s²",
    ]
    if fused:  # where the kinematic evidence came from, and how far TF lagged the IMU
        lines.append(f"  kinematics {_kinematics_line(s)}")
    for leg, facts in s["legs"].items():
        n = facts["events"]
        if fused:
            peak = _largest_slip([e for e in s["events"] if e["leg"] == leg])
        else:
            peak = f"peak {facts['peak_slip_n']:.1f} N" if facts["peak_slip_n"] is not None else "no slip"
        lines.append(
            f"  {leg:<5} {n:>3} slip event{'s' if n != 1 else ' '}  {peak:<{22 if fused else 15}}"
            f"  in contact {facts['time_in_contact_s']:.2f} s, slipping {facts['slip_time_s']:.3f} s"
        )
    events = s["events"]
    if events:
        lines.append("events:" if len(events) <= MAX_EVENTS_SHOWN else f"events (first {MAX_EVENTS_SHOWN}):")
        lines.extend(_fused_events(events) if fused else _paper_events(events))
        if len(events) > MAX_EVENTS_SHOWN:
            lines.append(f"  ... {len(events) - MAX_EVENTS_SHOWN} more in the events table")
    lines.append("wrote:")
    lines.extend(f"  {p}" for p in result.outputs)
    if result.kept:
        lines.append("kept (from an earlier run with the same input and configuration):")
        lines.extend(f"  {p}" for p in result.kept)
    return "\n".join(lines)


def _kinematics_line(s: dict[str, Any]) -> str:
    """The kinematics' source and why (`vsfs info`'s line) and the TF lag estimated and whether undone."""
    source = (s.get("kinematics_source") or {}).get("description") or s.get("kinematics") or "from TF"
    lag = s.get("tf_lag")
    if lag is None:
        return f"{source}; TF lag not estimated (too short a walk, or the IMU and the feet's TF disagree)"
    done = "undone" if lag["applied"] else "not applied"
    return f"{source}; TF lag {lag['estimate_ms']:+.1f} ms (correlation {lag['correlation']:.2f}, {done})"


def _paper_events(events: list[dict[str, Any]]) -> list[str]:
    """The paper's events: what decided them is |F_slip|, so its peak."""
    return [
        f"  {'leg':<5}  {'start s':>8}  {'duration s':>10}  {'peak N':>7}",
        *(
            f"  {e['leg']:<5}  {e['start_s']:>8.3f}  {e['duration_s']:>10.3f}  {e['peak_slip_n']:>7.1f}"
            for e in events[:MAX_EVENTS_SHOWN]
        ),
    ]


def _fused_events(events: list[dict[str, Any]]) -> list[str]:
    """The fused detector's events: how far and how fast the contact point slid and where to, with the
    paper's |F_slip| beside (its peak, supporting evidence only)."""
    lines = [f"  {'leg':<5}  {'start s':>8}  {'duration s':>10}  {'distance mm':>11}  {'peak m/s':>8}"
             f"  {'direction':<14}  {'peak F_slip N':>13}"]  # fmt: skip
    for e in events[:MAX_EVENTS_SHOWN]:
        lines.append(
            f"  {e['leg']:<5}  {e['start_s']:>8.3f}  {e['duration_s']:>10.3f}"
            f"  {_num(e['distance_m'], 1e3, '.1f'):>11}  {_num(e['peak_speed_mps'], 1.0, '.2f'):>8}"
            f"  {_direction(e['direction_deg']):<14}  {e['peak_slip_n']:>13.1f}"
        )
    return lines


def _largest_slip(events: list[dict[str, Any]]) -> str:
    """A leg's line for the fused detector: its longest slip (mm) and the fastest (m/s)."""
    far = [e["distance_m"] for e in events if e["distance_m"] is not None]
    fast = [e["peak_speed_mps"] for e in events if e["peak_speed_mps"] is not None]
    if not far or not fast:
        return "no slip"
    return f"up to {max(far) * 1e3:.0f} mm, {max(fast):.2f} m/s"


def _num(value: float | None, scale: float, fmt: str) -> str:
    return "–" if value is None else f"{value * scale:{fmt}}"


COMPASS = ((0.0, "forward"), (90.0, "left"), (180.0, "back"), (-90.0, "right"), (-180.0, "back"))


def _direction(deg: float | None) -> str:
    """The slide's direction in the heading frame (0 forward, 90 left) as degrees and the nearest word."""
    if deg is None:
        return "–"
    word = min(COMPASS, key=lambda c: abs(deg - c[0]))[1]
    return f"{deg:+4.0f}° {word}"
