"""The one Protocol every format implements, and format detection.

A reader opens a log once (`Opener`), lists its channels (`topics`) and decodes only the channels
chosen for the roles (`read`); a recording cut off mid-write is read as far as it goes (`salvage`).
Mapping topics to roles is not the reader's business (mapping.py).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Protocol

from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import RawLog, Salvage, TopicInfo
from vsfs_cli.model.window import LogWindow


class OpenLog(Protocol):
    """An opened log. Cheap to create; `read` does the work."""

    def topics(self) -> list[TopicInfo]:
        """Every channel with type, message count and log-time span; role and reason left empty."""
        ...

    def read(self, mapping: Mapping[str, str], window: LogWindow | None = None) -> RawLog:
        """Decode the channels in mapping (role -> topic) into a RawLog keyed by role. With a window,
        chunks (rows) wholly outside it may be skipped; what is kept is cut to it by `read_log`."""
        ...

    def salvage(self) -> Salvage | None:
        """What was recovered if the log is a cut-off recording read without its index, summary or
        metadata (known after `topics` or `read`); None for an intact log."""
        ...

    def close(self) -> None: ...


# (path, channel params) -> an opened log. Raises InputError if the file cannot be opened.
Opener = Callable[[Path, ChannelParams], OpenLog]

# The first bytes of each binary log format: the one list (detect_format, and the output checks that
# no output replaces a log: recording_format)
LOG_MAGIC = {
    b"\x89MCAP0\r\n": "mcap",
    b"#ROSBAG V2.0": "rosbag1",
    b"SQLite format 3\x00": "rosbag2",
}
_SUFFIX = {".mcap": "mcap", ".csv": "csv", ".bag": "rosbag1", ".db3": "rosbag2"}


def detect_format(path: Path) -> str:
    """'mcap', 'csv', 'rosbag1' or 'rosbag2', from the suffix, a bag directory's metadata.yaml,
    or the first bytes of the file. InputError if the path does not exist or the format is unknown.
    """
    if not path.exists():
        raise InputError(f"{path}: no such file or directory")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag2"
        if any(p.suffix in (".db3", ".mcap") for p in path.iterdir()):
            return "rosbag2"  # its metadata.yaml was never written: read from the storage files
        raise InputError(
            f"{path}: a directory without metadata.yaml or .db3/.mcap storage files is not a ROS 2 bag;"
            " give a log file"
        )
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] in _SUFFIX:
        return _SUFFIX[suffixes[-1]]
    if len(suffixes) >= 2 and suffixes[-2] == ".csv" and suffixes[-1] in (".gz", ".bz2", ".xz", ".zst"):
        return "csv"
    try:
        with path.open("rb") as f:
            head = f.read(64)
    except OSError as err:
        raise InputError(f"{path}: cannot read: {err.strerror}") from err
    fmt = recording_format(head)
    if fmt is not None:
        return fmt
    first_line = head.split(b"\n", 1)[0]
    if b"," in first_line and (b"time_s" in first_line or b"stamp_ns" in first_line):
        return "csv"
    raise InputError(f"{path}: unknown log format; give a .mcap, .bag, .csv file or a ROS 2 bag directory")


def recording_format(head: bytes) -> str | None:
    """'mcap', 'rosbag1' or 'rosbag2' if a file's first bytes are those of a binary log, else None."""
    return next((fmt for magic, fmt in LOG_MAGIC.items() if head.startswith(magic)), None)


def mcap_library(head: bytes) -> str | None:
    """The `library` of an MCAP's Header record (the first record) from the file's first bytes, read
    by mcap's own stream reader; None if they do not hold it."""
    import io

    from mcap.exceptions import McapError
    from mcap.records import Header
    from mcap.stream_reader import StreamReader

    try:
        record = next(iter(StreamReader(io.BytesIO(head)).records), None)
    except (McapError, EOFError, ValueError, IndexError, UnicodeDecodeError):
        return None
    return record.library if isinstance(record, Header) else None
