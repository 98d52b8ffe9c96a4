"""The engine behind `vsfs analyze` and the Python API (api.py): read → align → estimate → detect,
then write. `compute` runs a log (or a RawLog already in memory) through the stages and keeps the
result in memory; `check_outputs` vets an output directory before the (long) analysis;
`write_outputs` writes what `--format` asks for and the summary.

Raises only VsfsError subclasses for problems it can explain (ConfigError, InputError); the CLI turns
them into exit codes. Readers, aligner and core are imported when first used.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vsfs_cli.config.loading import Config, Overrides, as_dict, find_config, load_config
from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams, RobotParams
from vsfs_cli.writers import (
    DEFAULT_FORMATS,
    MCAP_COMPRESSIONS,
    OutputJob,
    output_stem,
    parse_formats,
    planned_outputs,
    writer_module,
)
from vsfs_cli.writers.base import timeline_name
from vsfs_cli.writers.summary import SUFFIX as SUMMARY_SUFFIX
from vsfs_cli.writers.summary import build_summary, write_summary

if TYPE_CHECKING:
    from vsfs_cli.model.signals import Analysis, RawLog, Salvage, Signals, TopicInfo
    from vsfs_cli.readers import Inspection


@dataclass(frozen=True)
class AnalyzeOptions:
    """How to analyse: output place and formats, config file, and flag overrides."""

    out_dir: Path = Path("vsfs_out")
    formats: Sequence[str] = DEFAULT_FORMATS
    config_path: Path | None = None  # None: discovered next to the log or in cwd
    overrides: Overrides = field(default_factory=Overrides)
    cwd: Path | None = None  # where to look for vsfs.toml last; None: the process's cwd
    compression: str = "zstd"  # MCAP chunk compression: zstd | lz4 | none
    mcap_include_input: bool = False  # copy the input's channels into <stem>.slip.mcap


@dataclass(frozen=True)
class Computed:
    """One log through the stages, nothing written yet."""

    log_path: Path  # the log, or a name for a table analysed in memory
    stem: str  # what its outputs are named after
    config: Config  # after flags; robot values as given (see `robot` for the resolved ones)
    robot: RobotParams
    signals: Signals
    analysis: Analysis
    warnings: tuple[str, ...]
    salvage: Salvage | None = None
    raw: RawLog | None = None  # the decoded channels, kept only to copy them into the MCAP output
    from_file: bool = True  # False: a table in memory (nothing on disk to protect or copy)


def resolve_config(log: Path, options: AnalyzeOptions) -> Config:
    """Config file (explicit or discovered) with the command-line flags on top."""
    path = find_config(log, options.config_path, options.cwd)
    return load_config(path).with_overrides(options.overrides)


def compute(log: Path | str, config: Config, *, keep_raw: bool = False) -> Computed:
    """Read, align, estimate and detect one log file."""
    log = Path(log)
    require_log(log)
    return compute_raw(_read_log(log, config.channels), config, log, output_stem(log), keep_raw=keep_raw)


def compute_raw(
    raw: RawLog, config: Config, log: Path, stem: str, *, keep_raw: bool = False, from_file: bool = True
) -> Computed:
    """Align, estimate and detect what a reader (or a table in memory) gave."""
    robot = config.robot_params(raw.metadata, log=str(log))
    signals = _to_grid(raw, config.channels, robot.ft_sensor_height)
    if len(signals) == 0:
        raise InputError(
            f"{log}: no samples left after aligning the channels; check the log and --time-source"
        )
    # The raw channels are needed after aligning only to copy them into the MCAP output; dropping
    # them here frees about a third of the peak memory (1-hour log: ~0.9 GB) before the core runs.
    raw_warnings, salvage = raw.warnings, raw.salvage
    if salvage is not None:
        _enough_salvaged(log, signals, config)
    kept_raw = raw if keep_raw else None
    del raw
    analysis = _analyze_signals(signals, robot, config.filter, config.detect)
    warnings = _unique([*raw_warnings, *signals.warnings, *_short_log(signals, config), *analysis.warnings])
    return Computed(
        log, stem, config, robot, signals, analysis, tuple(warnings), salvage, kept_raw, from_file
    )


def check_outputs(
    log: Path | None, out_dir: Path, stem: str, formats: Sequence[str] | str, compression: str = "zstd"
) -> tuple[str, ...]:
    """The formats, validated, once out_dir exists and no output would replace a log; ConfigError
    otherwise. Cheap: the CLI runs it before the analysis, `write_outputs` again before writing."""
    names = parse_formats(formats)
    if compression not in MCAP_COMPRESSIONS:
        raise ConfigError(f"--compression {compression!r} is not one of " + ", ".join(MCAP_COMPRESSIONS))
    summary_path = Path(out_dir) / f"{stem}{SUMMARY_SUFFIX}"
    outputs = [*planned_outputs(names, Path(out_dir), stem), summary_path]
    if log is not None:
        _refuse_overwriting_input(log, outputs)
    else:
        _refuse_overwriting_logs(outputs)
    _writable(Path(out_dir))
    return names


def write_outputs(
    c: Computed,
    out_dir: Path | str,
    formats: Sequence[str] | str = DEFAULT_FORMATS,
    *,
    compression: str = "zstd",
    include_input: bool = False,
) -> tuple[dict[str, Any], list[Path]]:
    """Write the files of `formats` and `<stem>.summary.json` (last) into out_dir: (summary, files)."""
    out_dir = Path(out_dir)
    names = check_outputs(c.log_path if c.from_file else None, out_dir, c.stem, formats, compression)
    if include_input and "mcap" in names and c.raw is None and not _is_mcap(c):
        raise ConfigError("--mcap-include-input needs the input's channels: analyse with keep_input=True")
    job = output_job(c, out_dir, compression=compression, include_input=include_input)
    summary_path = out_dir / f"{c.stem}{SUMMARY_SUFFIX}"
    try:
        written: list[Path] = []
        for name in names:
            written.extend(writer_module(name).write(job))
        summary = summary_of(c, [*written, summary_path])
        write_summary(summary_path, summary)
    except OSError as err:
        raise _unwritable(out_dir, err) from err
    return summary, [*written, summary_path]


def output_job(
    c: Computed, out_dir: Path, *, compression: str = "zstd", include_input: bool = False
) -> OutputJob:
    """What the writers get for one computed log (also for the views that write no file)."""
    return OutputJob(
        analysis=c.analysis,
        out_dir=out_dir,
        stem=c.stem,
        log_path=c.log_path if c.from_file else None,
        signals=c.signals,
        raw=c.raw if include_input else None,
        robot=c.robot,
        detect=c.config.detect,
        timeline=timeline_name(c.config.channels.time_source),
        compression=compression,
        include_input=include_input,
    )


def summary_of(c: Computed, outputs: Sequence[Path] = ()) -> dict[str, Any]:
    """What `<stem>.summary.json` holds, listing `outputs` as the files written."""
    parameters = as_dict(c.config)
    parameters["robot"] = {"mass": c.robot.mass, "com_height": c.robot.com_height, "c_ymax": c.robot.c_ymax}
    return build_summary(
        c.analysis,
        log_path=c.log_path,
        parameters=parameters,
        segments=c.signals.segment_ranges(),
        period_ns=c.signals.period_ns,
        split=c.config.detect.split,
        outputs=list(outputs),
        warnings=c.warnings,
        salvage=c.salvage,
    )


def _is_mcap(c: Computed) -> bool:
    return c.from_file and c.log_path.suffix.lower() == ".mcap"


def log_inventory(log: Path | str, options: AnalyzeOptions | None = None) -> list[TopicInfo]:
    """Every channel of a log with the role it maps to (or why not), for `vsfs info`."""
    return list(log_inspection(log, options).topics)


def log_inspection(log: Path | str, options: AnalyzeOptions | None = None) -> Inspection:
    """What `vsfs info` shows: the channels and their roles, and what was salvaged of a cut-off log."""
    options = options or AnalyzeOptions()
    log = Path(log)
    require_log(log)
    config = resolve_config(log, options)
    return _inspect(log, config.channels)


# --- the stages, imported lazily (and replaceable in tests) -------------------------------------


def _read_log(log: Path, channels: ChannelParams) -> RawLog:
    from vsfs_cli.readers import read_log

    return read_log(log, channels)


def _inspect(log: Path, channels: ChannelParams) -> Inspection:
    from vsfs_cli.readers import inspect

    return inspect(log, channels)


def _to_grid(raw: RawLog, channels: ChannelParams, ft_sensor_height: float = 0.0) -> Signals:
    from vsfs_cli.align.grid import to_grid
    from vsfs_cli.model.signals import GRID_PERIOD_NS

    return to_grid(raw, channels.time_source, period_ns=GRID_PERIOD_NS, max_gap_s=channels.max_gap,
                   channels=channels, ft_sensor_height=ft_sensor_height)  # fmt: skip


def _analyze_signals(sig: Signals, robot: RobotParams, filt: FilterParams, detect: DetectParams) -> Analysis:
    from vsfs_cli.core.pipeline import analyze_signals

    return analyze_signals(sig, robot, filt, detect)


# --- checks ---------------------------------------------------------------------------------------


def require_log(log: Path) -> None:
    """InputError if the log does not exist."""
    if not log.exists():
        raise InputError(f"log {log} not found; check the path")


def _refuse_overwriting_input(log: Path, outputs: Sequence[Path]) -> None:
    """No output may replace the input (also through a symlink or hard link), nor another log that
    happens to carry an output's name (e.g. a CSV log `walk.slip.csv` beside `walk.mcap`)."""
    source = log.resolve()
    for out in outputs:
        target = out.resolve()
        if target == source or _same_file(out, log):
            raise ConfigError(f"output {out} would overwrite the input log {log}; choose another --out")
        if _looks_like_log(out):
            raise ConfigError(
                f"output {out} would overwrite {out.name}, which is a log, not a vsfs output;"
                " choose another --out or rename that file"
            )


