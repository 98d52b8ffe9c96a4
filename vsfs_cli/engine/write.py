"""The write stage: the plan's files, the events table and `<stem>.summary.json`, then the one run
record (`<stem>.vsfs-run.json`, writers/stamp.py), which `vsfs analyze`, `vsfs view` and `vsfs batch`
all read to tell a fresh run from a stale one (record.py)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vsfs_cli.config.loading import Config, as_dict
from vsfs_cli.engine.compute import Computed, OnPhase, unique
from vsfs_cli.engine.configure import config_fingerprint
from vsfs_cli.engine.outputs import Plan, unwritable
from vsfs_cli.errors import ConfigError
from vsfs_cli.model.params import RobotParams
from vsfs_cli.writers import FORMATS, OutputJob, writer_module
from vsfs_cli.writers.atomic import interrupts_deferred, remove_dead_staging, staging_dir
from vsfs_cli.writers.base import timeline_name
from vsfs_cli.writers.csv_writer import OUTPUTS as CSV_OUTPUTS
from vsfs_cli.writers.csv_writer import write_events_csv
from vsfs_cli.writers.stamp import read_record, record_path, same_run, write_record
from vsfs_cli.writers.summary import SUFFIX as SUMMARY_SUFFIX
from vsfs_cli.writers.summary import build_summary, write_summary


@dataclass(frozen=True)
class Written:
    """What `write_outputs` did: the summary, the files this run wrote (the summary last), the files of
    an earlier run of the same input and configuration it kept, and the warnings."""

    summary: dict[str, Any]
    files: list[Path]
    kept: list[Path]
    warnings: tuple[str, ...]
    facts: dict[str, Any]  # run_facts: what the run record keeps for a batch


def write_outputs(c: Computed, plan: Plan, *, on_phase: OnPhase | None = None) -> Written:
    """Write the plan's files into its folder, then the run record. The files are written into a
    hidden folder there first and renamed into place at the end, with Ctrl-C held back meanwhile: a
    run that fails or is interrupted changes nothing in out_dir (and leaves no out_dir it made), one
    that ends has all its files there. A run killed outright leaves its hidden folder: the next run
    into out_dir removes it once that run is certainly dead (writers.atomic.remove_dead_staging)."""
    out_dir, stem, names = plan.out_dir, plan.stem, plan.formats
    if plan.include_input and "mcap" in names and c.raw is None and not _is_mcap(c):
        raise ConfigError("--mcap-include-input needs the input's channels: analyse with include_input=True")
    fingerprint = (c.input_sha256, config_fingerprint(c.config, plan.compression, plan.include_input))
    made: list[Path] = []
    try:
        made = _make_dirs(out_dir)
        remove_dead_staging(out_dir)  # what runs killed outright (SIGKILL, power loss) left there
        with staging_dir(out_dir, stem) as tmp:
            job = output_job(c, tmp, compression=plan.compression, include_input=plan.include_input)
            staged: list[Path] = []
            for name in names:
                if on_phase is not None:
                    on_phase(f"writing {name}")
                staged.extend(writer_module(name).write(job))
            if "csv" not in names:
                staged.append(write_events_csv(tmp / f"{stem}{CSV_OUTPUTS[1]}", c.analysis))
            with interrupts_deferred():
                return _commit(c, out_dir, staged, fingerprint)
    except BaseException as err:
        _remove_empty(made)
        if isinstance(err, OSError):
            raise unwritable(out_dir, err) from err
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
    warnings = unique([*c.warnings, *stale_warnings])
    summary_path = out_dir / f"{stem}{SUMMARY_SUFFIX}"
    summary = summary_of(c, [*written, *kept, summary_path], warnings)
    write_summary(summary_path, summary)
    facts = run_facts(c, summary)
    record = {"log": str(c.log_path), "input_sha256": fingerprint[0], "config_sha256": fingerprint[1],
              "facts": facts}  # fmt: skip
    write_record(out_dir, stem, record, [*written, *kept, summary_path])
    return Written(summary, [*written, summary_path], kept, tuple(warnings), facts)


def run_facts(c: Computed, summary: dict[str, Any]) -> dict[str, Any]:
    """What a batch's table and `vsfs check`'s rules need of a run, kept in its record so that an up
    to date log is judged without being read again."""
    legs = summary["legs"]
    slipping = np.asarray(c.analysis.estimate.slipping, dtype=bool)
    return {
        "duration_s": summary["duration_s"],
        "events_left": legs["left"]["events"],
        "events_right": legs["right"]["events"],
        # the largest peak of the leg's slip events; 0.0 when it had none
        "peak_slip_left_n": legs["left"]["peak_slip_n"] or 0.0,
        "peak_slip_right_n": legs["right"]["peak_slip_n"] or 0.0,
        "slip_time_fraction": float(slipping.any(axis=1).mean()) if slipping.size else 0.0,
        "warnings": list(summary["warnings"]),
        "channels": dict(c.topics),  # role -> the channel that fed it (the required_channels rule)
        "salvage": summary["salvage"],  # null if intact (the allow_salvaged rule)
    }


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
        kinematics_source=c.kinematics_source,
        tf_lag=c.signals.tf_lag,
        kinematic_gaps=c.signals.kinematic_gaps,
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
    for path in all_outputs(out_dir, stem):
        if path.name not in rewritten and path.name not in recorded and path.is_file():
            warnings.append(
                f"{path} is not from this run (no record of it); remove it or rerun with its --format"
            )
    return kept, warnings


def all_outputs(out_dir: Path, stem: str) -> list[Path]:
    """Every file any format could write under this name."""
    suffixes = {s for name in FORMATS for s in writer_module(name).OUTPUTS}
    return [out_dir / f"{stem}{suffix}" for suffix in sorted(suffixes)]
