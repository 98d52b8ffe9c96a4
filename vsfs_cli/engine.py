"""The engine behind `vsfs analyze` and the Python API (api.py): read → align → estimate → detect,
then write. `compute` runs a log (or a RawLog already in memory) through the stages and keeps the
result in memory; `check_outputs` vets an output directory before the (long) analysis;
`write_outputs` writes what `--format` asks for and the summary.

Raises only VsfsError subclasses for problems it can explain (ConfigError, InputError); the CLI turns
them into exit codes. Readers, aligner and core are imported when first used.
"""

from __future__ import annotations

import errno
import os
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vsfs_cli.config.loading import Config, Overrides, as_dict, config_for_log
from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.meter import ReadMeter
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams, RobotParams
from vsfs_cli.writers import (
    DEFAULT_FORMATS,
    FORMATS,
    MCAP_COMPRESSIONS,
    OutputJob,
    output_stem,
    parse_formats,
    planned_outputs,
    writer_module,
)
from vsfs_cli.writers.atomic import interrupts_deferred, staging_dir
from vsfs_cli.writers.base import timeline_name
from vsfs_cli.writers.csv_writer import OUTPUTS as CSV_OUTPUTS
from vsfs_cli.writers.csv_writer import write_events_csv
from vsfs_cli.writers.stamp import (
    config_hash,
    content_hash,
    intact_outputs,
    read_record,
    record_path,
    same_run,
    write_record,
)
from vsfs_cli.writers.summary import SUFFIX as SUMMARY_SUFFIX
from vsfs_cli.writers.summary import build_summary, write_summary

if TYPE_CHECKING:
    from vsfs_cli.model.signals import Analysis, RawLog, Salvage, Signals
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
    # told each stage as it starts ("reading", "aligning", ...), e.g. for a progress display
    progress: Callable[[str], None] | None = None
    read_meter: ReadMeter | None = None  # counts the bytes read of the log, e.g. for a progress bar


Stage = Callable[[str], None]  # told each stage as it starts ("reading", "aligning", ...)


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
    input_sha256: str  # the log's content hash (a table in memory: a fresh random one)
    topics: dict[str, str] = field(default_factory=dict)  # role -> the channel that fed it
    salvage: Salvage | None = None
    raw: RawLog | None = None  # the decoded channels, kept only to copy them into the MCAP output
    from_file: bool = True  # False: a table in memory (nothing on disk to protect or copy)


def resolve_config(log: Path, options: AnalyzeOptions) -> Config:
    """Config file (explicit or discovered, ranked against the log's metadata) with the flags on top."""
    return config_for_log(log, options.config_path, options.cwd).with_overrides(options.overrides)


def config_fingerprint(config: Config, compression: str, include_input: bool) -> str:
    """The configuration hash of a run: what the file and the flags settle, the output options that
    change a file's bytes, and the package version (the robot values the log's metadata gives are
    covered by the input hash)."""
    from vsfs_cli.version import __version__

    effective = as_dict(config)
    effective.pop("config_file", None)  # the content counts, not where it came from
    if config.below_metadata:  # ... and whether it outranks the log's metadata
        effective["below_metadata"] = sorted(config.below_metadata)
    effective["_vsfs"] = {
        "version": __version__,
        "compression": compression,
        "mcap_include_input": include_input,
    }
    return config_hash(effective)


def run_fingerprint(log: Path, config: Config, options: AnalyzeOptions) -> tuple[str, str]:
    """(input hash, configuration hash) of a run: outputs of one name are of one run only when both
    match (writers/stamp.py)."""
    return content_hash(log), config_fingerprint(config, options.compression, options.mcap_include_input)


def fresh_outputs(log: Path | str, options: AnalyzeOptions | None = None) -> list[Path] | None:
    """The outputs in `options.out_dir` of the last run of this log, if that run had the same input
    and effective configuration and every output is still intact (what `vsfs view` may reuse)."""
    options = options or AnalyzeOptions()
    log = Path(log)
    require_log(log)
    config = resolve_config(log, options)
    out_dir = Path(options.out_dir)
    record = read_record(out_dir, output_stem(log))
    if record is None or not same_run(record, *run_fingerprint(log, config, options)):  # hash only if needed
        return None
    return intact_outputs(record, out_dir)


