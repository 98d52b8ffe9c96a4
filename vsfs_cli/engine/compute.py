"""Align, estimate, detect: one log (or a table in memory) from its raw channels to a `Computed`, the
result in memory, nothing written."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from vsfs_cli.config.loading import Config
from vsfs_cli.config.options import Options
from vsfs_cli.engine import agreement
from vsfs_cli.engine.configure import resolve_config
from vsfs_cli.engine.read import read_and_hash, require_log
from vsfs_cli.errors import InputError
from vsfs_cli.model.meter import ReadMeter
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams, RobotParams
from vsfs_cli.writers import output_stem

if TYPE_CHECKING:
    from vsfs_cli.model.signals import Analysis, RawLog, Salvage, Signals

OnPhase = Callable[[str], None]  # told each phase of a run as it starts ("reading walk.mcap", ...)


def _quiet(phase: str) -> None:
    pass


@dataclass(frozen=True)
class Computed:
    """One log through the stages, nothing written yet."""

    log_path: Path  # the log, or a name for a table analysed in memory
    stem: str  # what its outputs are named after
    config: Config  # after the options; its robot part as given (the resolved robot: `robot`)
    robot: RobotParams
    signals: Signals
    analysis: Analysis
    warnings: tuple[str, ...]
    input_sha256: str  # the log's content hash (a table in memory: a fresh random one)
    topics: dict[str, str] = field(default_factory=dict)  # role -> the channel that fed it
    salvage: Salvage | None = None
    raw: RawLog | None = None  # the decoded channels, kept only to copy them into the MCAP output
    from_file: bool = True  # False: a table in memory (nothing on disk to protect or copy)
    kinematics_source: str = ""  # RawLog.kinematics_source: which kinematics the reader chose, and why


def compute(
    log: Path, options: Options, *, include_input: bool = False, on_phase: OnPhase | None = None,
    meter: ReadMeter | None = None, input_sha256: str | None = None, checked: bool = False,
) -> Computed:  # fmt: skip
    """Read, align, estimate and detect one log file; `meter` counts the bytes read; `include_input`
    keeps the decoded channels for the MCAP output; `checked`: the caller ran `require_log`."""
    on_phase = on_phase or _quiet
    if not checked:
        require_log(log)  # before looking for its vsfs.toml
    config = resolve_config(log, options)
    on_phase(f"reading {log.name}")  # the display shows the bytes read of its size
    raw, sha256 = read_and_hash(log, config.channels, meter, input_sha256)
    handed_over = [raw]
    del raw  # no reference may stay in this frame: align frees the samples as it goes
    return _compute(handed_over, config, log, output_stem(log), sha256, include_input=include_input,
                    options=options, on_phase=on_phase)  # fmt: skip


def compute_raw(
    raw: RawLog, config: Config, log: Path, stem: str, input_sha256: str, *, include_input: bool = False,
    from_file: bool = True, options: Options | None = None, on_phase: OnPhase | None = None,
) -> Computed:  # fmt: skip
    """Align, estimate and detect what a reader (or a table in memory) gave. The caller's `raw` is
    left as it was; handed over (no other reference to it), its samples are freed while aligning."""
    handed_over = [raw]
    del raw
    return _compute(handed_over, config, log, stem, input_sha256, include_input=include_input,
                    from_file=from_file, options=options, on_phase=on_phase)  # fmt: skip


def _compute(
    handed_over: list[RawLog], config: Config, log: Path, stem: str, input_sha256: str, *,
    include_input: bool = False, from_file: bool = True, options: Options | None = None,
    on_phase: OnPhase | None = None,
) -> Computed:  # fmt: skip
    """compute_raw on the raw log in `handed_over`, taken out of it. The raw channels are needed after
    aligning only to copy them into the MCAP output; no reference stays here while align runs, so
    to_grid frees the samples and the TF table as it aligns them (1-hour robot log: 1.8 GB that would
    otherwise be held through align's peak)."""
    on_phase = on_phase or _quiet
    raw = handed_over[0]
    robot = config.robot_params(raw.metadata, log=str(log))
    imu_frame_id = raw.channels["imu"].frame_id if "imu" in raw.channels else ""  # the name only: no
    # reference to a channel may stay in this frame (align frees them as it goes)
    disagreements = agreement.disagreements(config, options or Options(), raw.metadata, imu_frame_id)
    topics = {role: channel.topic for role, channel in raw.channels.items()}
    on_phase("aligning the channels")
    raw_warnings, salvage, kinematics_source = raw.warnings, raw.salvage, raw.kinematics_source
    kept_raw = raw if include_input else None
    del raw
    signals = _to_grid(handed_over, config.channels, robot.ft_sensor_height, config.detect.tries_kinematics)
    if len(signals) == 0:
        raise InputError(
            f"{log}: no samples left after aligning the channels; check the log and --time-source"
        )
    disagreements += agreement.ft_sensor_height(config, signals.ft_sensor_heights)
    if salvage is not None:
        _enough_salvaged(log, signals, config)
    on_phase("estimating the slip forces")
    analysis = _analyze_signals(signals, robot, config.filter, config.detect)
    sig_warnings = signals.warnings
    if config.detect.quiet_without_kinematics:
        from vsfs_cli.align.kinematics import NO_KINEMATICS

        sig_warnings = tuple(w for w in sig_warnings if not w.startswith(NO_KINEMATICS))
    warnings = unique(
        [*disagreements, *raw_warnings, *sig_warnings, *_short_log(signals, config), *analysis.warnings]
    )
    return Computed(log, stem, config, robot, signals, analysis, tuple(warnings), input_sha256, topics,
                    salvage, kept_raw, from_file, kinematics_source)  # fmt: skip


# --- the stages, imported lazily (and replaceable in tests) -------------------------------------


def _to_grid(
    handed_over: list[RawLog], channels: ChannelParams, ft_sensor_height: float = 0.0,
    kinematics: bool = False,
) -> Signals:  # fmt: skip
    """The raw log (the one item of `handed_over`, taken out: no reference stays here) on the grid."""
    from vsfs_cli.align.grid import to_grid
    from vsfs_cli.model.signals import GRID_PERIOD_NS

    return to_grid(handed_over.pop(), channels.time_source, period_ns=GRID_PERIOD_NS,
                   max_gap_s=channels.max_gap, channels=channels, ft_sensor_height=ft_sensor_height,
                   kinematics=kinematics)  # fmt: skip


def _analyze_signals(sig: Signals, robot: RobotParams, filt: FilterParams, detect: DetectParams) -> Analysis:
    from vsfs_cli.core.pipeline import analyze_signals

    return analyze_signals(sig, robot, filt, detect)


# --- what the stages find worth a warning, or too little to analyse -------------------------------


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


def unique(items: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(items))
