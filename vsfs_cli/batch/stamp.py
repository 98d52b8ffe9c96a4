"""Up-to-date records for batch results: one small stamp per log, written last, beside its outputs.

A stamp names the input's content hash, the hash of the effective configuration, the outputs with
their sizes, and the result row. A log is up to date when its stamp exists, both hashes match and every
output it names is still there at the recorded size. Because the stamp is renamed into place only
after every output is, an interrupted run leaves either no stamp or a stale one: the log is redone.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

STAMP_SUFFIX = ".vsfs-stamp.json"
STAMP_FORMAT = 1
_CHUNK = 1 << 20


def content_hash(log: Path) -> str:
    """sha256 over the log's bytes; for a bag directory, over every file in it (name and bytes, sorted)."""
    digest = hashlib.sha256()
    files = sorted(p for p in log.rglob("*") if p.is_file()) if log.is_dir() else [log]
    for path in files:
        if log.is_dir():
            digest.update(path.relative_to(log).as_posix().encode() + b"\0")
        with path.open("rb") as fh:
            while chunk := fh.read(_CHUNK):
                digest.update(chunk)
    return digest.hexdigest()


def config_hash(effective: dict[str, Any]) -> str:
    """Hash of a JSON-able configuration, independent of key order."""
    text = json.dumps(effective, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def stamp_path(out_dir: Path, stem: str) -> Path:
    return out_dir / f"{stem}{STAMP_SUFFIX}"


def write_text_atomic(path: Path, text: str) -> None:
    """Write via a temporary file beside `path`, then rename (writers.atomic): never a half file."""
    from vsfs_cli.writers.atomic import atomic_write

    with atomic_write(path) as fh:
        fh.write(text)


def write_stamp(
    out_dir: Path, stem: str, input_hash: str, cfg_hash: str, outputs: list[Path], row: dict[str, Any]
) -> Path:
    record = {
        "format": STAMP_FORMAT,
        "input_sha256": input_hash,
        "config_sha256": cfg_hash,
        "outputs": {p.name: p.stat().st_size for p in sorted(outputs)},
        "row": row,
    }
    path = stamp_path(out_dir, stem)
    write_text_atomic(path, json.dumps(record, indent=1, sort_keys=True) + "\n")
    return path


def read_fresh_stamp(out_dir: Path, stem: str, input_hash: str, cfg_hash: str) -> dict[str, Any] | None:
    """The stored result row if the outputs are up to date for this input and configuration, else None."""
    path = stamp_path(out_dir, stem)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("format") != STAMP_FORMAT:
        return None
    if record.get("input_sha256") != input_hash or record.get("config_sha256") != cfg_hash:
        return None
    outputs = record.get("outputs")
    if not isinstance(outputs, dict) or not outputs:
        return None
    for name, size in outputs.items():
        try:
            if (out_dir / name).stat().st_size != size:
                return None
        except OSError:
            return None
    row = record.get("row")
    return row if isinstance(row, dict) else None