def outputs_at_stake(log: Path | str, options: AnalyzeOptions | None = None) -> list[Path]:
    """The files in `options.out_dir` that a run of this log and configuration would remove or
    replace because they are of another run (or of no recorded run): what `vsfs view` must not touch."""
    options = options or AnalyzeOptions()
    log = Path(log)
    require_log(log)
    out_dir, stem = Path(options.out_dir), output_stem(log)
    record = read_record(out_dir, stem)
    if record is not None and same_run(record, *run_fingerprint(log, resolve_config(log, options), options)):
        return []
    names = set(record["outputs"]) if record is not None else set()
    names.update(p.name for p in _all_outputs(out_dir, stem))  # also files of no recorded run
    names.add(f"{stem}{SUMMARY_SUFFIX}")
    return [out_dir / name for name in sorted(names) if (out_dir / name).is_file()]


VIEW_DIR = ".vsfs-view"  # in --out: the runs `vsfs view` made beside another run's outputs


def view_dir(log: Path | str, options: AnalyzeOptions | None = None) -> Path:
    """Where `vsfs view` analyses a log when --out holds outputs of another run of its name: a hidden
    folder in --out named by the configuration's hash, so the next view with the same options reuses it."""
    options = options or AnalyzeOptions()
    log = Path(log)
    require_log(log)
    config = resolve_config(log, options)
    fingerprint = config_fingerprint(config, options.compression, options.mcap_include_input)
    return Path(options.out_dir) / VIEW_DIR / fingerprint[:12]


def compute(
    log: Path | str, config: Config, *, keep_raw: bool = False, overrides: Overrides | None = None,
    stage: Stage | None = None, meter: ReadMeter | None = None,
) -> Computed:  # fmt: skip
    """Read, align, estimate and detect one log file; `meter` counts the bytes read."""
    log = Path(log)
    require_log(log)
    stage = stage or (lambda name: None)
    stage("hashing the log")
    input_sha256 = content_hash(log)
    stage(f"reading {log.name}")  # the display shows the bytes read of its size
    # the raw log is passed on, not kept here: compute_raw frees it once the channels are aligned
    return compute_raw(_read_log(log, config.channels, meter), config, log, output_stem(log),
                       input_sha256, keep_raw=keep_raw, overrides=overrides, stage=stage)  # fmt: skip


def compute_raw(
    raw: RawLog, config: Config, log: Path, stem: str, input_sha256: str, *, keep_raw: bool = False,
    from_file: bool = True, overrides: Overrides | None = None, stage: Stage | None = None,
) -> Computed:  # fmt: skip
    """Align, estimate and detect what a reader (or a table in memory) gave."""
    stage = stage or (lambda name: None)
    robot = config.robot_params(raw.metadata, log=str(log))
    disagreements = _metadata_disagreements(config, overrides or Overrides(), raw.metadata)
    topics = {role: channel.topic for role, channel in raw.channels.items()}
    stage("aligning the channels")
    kinematic = config.detect.detector != "paper"
    # The raw channels are needed after aligning only to copy them into the MCAP output. Handed over
    # (no reference left here), to_grid frees the samples and the TF table as it aligns them: on the
    # 1-hour robot log 1.8 GB that would otherwise be held through align's peak.
    raw_warnings, salvage = raw.warnings, raw.salvage
    kept_raw = raw if keep_raw else None
    handed_over = [raw]
    del raw
    signals = _to_grid(handed_over, config.channels, robot.ft_sensor_height, kinematic)
    if len(signals) == 0:
        raise InputError(
            f"{log}: no samples left after aligning the channels; check the log and --time-source"
        )
    if salvage is not None:
        _enough_salvaged(log, signals, config)
    stage("estimating the slip forces")
    analysis = _analyze_signals(signals, robot, config.filter, config.detect)
    sig_warnings = signals.warnings
    if config.detect.detector == "auto":  # the quiet fallback to the paper's detector is no warning
        from vsfs_cli.align.kinematics import NO_KINEMATICS

        sig_warnings = tuple(w for w in sig_warnings if not w.startswith(NO_KINEMATICS))
    warnings = _unique(
        [*disagreements, *raw_warnings, *sig_warnings, *_short_log(signals, config), *analysis.warnings]
    )
    return Computed(log, stem, config, robot, signals, analysis, tuple(warnings), input_sha256, topics,
                    salvage, kept_raw, from_file)  # fmt: skip


