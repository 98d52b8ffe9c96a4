"""The one seam between `vsfs batch` and the analysis: `analyze_one(log, out_dir, settings) -> dict`.

Everything batch.py and check.py know about an analysis goes through here, so they stay independent of
the internals of api.py and engine.py. The dict holds the result columns of the batch table
(batch.RESULT_KEYS),
`outputs` (the files written) and `extra` (facts kept in the stamp for `vsfs check`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

# What an analysis imports on first use (about 1 s). Local workers are forked from a server that has
# imported these once (pool.py), so a worker's first log costs no more than its others. A name that
# is missing is skipped.
PRELOAD = (
    "numpy", "pandas", "mcap.reader", "vsfs_cli.batch.tasks",
    "vsfs_cli.api", "vsfs_cli.engine", "vsfs_cli.readers", "vsfs_cli.align.grid", "vsfs_cli.core.pipeline",
    "vsfs_cli.writers.csv_writer", "vsfs_cli.writers.summary",
)  # fmt: skip


@dataclass(frozen=True)
class TaskSettings:
    """What the analysis of one log is given: its config file and the flags laid over it."""

    config_file: Path | None
    explicit: bool  # config_file is --config, else the discovered one (which may yield to metadata)
    overrides: dict[str, dict[str, Any]]  # TOML tables: robot, detect, channels (the window)
    formats: tuple[str, ...]


def analyze_one(log: Path, out_dir: Path, settings: TaskSettings) -> dict[str, Any]:
    import numpy as np

    from vsfs_cli.api import AnalyzeOptions, analyze_log
    from vsfs_cli.config.loading import Overrides

    robot = settings.overrides.get("robot", {})
    detect = settings.overrides.get("detect", {})
    window = settings.overrides.get("channels", {})
    options = AnalyzeOptions(
        out_dir=out_dir,
        formats=settings.formats,
        config_path=settings.config_file if settings.explicit else None,
        overrides=Overrides(
            mass=robot.get("mass"),
            com_height=robot.get("com_height"),
            slip_threshold=detect.get("slip_threshold"),
            min_slip_duration=detect.get("min_slip_duration"),
            start=window.get("start"),
            end=window.get("end"),
        ),
        # discovery finds the file batch found (and ranks it); a file batch found in its working
        # directory is found there again, whatever a (Dask) worker's own working directory is
        cwd=settings.config_file.parent if settings.config_file is not None else log.parent,
    )
    result = analyze_log(log, options)
    legs = result.summary["legs"]
    slipping = np.asarray(result.analysis.estimate.slipping, dtype=bool)
    fraction = float(slipping.any(axis=1).mean()) if slipping.size else 0.0
    return {
        "duration_s": result.summary["duration_s"],
        "events_left": legs["left"]["events"],
        "events_right": legs["right"]["events"],
        # the largest peak of the leg's slip events; 0.0 when it had none
        "peak_slip_left_n": legs["left"]["peak_slip_n"] or 0.0,
        "peak_slip_right_n": legs["right"]["peak_slip_n"] or 0.0,
        "slip_time_fraction": fraction,
        "warnings": list(result.warnings),
        "outputs": [*result.outputs, *result.kept],
        # the summary's "salvage" (null if intact), for the allow_salvaged rule
        "extra": {"channels": _channels(log, result), "salvage": result.summary["salvage"]},
    }


def _channels(log: Path, result: Any) -> dict[str, str]:
    """role -> channel that fed it, for the `required_channels` rule. Opens the log's index once more."""
    from vsfs_cli.readers import inspect

    return dict(inspect(log, result.config.channels).roles)
