"""Reading logs: one module per format behind `base.OpenLog`, chosen from the `READERS` dict.

The engine calls `inspect` (what is in a log and how it maps) and `read_log` (the mapped channels).
Formats: MCAP, ROS 1 .bag, ROS 2 bag directories and bare .db3 files, CSV. Adding one is one module
and one `READERS` entry. A reader module is imported when a log of its format is opened: rosbags'
rosbag2 package alone takes ~0.1 s to import, which an MCAP or CSV log need not pay.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from contextlib import closing, contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

from vsfs_cli.errors import ConfigError, InputError, VsfsError
from vsfs_cli.model.meter import ReadMeter
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import Channel, RawLog, Salvage, TopicInfo
from vsfs_cli.model.window import LogWindow, Window
from vsfs_cli.readers.base import Opener, OpenLog, detect_format
from vsfs_cli.readers.channels import TF_ROLES
from vsfs_cli.readers.mapping import ChannelMap, plan_mapping
from vsfs_cli.readers.metering import metered

if TYPE_CHECKING:
    import pandas as pd

    from vsfs_cli.readers.urdf import Urdf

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
    "read_frame",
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
    kinematics: str = ""  # where the base -> foot kinematics would come from, and why (kinematics_source)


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
    from vsfs_cli.readers.kinematics_source import describe

    with _only_input_errors(path), closing(open_log(path, channels)) as log:
        plan = plan_mapping(log.topics(), channels, str(path))
        salvage = log.salvage()
        tf_only = {r: t for r, t in plan.roles.items() if r in TF_ROLES}
        kinematics = describe(plan.roles, channels, lambda: log.read(tf_only))
    fmt = detect_format(Path(path))
    return Inspection(str(path), fmt, plan.topics, plan.roles, plan.problems, salvage, kinematics)


def inventory(path: str | Path, channels: ChannelParams) -> list[TopicInfo]:
    """Every topic/channel with type, count, span, and the role it was mapped to or why not."""
    return list(inspect(path, channels).topics)


def read_log(path: str | Path, channels: ChannelParams, meter: ReadMeter | None = None) -> RawLog:
    """Decode the channels of the roles (flags, then auto-mapping). InputError on any mapping problem.
    `meter`, if given, counts the bytes read as the reader reads them (for a progress display).

    With a time window (`channels.start` / `end`) the readers skip the chunks outside it and every
    channel is then cut to it exactly; TF topics are read whole (a static transform is published
    once, often before the window). ConfigError if the window holds none of a mapped channel."""
    from vsfs_cli.readers.kinematics_source import find_urdf, roots

    with metered(meter, Path(path)), _only_input_errors(path):
        with closing(open_log(path, channels)) as log:
            urdf = find_urdf(log, channels, str(path))
            if urdf is None:
                return _read_mapped(log, channels, str(path))
        # joints and a URDF: TF's edges above the URDF's root are kept too (odom -> base_link)
        wider = replace(channels, keep_frames=(*channels.keep_frames, *roots(urdf[0])))
        with closing(open_log(path, wider)) as log:
            return _read_mapped(log, wider, str(path), urdf)


def read_frame(frame: pd.DataFrame, channels: ChannelParams, name: str = "frame") -> RawLog:
    """`read_log` for a pandas DataFrame in the CSV input layout (README, Inputs), or another one
    through `channels.columns`; `name` stands for the file name in messages."""
    from vsfs_cli.readers.csv_reader import CsvLog

    with _only_input_errors(name), closing(CsvLog(Path(name), channels, frame=frame)) as log:
        return _read_mapped(log, channels, name)


def _read_mapped(
    log: OpenLog, channels: ChannelParams, path: str, urdf: tuple[Urdf, str] | None = None
) -> RawLog:
    from vsfs_cli.readers.kinematics_source import attach, first_read

    window = channels.window()
    topics = log.topics()
    mapping = plan_mapping(topics, channels, path).require()
    first = first_read(mapping, urdf is not None)
    if window.whole:
        return attach(log, log.read(first), mapping, channels, path, None, urdf)
    on_log = resolve_window(window, topics, first, path)
    raw = attach(log, log.read(first, on_log), mapping, channels, path, on_log, urdf)
    return cut_to_window(raw, on_log, window, path)


def resolve_window(
    window: Window, topics: list[TopicInfo], mapping: Mapping[str, str], path: str
) -> LogWindow:
    """The window on this log (relative bounds from its first message); ConfigError when it misses the
    log or one of the mapped channels."""
    counted = [t for t in topics if t.count > 0] or topics
    if not counted:
        raise InputError(f"{path}: the log has no messages")
    on_log = window.resolve(min(t.start_ns for t in counted), max(t.end_ns for t in counted), path)
    spans = {t.topic: t for t in topics}
    for role, topic in mapping.items():
        info = spans.get(topic)
        if role in TF_ROLES or info is None or info.count == 0:
            continue
        if not on_log.overlaps(info.start_ns, info.end_ns):
            lo, hi = ((t - on_log.start_ns) / 1e9 for t in (info.start_ns, info.end_ns))
            raise ConfigError(
                f"{path}: topic {topic!r} ({role}) has no messages in {window.describe()} (it spans"
                f" {lo:+.3f} to {hi:+.3f} s from the window's start); choose a window where every"
                " channel has data"
            )
    return on_log


def cut_to_window(raw: RawLog, on_log: LogWindow, window: Window, path: str) -> RawLog:
    """Every channel cut to the window exactly (readers skip whole chunks; a chunk can straddle an end)."""
    out: dict[str, Channel] = {}
    for role, ch in raw.channels.items():
        keep = on_log.mask(ch.log_ns)
        if not keep.any():
            raise ConfigError(
                f"{path}: topic {ch.topic!r} ({role}) has no messages in {window.describe()};"
                " choose a window where every channel has data"
            )
        if keep.all():
            out[role] = ch
            continue
        fields = {k: v[keep] for k, v in ch.fields.items()}
        out[role] = replace(ch, header_ns=ch.header_ns[keep], log_ns=ch.log_ns[keep], fields=fields)
    return replace(raw, channels=out)