def check_outputs(
    log: Path | None, out_dir: Path, stem: str, formats: Sequence[str] | str, compression: str = "zstd"
) -> tuple[str, ...]:
    """The formats, validated, once out_dir exists and no output would replace a log; ConfigError
    otherwise. Cheap: the CLI runs it before the analysis, `write_outputs` again before writing."""
    names = parse_formats(formats)
    if compression not in MCAP_COMPRESSIONS:
        raise ConfigError(f"--compression {compression!r} is not one of " + ", ".join(MCAP_COMPRESSIONS))
    out_dir = Path(out_dir)
    # The events table and the summary are written whatever the formats (README, Outputs).
    tables = [out_dir / f"{stem}{suffix}" for suffix in CSV_OUTPUTS]
    outputs = [*planned_outputs(names, out_dir, stem), *tables, out_dir / f"{stem}{SUMMARY_SUFFIX}"]
    if log is not None:
        _refuse_overwriting_input(log, outputs)
    else:
        _refuse_overwriting_logs(outputs)
    require_writable(out_dir)
    return names


@dataclass(frozen=True)
class Written:
    """What `write_outputs` did: the summary, the files this run wrote (the summary last), the files of
    an earlier run of the same input and configuration it kept, and the warnings."""

    summary: dict[str, Any]
    files: list[Path]
    kept: list[Path]
    warnings: tuple[str, ...]


def write_outputs(
    c: Computed,
    out_dir: Path | str,
    formats: Sequence[str] | str = DEFAULT_FORMATS,
    *,
    compression: str = "zstd",
    include_input: bool = False,
    stage: Stage | None = None,
) -> Written:
    """Write the files of `formats`, the events table and `<stem>.summary.json` into out_dir, then the
    run record. The files are written into a hidden folder in out_dir first and renamed into place at
    the end, with Ctrl-C held back meanwhile: a run that fails or is interrupted changes nothing in
    out_dir (and leaves no out_dir it made), one that ends has all its files there."""
    out_dir = Path(out_dir)
    stage = stage or (lambda name: None)
    names = check_outputs(c.log_path if c.from_file else None, out_dir, c.stem, formats, compression)
    if include_input and "mcap" in names and c.raw is None and not _is_mcap(c):
        raise ConfigError("--mcap-include-input needs the input's channels: analyse with keep_input=True")
    stem = c.stem
    fingerprint = (c.input_sha256, config_fingerprint(c.config, compression, include_input))
    made: list[Path] = []
    try:
        made = _make_dirs(out_dir)
        with staging_dir(out_dir, stem) as tmp:
            job = output_job(c, tmp, compression=compression, include_input=include_input)
            staged: list[Path] = []
            for name in names:
                stage(f"writing {name}")
                staged.extend(writer_module(name).write(job))
            if "csv" not in names:
                staged.append(write_events_csv(tmp / f"{stem}{CSV_OUTPUTS[1]}", c.analysis))
            with interrupts_deferred():
                return _commit(c, out_dir, staged, fingerprint)
    except BaseException as err:
        _remove_empty(made)
        if isinstance(err, OSError):
            raise _unwritable(out_dir, err) from err
        raise


def _commit(c: Computed, out_dir: Path, staged: list[Path], fingerprint: tuple[str, str]) -> Written:
    """Rename the staged files into out_dir, drop what an earlier run of another configuration left,
    write the summary and, last, the run record."""
    stem = c.stem
    previous = read_record(out_dir, stem)
    # From here on the outputs of this name are of no known run until the new record lands.
    record_path(out_dir, stem).unlink(missing_ok=True)
    written = []
    for path in staged:
        os.replace(path, out_dir / path.name)
        written.append(out_dir / path.name)
    kept, stale_warnings = _earlier_outputs(previous, fingerprint, c.log_path, out_dir, stem, written)
    warnings = _unique([*c.warnings, *stale_warnings])
    summary_path = out_dir / f"{stem}{SUMMARY_SUFFIX}"
    summary = summary_of(c, [*written, *kept, summary_path], warnings)
    write_summary(summary_path, summary)
    record = {"log": str(c.log_path), "input_sha256": fingerprint[0], "config_sha256": fingerprint[1]}
    write_record(out_dir, stem, record, [*written, *kept, summary_path])
    return Written(summary, [*written, summary_path], kept, tuple(warnings))


