"""What a batch needs to know to analyse one log, and the effective configuration it is stamped with.

Robot and detection parameters come from the nearest `vsfs.toml` up the tree from each log, then from
flags (flags win); the log's own metadata outranks the robot values of a file above the log's folder
(config.loading.config_for_log). The effective configuration, hashed into each log's stamp, is that
file's whole content with the flags laid over it, plus the output formats and the package version, so
a change to any of them makes the log out of date.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vsfs_cli.config.discover import in_logs_folder
from vsfs_cli.config.loading import find_config
from vsfs_cli.errors import ConfigError
from vsfs_cli.version import __version__

# What a batch writes per log without --format. Not analyze's default (csv, mcap, rrd): a batch is
# for tables over many logs. One constant for the CLI and the API: the formats are part of the
# stamped configuration, so a default that differed between them would make every log out of date.
BATCH_FORMATS: tuple[str, ...] = ("csv",)


@dataclass(frozen=True)
class BatchSettings:
    """Flags shared by every log of a batch. None: not given on the command line."""

    mass: float | None = None
    com_height: float | None = None
    slip_threshold: float | None = None
    min_slip_duration: float | None = None
    config: Path | None = None  # one file for every log instead of the nearest vsfs.toml
    formats: tuple[str, ...] = BATCH_FORMATS
    start: str | None = None  # --start / --end as given (model/window.py), the same for every log
    end: str | None = None

    def overrides(self) -> dict[str, dict[str, Any]]:
        """The flags given, as TOML tables: {"robot": {...}, "detect": {...}, "channels": {...}}."""
        robot = {k: v for k, v in (("mass", self.mass), ("com_height", self.com_height)) if v is not None}
        detect = {
            k: v
            for k, v in (
                ("slip_threshold", self.slip_threshold),
                ("min_slip_duration", self.min_slip_duration),
            )
            if v is not None
        }
        window = {k: v for k, v in (("start", self.start), ("end", self.end)) if v is not None}
        tables = (("robot", robot), ("detect", detect), ("channels", window))
        return {name: table for name, table in tables if table}


@dataclass(frozen=True)
class LogConfig:
    """The configuration one log is analysed with."""

    config_file: Path | None  # the vsfs.toml that applies, if any
    explicit: bool = False  # config_file is --config (else discovered: ranked against the metadata)
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    effective: dict[str, Any] = field(default_factory=dict)  # file content with the flags laid over it


def load_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as err:
        raise ConfigError(f"{path}: cannot read: {err.strerror}; check the path and permissions") from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML ({err}); fix the file") from err


def resolve(log: Path, settings: BatchSettings, cwd: Path | None = None) -> LogConfig:
    """The configuration for `log`: the explicit --config, else the one discovery rule of every command
    (config.loading.find_config: the nearest vsfs.toml up the tree, else the one in `cwd`), then the
    flags."""
    config_file = find_config(log, settings.config, cwd)
    content = load_toml(config_file) if config_file is not None else {}
    effective: dict[str, Any] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in content.items()}
    overrides = settings.overrides()
    for table, values in overrides.items():
        current = effective.get(table)
        if current is not None and not isinstance(current, dict):
            raise ConfigError(f"{config_file}: `{table}` must be a table like [{table}]; fix the file")
        effective[table] = {**(current or {}), **values}
    effective["_vsfs"] = {"version": __version__, "formats": list(settings.formats)}
    explicit = settings.config is not None
    if config_file is not None and not explicit and not in_logs_folder(log, config_file):
        effective["_vsfs"]["below_metadata"] = True  # the same file beside the log would rank higher
    return LogConfig(config_file=config_file, explicit=explicit, overrides=overrides, effective=effective)
