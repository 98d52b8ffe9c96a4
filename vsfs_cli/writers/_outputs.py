"""What the issue-4 writers share: the context they write in, and atomic replacement of a file.

Kept private to the writers package; once the team's atomic write helper lands on main this can
delegate to it.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from vsfs_cli.params import DetectParams, RobotParams
from vsfs_cli.signals import RawLog, Signals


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


@contextlib.contextmanager
def atomic_target(path: Path) -> Iterator[Path]:
    """Yield a temporary path next to `path`; on success move it over `path`, on failure remove it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
