"""What every writer shares: the job a format writer gets (`OutputJob`), the context the file-level
`write_file` functions of the mcap, rrd, png and parquet writers take (`OutputContext`, built from the job),
and atomic replacement of a file (writers/atomic.py)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vsfs_cli.model.params import DetectParams, RobotParams
from vsfs_cli.model.signals import Analysis, RawLog, Signals
from vsfs_cli.writers.atomic import atomic_path


@dataclass(frozen=True)
class OutputJob:
    """What a format writer gets: the results, where to put them and the name to give them."""

    analysis: Analysis
    out_dir: Path
    stem: str
    log_path: Path
    signals: Signals | None = None  # the gridded inputs, for writers that want them
    raw: RawLog | None = None  # the decoded input channels (mcap --mcap-include-input of non-MCAP logs)
    robot: RobotParams | None = None
    detect: DetectParams | None = None  # threshold lines in plots
    timeline: str = "stamp"  # the input's time base as users know it; never "log_time"
    compression: str = "zstd"  # MCAP chunks: zstd | lz4 | none
    include_input: bool = False  # MCAP: copy the input's channels too


@dataclass(frozen=True)
class OutputContext:
    """Facts beyond the Analysis that some outputs show. Every field is optional.

    timeline:    name of the input's time base as users know it (`header_time`, `log_stamp`, `stamp`);
                 never `log_time`, which Rerun and MCAP readers reserve.
    signals:     the gridded inputs, for vertical forces (PNG, Rerun, MCAP measured z).
    raw:         the decoded input channels, for `--mcap-include-input` of non-MCAP logs.
    input_path:  the log itself; an MCAP input is copied record for record.
    """

    timeline: str = "stamp"
    signals: Signals | None = None
    raw: RawLog | None = None
    robot: RobotParams | None = None
    detect: DetectParams | None = None
    input_path: Path | None = None
    compression: str = "zstd"  # MCAP chunks: zstd | lz4 | none
    include_input: bool = False  # MCAP: copy the input's channels too
    title: str = ""  # shown in reports; defaults to the file's stem

    def threshold(self) -> float:
        return (self.detect or DetectParams()).slip_threshold


def timeline_name(time_source: str) -> str:
    """The timeline / time-base name for `--time-source header|log` (never Rerun's own `log_time`)."""
    return {"header": "header_time", "log": "log_stamp"}.get(time_source, "stamp")


def context(job: OutputJob) -> OutputContext:
    """The registry's OutputJob as the context these writers take."""
    return OutputContext(
        timeline=job.timeline,
        signals=job.signals,
        raw=job.raw,
        robot=job.robot,
        detect=job.detect,
        input_path=Path(job.log_path),
        compression=job.compression,
        include_input=job.include_input,
        title=job.stem,
    )


atomic_target = atomic_path  # the team's helper: temp file beside the target, then os.replace
