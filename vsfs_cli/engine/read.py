"""The read stage: the log checked (one file or bag, not a folder of logs), then read by its reader
and hashed at the same time.

The hash (writers/stamp.content_hash, the input half of the run record) runs in a thread beside the
reader, over the same bytes while the reader decodes them: the readers seek and skip (an MCAP's
summary first, then only the chunks of the channels used; sqlite reads its own pages), so the hash
cannot ride on their reads, but it no longer waits for a whole extra read of the log before the
reader starts (hashlib releases the GIL, the OS cache serves the second look at each block).
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING

from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.meter import ReadMeter
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.writers.stamp import content_hash

if TYPE_CHECKING:
    from vsfs_cli.model.signals import RawLog


def read_and_hash(
    log: Path, channels: ChannelParams, meter: ReadMeter | None = None, input_sha256: str | None = None
) -> tuple[RawLog, str]:
    """The log's channels and its content hash; `input_sha256`: the hash, known already (batch hashed
    the log to see whether it is up to date), so the log is hashed once."""
    if input_sha256 is not None:
        return _read_log(log, channels, meter), input_sha256
    stop = threading.Event()
    with ThreadPoolExecutor(1, thread_name_prefix="vsfs-hash") as pool:
        digest = pool.submit(content_hash, log, stop.is_set)
        try:
            raw = _read_log(log, channels, meter)
        except BaseException:
            stop.set()  # a log that cannot be read needs no hash: do not wait for one
            raise
        return raw, digest.result()


def _read_log(log: Path, channels: ChannelParams, meter: ReadMeter | None = None) -> RawLog:
    """The reader (imported when first used; the seam tests replace)."""
    from vsfs_cli.readers import read_log

    return read_log(log, channels, meter)


def require_log(log: Path) -> None:
    """InputError if the log does not exist; ConfigError for a folder of logs or a bag's storage file."""
    if not log.exists():
        raise InputError(f"log {log} not found; check the path")
    if log.is_dir() and not (log / "metadata.yaml").is_file():
        files = [p for p in log.iterdir() if p.is_file()]
        mcaps = [p for p in files if p.suffix.lower() == ".mcap"]
        others = [p for p in files if p.suffix.lower() in (".bag", ".csv")]
        storage = mcaps or [p for p in files if p.suffix.lower() == ".db3"]
        if others or len(mcaps) > 1 or not storage:
            # a bag directory without metadata.yaml (a cut-off recording) has only its storage files
            raise ConfigError(
                f"{log} is a folder, not one log; analyse every log in it with `vsfs batch {log}"
                " --out OUT`, or give one log file"
            )
    if log.is_file() and log.suffix.lower() == ".zstd" and (log.parent / "metadata.yaml").is_file():
        raise ConfigError(
            f"{log} is a compressed storage file of the ROS 2 bag {log.parent}; pass the bag folder:"
            f" vsfs analyze {log.parent}"
        )
