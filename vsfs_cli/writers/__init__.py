"""Output writers: one module per format, chosen from a plain dict.

A format module implements `base.Writer`: `OUTPUTS` (the file-name suffixes it writes after the log's
stem) and `write(job: OutputJob) -> list[Path]`; the rrd one also `base.RecordingWriter.log_into`.
Modules are imported only when their format is used, so a format whose optional dependency is missing
fails only when asked for. The summary JSON is written
for every analysis, whatever the formats (see `summary.py`).
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, cast

from vsfs_cli.config.discover import output_name
from vsfs_cli.errors import ConfigError
from vsfs_cli.writers.base import OutputJob, RecordingWriter, Writer

__all__ = [
    "DEFAULT_FORMATS",
    "FORMATS",
    "MCAP_COMPRESSIONS",
    "OutputJob",
    "RecordingWriter",
    "Writer",
    "output_stem",
    "parse_formats",
    "planned_outputs",
    "recording_writer",
    "safe_name",
    "writer_module",
]


# format name -> module
FORMATS: dict[str, str] = {
    "csv": "vsfs_cli.writers.csv_writer",
    "mcap": "vsfs_cli.writers.mcap_writer",
    "rrd": "vsfs_cli.writers.rerun_writer",
    "png": "vsfs_cli.writers.png_writer",
    "parquet": "vsfs_cli.writers.parquet_writer",
    "foxglove": "vsfs_cli.writers.foxglove_writer",
    "plotjuggler": "vsfs_cli.writers.plotjuggler_writer",
}
# formats that describe another format's file of the same run (a viewer layout names the MCAP's topics)
REQUIRES: dict[str, tuple[str, ...]] = {"foxglove": ("mcap",), "plotjuggler": ("mcap",)}
RECORDING_FORMAT = "rrd"  # the one format that can also log into a live recording (RecordingWriter)
DEFAULT_FORMATS: tuple[str, ...] = ("csv", "mcap", "rrd")
MCAP_COMPRESSIONS: tuple[str, ...] = ("zstd", "lz4", "none")


def output_stem(log: Path | str) -> str:
    """The name of a log's outputs (config.discover.output_name: README, "Output names"), made safe."""
    return safe_name(output_name(Path(log)))


_UNSAFE = re.compile(r'[\x00-\x1f\x7f/\\<>:"|?*]+')
_MAX_NAME_BYTES = 200  # leaves room for the longest suffix within NAME_MAX (255)


def safe_name(name: str) -> str:
    """`name` as one harmless file-name component: separators, control and Windows-reserved characters
    become "_", leading dots and spaces go (no `..`, no hidden files), at most 200 bytes; "log" if
    nothing is left. Everything built from log or topic names goes through here, so no output can
    land outside --out."""
    clean = _UNSAFE.sub("_", name).lstrip(". ").rstrip(" ")
    encoded = clean.encode("utf-8", "replace")
    if len(encoded) > _MAX_NAME_BYTES:
        clean = encoded[:_MAX_NAME_BYTES].decode("utf-8", "ignore")
    return clean or "log"


def parse_formats(spec: str | Iterable[str]) -> tuple[str, ...]:
    """'csv,mcap' (or repeated values) -> ('csv', 'mcap'), validated; ConfigError lists the available."""
    items = [spec] if isinstance(spec, str) else list(spec)
    names: list[str] = []
    for item in items:
        for name in item.split(","):
            name = name.strip().lower()
            if name and name not in names:
                names.append(name)
    if not names:
        raise ConfigError("--format is empty; choose from " + ", ".join(FORMATS))
    for name in names:
        if name not in FORMATS:
            raise ConfigError(
                f"unknown or unavailable output format {name!r}; available: " + ", ".join(FORMATS)
            )
        missing = [need for need in REQUIRES.get(name, ()) if need not in names]
        if missing:
            raise ConfigError(
                f"--format {name} describes the {missing[0]} output of the same run; add it, e.g."
                f" --format {','.join([*names, *missing])}"
            )
    return tuple(names)


if TYPE_CHECKING:
    # mypy checks here that every format module implements Writer (the registry imports them by name,
    # which mypy cannot follow); tests/writers check that this table and FORMATS name the same modules
    from vsfs_cli.writers import (
        csv_writer,
        foxglove_writer,
        mcap_writer,
        parquet_writer,
        plotjuggler_writer,
        png_writer,
        rerun_writer,
    )

    _CHECKED: dict[str, Writer] = {
        "csv": csv_writer,
        "mcap": mcap_writer,
        "rrd": rerun_writer,
        "png": png_writer,
        "parquet": parquet_writer,
        "foxglove": foxglove_writer,
        "plotjuggler": plotjuggler_writer,
    }
    _RECORDING: RecordingWriter = rerun_writer


def writer_module(name: str) -> Writer:
    """The module of a format; ConfigError when it is unknown or its dependencies are missing."""
    if name not in FORMATS:
        raise ConfigError(f"unknown or unavailable output format {name!r}; available: " + ", ".join(FORMATS))
    try:
        return cast(Writer, importlib.import_module(FORMATS[name]))  # checked statically in _CHECKED
    except ModuleNotFoundError as err:
        raise ConfigError(
            f"output format {name!r} needs the Python package {err.name!r}, which is not installed;"
            " install it or choose another --format"
        ) from err


def recording_writer() -> RecordingWriter:
    """The format module that also logs into a live recording (`Result.to_rerun`)."""
    return cast(RecordingWriter, writer_module(RECORDING_FORMAT))  # checked statically in _RECORDING


def planned_outputs(formats: Iterable[str], out_dir: Path, stem: str) -> list[Path]:
    """The files the given formats will write (without the summary)."""
    return [out_dir / f"{stem}{suffix}" for name in formats for suffix in writer_module(name).OUTPUTS]
