"""Reading logs: one module per format behind `base.OpenLog`, chosen from the `READERS` dict.

The CLI calls `inventory` (what is in a log and how it maps) and `read_log` (the mapped channels).
Formats: MCAP, ROS 1 .bag, ROS 2 bag directories and bare .db3 files, CSV. Adding one is one module
and one `READERS` entry. A reader module is imported when a log of its format is opened: rosbags'
rosbag2 package alone takes ~0.1 s to import, which an MCAP or CSV log need not pay.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from contextlib import closing, contextmanager
from dataclasses import dataclass
from pathlib import Path

from vsfs_cli.errors import InputError, VsfsError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import RawLog, Salvage, TopicInfo
from vsfs_cli.readers.base import Opener, OpenLog, detect_format
from vsfs_cli.readers.mapping import ChannelMap, plan_mapping

# format -> "module:opener"
READERS: dict[str, str] = {
    "mcap": "vsfs_cli.readers.mcap_reader:open_mcap",
    "csv": "vsfs_cli.readers.csv_reader:open_csv",
    "rosbag1": "vsfs_cli.readers.rosbag1_reader:open_rosbag1",
    "rosbag2": "vsfs_cli.readers.rosbag2_reader:open_rosbag2",
}

__all__ = [
    "READERS",
    "ChannelMap",
    "Inspection",
    "OpenLog",
    "detect_format",
    "inspect",
    "inventory",
    "open_log",
    "read_log",
]


def open_log(path: str | Path, channels: ChannelParams) -> OpenLog:
    """Open a log with the reader of its format. InputError if the format is unknown or unsupported."""
    path = Path(path)
    fmt = detect_format(path)
    entry = READERS.get(fmt)
    if entry is None:
        raise InputError(f"{path}: no reader for format {fmt!r}")
    module, name = entry.split(":")
    opener: Opener = getattr(importlib.import_module(module), name)
    return opener(path, channels)


@dataclass(frozen=True)
class Inspection:
    """What `vsfs info` shows: the format, every topic annotated with its role or why not, and the
    problems that would stop `read_log` (empty when the log can be analysed)."""

    path: str
    format: str
    topics: tuple[TopicInfo, ...]
    roles: dict[str, str]
    problems: tuple[str, ...]
    salvage: Salvage | None = None  # the log is a cut-off recording: what of it could be read


@contextmanager
def _only_input_errors(path: str | Path) -> Iterator[None]:
    """The readers' boundary: whatever a parser library raises on damaged bytes (rosbags, sqlite3,
    zstd, pandas ... raise many types) leaves as InputError; VsfsError passes unchanged."""
    try:
        yield
    except VsfsError:
        raise
    except MemoryError as err:
        raise InputError(f"{path}: too large or damaged: reading it ran out of memory") from err
    except Exception as err:
        raise InputError(
            f"{path}: cannot read the log ({type(err).__name__}: {err}); the file looks damaged"
            " (if it is not, rerun with --debug and report the traceback)"
        ) from err


def inspect(path: str | Path, channels: ChannelParams) -> Inspection:
    """Inventory plus mapping outcome, without decoding any message. Raises only if the file
    cannot be opened at all."""
    with _only_input_errors(path), closing(open_log(path, channels)) as log:
        plan = plan_mapping(log.topics(), channels, str(path))
        salvage = log.salvage()
    fmt = detect_format(Path(path))
    return Inspection(str(path), fmt, plan.topics, plan.roles, plan.problems, salvage)


def inventory(path: str | Path, channels: ChannelParams) -> list[TopicInfo]:
    """Every topic/channel with type, count, span, and the role it was mapped to or why not."""
    return list(inspect(path, channels).topics)


def read_log(path: str | Path, channels: ChannelParams) -> RawLog:
    """Decode the channels of the roles (flags, then auto-mapping). InputError on any mapping problem."""
    with _only_input_errors(path), closing(open_log(path, channels)) as log:
        mapping = plan_mapping(log.topics(), channels, str(path)).require()
        return log.read(mapping)
