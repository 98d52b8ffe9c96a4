"""`vsfs info LOG`: every channel of a log and the role it maps to (or why it does not)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from vsfs_cli.cli.common import DebugOpt, JsonOpt, LogArg, echo, handled
from vsfs_cli.cli.options import analysis_options
from vsfs_cli.config.options import Options

if TYPE_CHECKING:
    from vsfs_cli.model.signals import TopicInfo


@analysis_options(only=("config", "imu", "left", "right", "zmp", "urdf"))
def info(
    ctx: typer.Context,
    log: LogArg,
    *,
    options: Options,  # --config and the channel flags (cli/options.py)
    as_json: JsonOpt = False,
    debug: DebugOpt = False,
) -> None:
    """List every channel of a log: type, count, rate, span, and the role it maps to (or why not)."""
    with handled(ctx, debug):
        from vsfs_cli.engine.inspect import inspect_log

        found = inspect_log(log, options)
        topics = list(found.topics)
        if as_json:
            import json

            from vsfs_cli.model.signals import kinematics_facts

            doc = {"log": str(log), "format": found.format, "kinematics": kinematics_facts(found.kinematics),
                   "channels": [_topic_dict(t) for t in topics]}  # fmt: skip
            echo(json.dumps(doc, indent=2))
        else:
            echo(_header(log, found.format, topics, found.kinematics))
            echo(_topics_table(topics))
        if found.salvage is not None:
            # stdout keeps its shape (the table, or the JSON document): the salvage note goes beside it
            note = f"{log}: {found.salvage.describe()}"
            if as_json:
                typer.echo(note, err=True)
            else:
                echo(note)
        if found.problems:
            # the mapping is checked exactly as `vsfs analyze` checks it (readers.read_log), same exit code
            from vsfs_cli.errors import InputError

            raise InputError("; ".join(found.problems))


def _header(log: Path, fmt: str, topics: list[TopicInfo], kinematics: str = "") -> str:
    """The opening lines, as `mcap info` and `ros2 bag info` give them."""
    from datetime import UTC, datetime

    from vsfs_cli.readers.facts import container_facts

    compression, metadata = container_facts(log)
    files = [p for p in log.rglob("*") if p.is_file()] if log.is_dir() else [log]
    size = sum(p.stat().st_size for p in files)
    timed = [t for t in topics if t.count]
    lines = [
        f"file:         {log}",
        f"size:         {_size(size)}",
        f"format:       {fmt}" + (f", compression {compression}" if compression else ""),
    ]
    if timed:
        start, end = min(t.start_ns for t in timed), max(t.end_ns for t in timed)

        def date(ns: int) -> str:
            when = datetime.fromtimestamp(ns / 1e9, tz=UTC)
            return f"{when:%Y-%m-%d %H:%M:%S}.{when.microsecond // 1000:03d} UTC ({ns} ns)"

        lines += [
            f"start:        {date(start)}",
            f"end:          {date(end)}",
            f"duration:     {(end - start) / 1e9:.3f} s",
        ]
    lines.append(f"messages:     {sum(t.count for t in topics)}")
    robot = [f"{key} {metadata[key]}" for key in ("mass", "com_height") if key in metadata]
    lines.append(f"metadata:     {', '.join(robot) if robot else 'no robot parameters'}")
    if kinematics:  # the fused detector's base -> foot kinematics: which source, and why
        lines.append(f"kinematics:   {kinematics}")
    return "\n".join(lines) + "\n"


def _size(n: int) -> str:
    return f"{n / 1e6:.2f} MB" if n >= 1e6 else f"{n / 1e3:.1f} kB"


def _topic_dict(t: TopicInfo) -> dict[str, Any]:
    return {
        "topic": t.topic,
        "msgtype": t.msgtype,
        "count": t.count,
        "rate_hz": round(t.rate_hz, 3),
        "start_ns": t.start_ns,
        "end_ns": t.end_ns,
        "span_s": (t.end_ns - t.start_ns) / 1e9,
        "role": t.role,
        "reason": t.reason,
    }


def _topics_table(topics: list[TopicInfo]) -> str:
    if not topics:
        return "no channels"
    header = ("CHANNEL", "TYPE", "COUNT", "RATE Hz", "SPAN s", "ROLE", "WHY")
    rows = [
        (
            t.topic,
            t.msgtype,
            str(t.count),
            f"{t.rate_hz:.1f}",
            f"{(t.end_ns - t.start_ns) / 1e9:.2f}",
            t.role or "-",
            t.reason,
        )
        for t in topics
    ]
    widths = [max(len(r[i]) for r in (header, *rows)) for i in range(len(header))]
    right_aligned = {2, 3, 4}

    def fmt(row: tuple[str, ...]) -> str:
        cells = [
            c.rjust(w) if i in right_aligned else c.ljust(w)
            for i, (c, w) in enumerate(zip(row, widths, strict=True))
        ]
        return "  ".join(cells).rstrip()

    return "\n".join(fmt(r) for r in (header, *rows))
