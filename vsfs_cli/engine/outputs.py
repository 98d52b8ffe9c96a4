"""The output plan of a run, checked once, before the (long) analysis: the formats and the compression
known, --out a folder this process may write to, and no output replacing the log or another log."""

from __future__ import annotations

import errno
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from vsfs_cli.errors import ConfigError
from vsfs_cli.writers import DEFAULT_FORMATS, MCAP_COMPRESSIONS, parse_formats, planned_outputs
from vsfs_cli.writers.csv_writer import OUTPUTS as CSV_OUTPUTS
from vsfs_cli.writers.summary import SUFFIX as SUMMARY_SUFFIX

OWN_MCAP_LIBRARY = "vsfs"  # the Header.library of what vsfs writes (writers/mcap_file.py, BulkWriter.start)
_CSV_LOG_COLUMNS = {"imu_ax", "left_fx", "right_fx"}  # in every CSV log, in no vsfs output


@dataclass(frozen=True)
class Plan:
    """Where and what a run writes, checked: the formats in order, with the options that change bytes."""

    out_dir: Path
    stem: str
    formats: tuple[str, ...]
    compression: str = "zstd"
    include_input: bool = False

    def files(self) -> list[Path]:
        """Every file the run writes: the formats', the events table and the summary."""
        tables = [self.out_dir / f"{self.stem}{suffix}" for suffix in CSV_OUTPUTS]
        return [*planned_outputs(self.formats, self.out_dir, self.stem), *tables,
                self.out_dir / f"{self.stem}{SUMMARY_SUFFIX}"]  # fmt: skip


def plan_outputs(
    log: Path | None,
    out_dir: Path | str,
    stem: str,
    formats: Sequence[str] | str | None = None,
    compression: str = "zstd",
    include_input: bool = False,
) -> Plan:
    """The plan, once out_dir may be written and no output would replace a log (`log`: the input,
    None for a table in memory); ConfigError otherwise. Cheap: made before the analysis."""
    names = parse_formats(DEFAULT_FORMATS if formats is None else formats)
    if compression not in MCAP_COMPRESSIONS:
        raise ConfigError(f"--compression {compression!r} is not one of " + ", ".join(MCAP_COMPRESSIONS))
    plan = Plan(Path(out_dir), stem, names, compression, include_input)
    outputs = plan.files()
    if log is not None:
        _refuse_overwriting_input(log, outputs)
    else:
        _refuse_overwriting_logs(outputs)
    require_writable(plan.out_dir)
    return plan


def _refuse_overwriting_input(log: Path, outputs: Sequence[Path]) -> None:
    """No output may replace the input (also through a symlink or hard link), nor another log that
    happens to carry an output's name (e.g. a CSV log `walk.slip.csv` beside `walk.mcap`)."""
    source = log.resolve()
    for out in outputs:
        target = out.resolve()
        if target == source or _same_file(out, log):
            raise ConfigError(f"output {out} would overwrite the input log {log}; choose another --out")
    _refuse_overwriting_logs(outputs)


def _refuse_overwriting_logs(outputs: Sequence[Path]) -> None:
    """No output may replace a log that happens to carry its name."""
    for out in outputs:
        if looks_like_log(out):
            raise ConfigError(
                f"output {out} would overwrite {out.name}, which is a log, not a vsfs output;"
                " choose another --out or rename that file"
            )


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def looks_like_log(path: Path) -> bool:
    """A file that is a recording, not something vsfs wrote (vsfs's MCAP header names library "vsfs")."""
    from vsfs_cli.readers.base import mcap_library, recording_format

    try:
        if not path.is_file():
            return False
        with path.open("rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    fmt = recording_format(head)
    if fmt == "mcap":
        return mcap_library(head) != OWN_MCAP_LIBRARY
    if fmt is not None:
        return True
    columns = {c.strip().strip('"') for c in head.split(b"\n", 1)[0].decode("utf-8", "replace").split(",")}
    return _CSV_LOG_COLUMNS.issubset(columns)


def require_writable(out_dir: Path) -> None:
    """ConfigError unless out_dir is, or could be made as, a folder this process may write to. Makes
    nothing: a run that fails before it writes leaves no output folder behind."""
    out_dir = Path(out_dir)
    existing = next((p for p in (out_dir, *out_dir.parents) if p.exists()), Path("."))
    if not existing.is_dir():
        raise unwritable(out_dir, NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR)))
    if not os.access(existing, os.W_OK | os.X_OK):
        raise unwritable(out_dir, PermissionError(errno.EACCES, os.strerror(errno.EACCES)))


def unwritable(out_dir: Path, err: OSError) -> ConfigError:
    return ConfigError(f"cannot write outputs to {out_dir}: {err.strerror or err}; choose another --out")
