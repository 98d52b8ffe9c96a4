"""The record of one analysis, written last beside its outputs: `<name>.vsfs-run.json`.

It names the input's content hash, the hash of the effective configuration, every output with its
size, and the run's facts (a batch table's row). `vsfs analyze`, `vsfs view`, `vsfs batch` and `vsfs
check` use it, the one record, to tell outputs of this input and configuration from stale ones
(removed, or reused by view, or a log a batch skips: engine/record.py).
A run writes its files into a staging folder (engine/write.py); the record is removed just
before they are renamed into place and written after them, so a run interrupted there (a kill: Ctrl-C
waits for the renames) leaves no record, and its outputs count as stale.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vsfs_cli.writers.atomic import atomic_write

RECORD_SUFFIX = ".vsfs-run.json"
RECORD_FORMAT = 1
_CHUNK = 1 << 20


def content_hash(log: Path, stop: Callable[[], bool] | None = None) -> str:
    """sha256 over the log's bytes; for a bag directory, over every file in it (name and bytes, sorted).
    `stop`: asked between chunks; True ends the hashing early (the result is then meaningless)."""
    digest = hashlib.sha256()
    files = sorted(p for p in log.rglob("*") if p.is_file()) if log.is_dir() else [log]
    for path in files:
        if log.is_dir():
            digest.update(path.relative_to(log).as_posix().encode() + b"\0")
        with path.open("rb") as fh:
            while chunk := fh.read(_CHUNK):
                digest.update(chunk)
                if stop is not None and stop():
                    return ""
    return digest.hexdigest()


def config_hash(effective: dict[str, Any]) -> str:
    """Hash of a JSON-able configuration, independent of key order."""
    text = json.dumps(effective, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def record_path(out_dir: Path, stem: str) -> Path:
    return out_dir / f"{stem}{RECORD_SUFFIX}"


def write_text_atomic(path: Path, text: str) -> None:
    """Write via a temporary file beside `path`, then rename: never a half file."""
    with atomic_write(path) as fh:
        fh.write(text)


def read_record(out_dir: Path, stem: str) -> dict[str, Any] | None:
    """The record of the last run that wrote outputs of this name, or None (none, unreadable, old)."""
    try:
        record = json.loads(record_path(out_dir, stem).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("format") != RECORD_FORMAT:
        return None
    outputs = record.get("outputs")
    return record if isinstance(outputs, dict) else None


def write_record(out_dir: Path, stem: str, record: dict[str, Any], outputs: list[Path]) -> Path:
    """Write `record` with the format and every output's current size."""
    full = {**record, "format": RECORD_FORMAT, "outputs": {p.name: p.stat().st_size for p in sorted(outputs)}}
    path = record_path(out_dir, stem)
    write_text_atomic(path, json.dumps(full, indent=1, sort_keys=True) + "\n")
    return path


def intact_outputs(record: dict[str, Any], out_dir: Path) -> list[Path] | None:
    """The outputs a record names, if every one is still there at its recorded size; else None."""
    outputs = record.get("outputs")
    if not isinstance(outputs, dict) or not outputs:
        return None
    found = []
    for name, size in outputs.items():
        path = out_dir / name
        try:
            if path.stat().st_size != size:
                return None
        except OSError:
            return None
        found.append(path)
    return found


def same_run(record: dict[str, Any] | None, input_hash: str, cfg_hash: str) -> bool:
    """Whether a record is of this input and this effective configuration."""
    return (
        record is not None
        and record.get("input_sha256") == input_hash
        and record.get("config_sha256") == cfg_hash
    )