def _refuse_overwriting_logs(outputs: Sequence[Path]) -> None:
    """No output may replace a log that happens to carry its name (a table in memory has no file)."""
    for out in outputs:
        if _looks_like_log(out):
            raise ConfigError(
                f"output {out} would overwrite {out.name}, which is a log, not a vsfs output;"
                " choose another --out or rename that file"
            )


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and os.path.samefile(a, b)
    except OSError:
        return False


_LOG_MAGIC = (b"\x89MCAP0\r\n", b"#ROSBAG V2.0", b"SQLite format 3\x00")
_CSV_LOG_COLUMNS = {"imu_ax", "left_fx", "right_fx"}  # in every CSV log, in no vsfs output


def _looks_like_log(path: Path) -> bool:
    """A file that is a recording, not something vsfs wrote (vsfs's MCAP header names library "vsfs")."""
    try:
        if not path.is_file():
            return False
        with path.open("rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    if head.startswith(_LOG_MAGIC[0]):
        return _mcap_library(head) != OWN_MCAP_LIBRARY
    if head.startswith(_LOG_MAGIC):
        return True
    columns = {c.strip().strip('"') for c in head.split(b"\n", 1)[0].decode("utf-8", "replace").split(",")}
    return _CSV_LOG_COLUMNS.issubset(columns)


OWN_MCAP_LIBRARY = "vsfs"  # writers/mcap_writer.py's Header.library


def _mcap_library(head: bytes) -> str | None:
    """The library string of an MCAP's Header record (opcode 1 right after the magic), if readable."""
    try:
        at = len(_LOG_MAGIC[0])
        if head[at] != 0x01:
            return None
        (n,) = struct.unpack_from("<I", head, at + 9)  # profile
        at += 9 + 4 + n
        (m,) = struct.unpack_from("<I", head, at)
        return head[at + 4 : at + 4 + m].decode("utf-8", "replace")
    except (IndexError, struct.error):
        return None


def _enough_salvaged(log: Path, signals: Signals, config: Config) -> None:
    """A cut-off recording is analysed only if at least tau1 (the offset filter's settling time) of
    all channels together survived: less than that is the tail of a recorder that barely started,
    whose estimates would not mean anything (an intact short log gets a warning instead)."""
    span_s = (int(signals.stamp_ns[-1]) - int(signals.stamp_ns[0])) / 1e9
    if span_s < config.filter.tau1:
        raise InputError(
            f"{log}: the recording was cut off and what could be read covers only {span_s:.2f} s of all"
            f" channels together, less than tau1 = {config.filter.tau1:g} s; nothing to analyse"
            " (check that the recorder wrote the file to the end)"
        )


def _short_log(signals: Signals, config: Config) -> list[str]:
    """A warning when the analysed span is shorter than the slow offset filter needs to settle."""
    span_s = (int(signals.stamp_ns[-1]) - int(signals.stamp_ns[0])) / 1e9
    tau1 = config.filter.tau1
    if span_s >= tau1:
        return []
    return [
        f"the log covers only {span_s:.2f} s, shorter than tau1 = {tau1:g} s: the CoM offset filter has"
        " not settled, so CoM and slip estimates are rough; record a few seconds, standing first"
    ]


def _writable(out_dir: Path) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise _unwritable(out_dir, err) from err


def _unwritable(out_dir: Path, err: OSError) -> ConfigError:
    return ConfigError(f"cannot write outputs to {out_dir}: {err.strerror or err}; choose another --out")


def _unique(items: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(items))