def _make_dirs(out_dir: Path) -> list[Path]:
    """Make out_dir and the folders above it that are missing; the ones made, the top one first."""
    missing = [p for p in (out_dir, *out_dir.parents) if not p.exists()][::-1]
    out_dir.mkdir(parents=True, exist_ok=True)
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders a failed run made, the deepest first, if nothing else was put there."""
    for folder in reversed(folders):
        try:
            folder.rmdir()
        except OSError:
            return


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


def summary_of(
    c: Computed, outputs: Sequence[Path] = (), warnings: Sequence[str] | None = None
) -> dict[str, Any]:
    """What `<stem>.summary.json` holds, listing `outputs` as the files written."""
    return build_summary(
        c.analysis,
        log_path=c.log_path,
        parameters=_parameters_used(c.config, c.robot, c.topics),
        segments=c.signals.segment_ranges(),
        period_ns=c.signals.period_ns,
        split=c.config.detect.split,
        kinematics=c.signals.kinematics,
        outputs=list(outputs),
        warnings=c.warnings if warnings is None else warnings,
        salvage=c.salvage,
    )


def _is_mcap(c: Computed) -> bool:
    return c.from_file and c.log_path.suffix.lower() == ".mcap"


def _parameters_used(config: Config, robot: RobotParams, topics: dict[str, str]) -> dict[str, Any]:
    """Every parameter as the analysis used it: defaults resolved (release level, contact levels),
    the robot from wherever it came, the topic (or CSV table) that fed each role."""
    parameters = as_dict(config)
    parameters["robot"] = {
        "mass": robot.mass,
        "com_height": robot.com_height,
        "c_ymax": robot.c_ymax,
        "ft_sensor_height": robot.ft_sensor_height,
    }
    contact_on, contact_off = config.detect.contact_levels(robot.mass)
    parameters["detect"].update(
        slip_release=config.detect.release(), contact_on=contact_on, contact_off=contact_off
    )
    parameters["channels"].update(topics)
    return parameters


_METADATA_TOLERANCE = 0.03  # a few percent: more than rounding, less than a different robot


def _metadata_disagreements(config: Config, overrides: Overrides, metadata: dict[str, str]) -> list[str]:
    """Warnings for a mass or CoM height given by a flag or a config file that differs from the log's
    own metadata by more than a few percent: one of them describes another robot. Each names the value
    the analysis uses (README, Parameters: a file above the log's folder yields to the metadata)."""
    out = []
    for key, flag, unit in (("mass", "--mass", "kg"), ("com_height", "--com-height", "m")):
        given = getattr(config.robot, key)
        if given is None or key not in metadata:
            continue
        try:
            logged = float(metadata[key])
        except ValueError:
            continue
        if not (logged > 0 and abs(given - logged) > _METADATA_TOLERANCE * logged):
            continue
        if key in config.below_metadata:
            out.append(
                f"{key} {given:g} {unit} from {config.source}, found above the log's folder, disagrees with"
                f" the log's metadata ({logged:g} {unit}); the analysis uses the metadata's {logged:g} {unit}"
                f" (a vsfs.toml beside the log, --config or {flag} would win)"
            )
            continue
        source = flag if getattr(overrides, key) is not None else str(config.source or "the config")
        out.append(
            f"{key} {given:g} {unit} from {source} disagrees with the log's metadata ({logged:g} {unit});"
            f" the analysis uses {given:g} {unit}: check that the config belongs to this robot"
        )
    return out


def _earlier_outputs(
    previous: dict[str, Any] | None,
    fingerprint: tuple[str, str],
    log: Path,
    out_dir: Path,
    stem: str,
    written: list[Path],
) -> tuple[list[Path], list[str]]:
    """Outputs of this name that this run did not rewrite. Those of an earlier run of the same input
    and configuration are kept (and listed in the new record); those of another run are removed, so
    outputs of one name never mix runs; files of this name without any record are warned about."""
    rewritten = {p.name for p in written} | {f"{stem}{SUMMARY_SUFFIX}"}
    recorded = previous.get("outputs", {}) if previous is not None else {}
    kept: list[Path] = []
    warnings: list[str] = []
    if previous is not None and previous.get("input_sha256") != fingerprint[0]:
        warnings.append(
            f"replaced the outputs of {previous.get('log', 'another log')} in {out_dir} (same name {stem})"
        )
    for name in sorted(set(recorded) - rewritten):
        path = out_dir / name
        if not path.is_file():
            continue
        if same_run(previous, *fingerprint) and path.stat().st_size == recorded[name]:
            kept.append(path)
        else:
            path.unlink()
            warnings.append(f"removed {path}: from an earlier run with another input or configuration")
    for path in _all_outputs(out_dir, stem):
        if path.name not in rewritten and path.name not in recorded and path.is_file():
            warnings.append(
                f"{path} is not from this run (no record of it); remove it or rerun with its --format"
            )
    return kept, warnings


def _all_outputs(out_dir: Path, stem: str) -> list[Path]:
    suffixes = {s for name in FORMATS for s in writer_module(name).OUTPUTS}
    return [out_dir / f"{stem}{suffix}" for suffix in sorted(suffixes)]


def log_inspection(log: Path | str, options: AnalyzeOptions | None = None) -> Inspection:
    """What `vsfs info` shows: the channels and their roles, and what was salvaged of a cut-off log."""
    options = options or AnalyzeOptions()
    log = Path(log)
    require_log(log)
    config = resolve_config(log, options)
    return _inspect(log, config.channels)


# --- the stages, imported lazily (and replaceable in tests) -------------------------------------


def _read_log(log: Path, channels: ChannelParams, meter: ReadMeter | None = None) -> RawLog:
    from vsfs_cli.readers import read_log

    return read_log(log, channels, meter)


def _inspect(log: Path, channels: ChannelParams) -> Inspection:
    from vsfs_cli.readers import inspect

    return inspect(log, channels)


def _to_grid(
    handed_over: list[RawLog],
    channels: ChannelParams,
    ft_sensor_height: float = 0.0,
    kinematics: bool = False,
) -> Signals:
    """The raw log (the one item of `handed_over`, taken out: no reference stays here) on the grid."""
    from vsfs_cli.align.grid import to_grid
    from vsfs_cli.model.signals import GRID_PERIOD_NS

    return to_grid(handed_over.pop(), channels.time_source, period_ns=GRID_PERIOD_NS,
                   max_gap_s=channels.max_gap, channels=channels, ft_sensor_height=ft_sensor_height,
                   kinematics=kinematics)  # fmt: skip


def _analyze_signals(sig: Signals, robot: RobotParams, filt: FilterParams, detect: DetectParams) -> Analysis:
    from vsfs_cli.core.pipeline import analyze_signals

    return analyze_signals(sig, robot, filt, detect)


# --- checks ---------------------------------------------------------------------------------------


def require_log(log: Path) -> None:
    """InputError if the log does not exist; ConfigError for a folder of logs or a bag's storage file."""
    if not log.exists():
        raise InputError(f"log {log} not found; check the path")
    if log.is_dir() and not (log / "metadata.yaml").is_file():
        files = [p for p in log.iterdir() if p.is_file()]
        mcaps = [p for p in files if p.suffix.lower() == ".mcap"]
        others = [p for p in files if p.suffix.lower() in (".bag", ".csv")]
        storage = mcaps or [p for p in files if p.suffix.lower() == ".db3"]
        if others or len(mcaps) > 1 or not storage:
            # a bag directory without metadata.yaml (a cut-off recording) has only its storage files
            raise ConfigError(
                f"{log} is a folder, not one log; analyse every log in it with `vsfs batch {log}"
                " --out OUT`, or give one log file"
            )
    if log.is_file() and log.suffix.lower() == ".zstd" and (log.parent / "metadata.yaml").is_file():
        raise ConfigError(
            f"{log} is a compressed storage file of the ROS 2 bag {log.parent}; pass the bag folder:"
            f" vsfs analyze {log.parent}"
        )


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


OWN_MCAP_LIBRARY = "vsfs"  # the Header.library of what vsfs writes (writers/mcap_file.py, BulkWriter.start)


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


def require_writable(out_dir: Path) -> None:
    """ConfigError unless out_dir is, or could be made as, a folder this process may write to. Makes
    nothing: a run that fails before it writes leaves no output folder behind."""
    out_dir = Path(out_dir)
    existing = next((p for p in (out_dir, *out_dir.parents) if p.exists()), Path("."))
    if not existing.is_dir():
        raise _unwritable(out_dir, NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR)))
    if not os.access(existing, os.W_OK | os.X_OK):
        raise _unwritable(out_dir, PermissionError(errno.EACCES, os.strerror(errno.EACCES)))


def _unwritable(out_dir: Path, err: OSError) -> ConfigError:
    return ConfigError(f"cannot write outputs to {out_dir}: {err.strerror or err}; choose another --out")


def _unique(items: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(items))
