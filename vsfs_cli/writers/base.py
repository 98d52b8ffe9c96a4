"""What every writer shares: the job a format writer gets (`OutputJob`, the one type every writer and
test builds), the Protocol every format module implements (`Writer`), the time-base name, and atomic
replacement of a file (writers/atomic.py)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from vsfs_cli.model.params import DetectParams, RobotParams
from vsfs_cli.model.signals import Analysis, RawLog, Signals
from vsfs_cli.writers.atomic import atomic_path


@dataclass(frozen=True)
class OutputJob:
    """What a format writer gets: the results, where to put them and the name to give them, and the
    facts beyond the Analysis that some outputs show (all optional).

    stem:       outputs are `<out_dir>/<stem><suffix>`; also the title of plots and recordings.
    log_path:   the log itself; an MCAP input is copied record for record (`include_input`).
    signals:    the gridded inputs, for vertical forces (PNG, Rerun, MCAP measured z).
    raw:        the decoded input channels, for `--mcap-include-input` of non-MCAP logs.
    timeline:   name of the input's time base as users know it (`header_time`, `log_stamp`, `stamp`);
                never `log_time`, which Rerun and MCAP readers reserve.
    """

    analysis: Analysis
    out_dir: Path
    stem: str
    log_path: Path | None = None
    signals: Signals | None = None
    raw: RawLog | None = None
    robot: RobotParams | None = None
    detect: DetectParams | None = None  # threshold lines in plots
    timeline: str = "stamp"
    compression: str = "zstd"  # MCAP chunks: zstd | lz4 | none
    include_input: bool = False  # MCAP: copy the input's channels too

    def path(self, suffix: str) -> Path:
        """The output file of one suffix: `<out_dir>/<stem><suffix>`."""
        return self.out_dir / f"{self.stem}{suffix}"

    def threshold(self) -> float:
        return (self.detect or DetectParams()).slip_threshold


class Writer(Protocol):
    """A format module (writers/__init__.py `FORMATS`): what it writes and how."""

    @property
    def OUTPUTS(self) -> tuple[str, ...]:  # a module constant: read-only here, so tuple[str] fits
        """The file-name suffixes it writes after the log's stem, in the order `write` returns them."""
        ...

    def write(self, job: OutputJob) -> list[Path]:
        """Write the format's files for job (each atomically); returns them."""
        ...


class RecordingWriter(Writer, Protocol):
    """A format that can also log into a live recording instead of a file (rrd: Rerun)."""

    def log_into(self, job: OutputJob, recording: Any = None) -> Any:
        """Log what `write` saves into `recording` (None: the current or a new one); returns it."""
        ...


def timeline_name(time_source: str) -> str:
    """The timeline / time-base name for `--time-source header|log` (never Rerun's own `log_time`)."""
    return {"header": "header_time", "log": "log_stamp"}.get(time_source, "stamp")


atomic_target = atomic_path  # the team's helper: temp file beside the target, then os.replace
