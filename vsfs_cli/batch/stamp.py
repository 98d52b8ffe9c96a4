"""Up-to-date records for batch results: one small stamp per log, written last, beside its outputs.

A stamp names the input's content hash, the hash of the effective configuration, the outputs with
their sizes, and the result row. A log is up to date when its stamp exists, both hashes match and every
output it names is still there at the recorded size. Because the stamp is renamed into place only
after every output is, an interrupted run leaves either no stamp or a stale one: the log is redone.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from vsfs_cli.writers.stamp import config_hash, content_hash, write_text_atomic

# The hashes are those of every analysis' own record (writers/stamp.py).
__all__ = [
    "config_hash", "content_hash", "read_fresh_stamp", "stamp_path", "write_stamp", "write_text_atomic",
]  # fmt: skip

STAMP_SUFFIX = ".vsfs-stamp.json"
STAMP_FORMAT = 1


def stamp_path(out_dir: Path, stem: str) -> Path:
    return out_dir / f"{stem}{STAMP_SUFFIX}"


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
