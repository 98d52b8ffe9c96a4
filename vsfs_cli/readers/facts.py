"""What `vsfs info` says about a log's container before its channels: compression and metadata.

Cheap facts only (an MCAP's summary section and metadata records, a ROS 2 bag's metadata.yaml);
anything unreadable is left out rather than guessed.
"""

from __future__ import annotations

import re
from pathlib import Path

from vsfs_cli.readers.base import detect_format


def container_facts(path: Path) -> tuple[str, dict[str, str]]:
    """(compression, metadata) of a log: "zstd", "lz4", "none", "" if unknown; metadata key -> value."""
    fmt = detect_format(path)
    if fmt == "mcap":
        return _mcap_facts(path)
    if fmt == "rosbag2" and path.is_dir():
        return _rosbag2_compression(path), {}
    if fmt == "csv":
        return "none", {}
    return "", {}


def _mcap_facts(path: Path) -> tuple[str, dict[str, str]]:
    from mcap.reader import make_reader

    from vsfs_cli.readers.mcap_reader import _flatten

    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            kinds = sorted({c.compression or "none" for c in summary.chunk_indexes}) if summary else []
            metadata = _flatten(list(reader.iter_metadata()))
    except Exception:  # a damaged file: info still lists what the channel scan found
        return "", {}
    return ",".join(kinds) or "none", metadata


def _rosbag2_compression(path: Path) -> str:
    try:
        text = (path / "metadata.yaml").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    found = re.search(r"^\s*compression_format:\s*['\"]?([\w-]*)", text, re.MULTILINE)
    mode = re.search(r"^\s*compression_mode:\s*['\"]?([\w-]*)", text, re.MULTILINE)
    name = found.group(1) if found and found.group(1) else "none"
    return f"{name} ({mode.group(1).lower()})" if name != "none" and mode and mode.group(1) else name
