"""Bytes read, counted where the readers read them, for `ReadMeter` (model/meter.py).

`read_log` sets the meter for the reading thread (`metered`); the readers open their files with
`open_read`, whose raw file reports where and how much the OS read (through the buffer, after any
seek), or, where no file object of ours reads (sqlite3 rows, rosbags' own storages), `count` what
they fetched in bytes' worth. A pass over messages already read (`begin`, `advance`) is counted in
messages. Without a meter `open_read` is plain `open(path, "rb")` and `count`
does nothing.
"""

from __future__ import annotations

import io
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

from vsfs_cli.model.meter import ReadMeter

if TYPE_CHECKING:
    from _typeshed import WriteableBuffer

_METER: ContextVar[ReadMeter | None] = ContextVar("vsfs_read_meter", default=None)


@contextmanager
def metered(meter: ReadMeter | None, path: Path) -> Iterator[None]:
    """Count the bytes read of the log at `path` into `meter` (None: count nothing)."""
    if meter is None:
        yield
        return
    meter.total = data_size(path)
    meter.reading = True
    token = _METER.set(meter)
    try:
        yield
    finally:
        _METER.reset(token)
        meter.reading = False


def active() -> bool:
    """Whether a meter counts the reads of this thread."""
    return _METER.get() is not None


# the concrete class: Python 3.11's Path cannot be subclassed itself
if sys.platform == "win32":
    from pathlib import WindowsPath as _ConcretePath
else:
    from pathlib import PosixPath as _ConcretePath


class _MeteredPath(_ConcretePath):
    """A path whose binary `open` is `open_read`: for a library that opens the file itself from the
    path it is given (rosbags' rosbag1 Reader)."""

    def open(self, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
        if mode == "rb" and not args and not kwargs:
            return open_read(self)
        return super().open(mode, *args, **kwargs)


def opened_by_us(path: Path) -> Path:
    """`path`, opened for reading through `open_read` when a meter is set."""
    return _MeteredPath(path) if active() else path


def reading(files: list[Path]) -> None:
    """The reader reads these files (a bag folder's storage files; for a file-compressed bag the
    decompressed copies rosbags makes when it opens it): their bytes are the total."""
    meter = _METER.get()
    if meter is not None and files:
        meter.total = sum(data_size(f) for f in files)


def data_size(path: Path) -> int:
    """The bytes of a log: the file, or every file in a bag folder (until the reader names its data
    files with `reading`)."""
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size


def open_read(path: str | Path, buffering: int = -1) -> BinaryIO:
    """`open(path, "rb", buffering)`, counting the bytes read when a meter is set."""
    meter = _METER.get()
    if meter is None:
        return open(path, "rb", buffering=buffering)
    size = buffering if buffering > 1 else io.DEFAULT_BUFFER_SIZE
    return io.BufferedReader(_CountingFile(path, meter), buffer_size=size)


def begin(phase: str, total: int) -> None:
    """A pass over `total` messages starts ("decoding /tf"), shown once the bytes are read."""
    meter = _METER.get()
    if meter is not None:
        meter.begin(phase, total)


def advance(n: int) -> None:
    """`n` more messages of the current pass are done."""
    meter = _METER.get()
    if meter is not None:
        meter.advance(n)


def count(n: float) -> None:
    """Bytes' worth read where no file position is known, counted when a meter is set."""
    meter = _METER.get()
    if meter is not None:
        meter.add(n)


class _CountingFile(io.FileIO):
    """The raw file under the buffer: every read of the OS passes here (BufferedReader calls
    `readinto`, and `readall` for read(); it never calls the raw `read`)."""

    def __init__(self, path: str | Path, meter: ReadMeter) -> None:
        super().__init__(path, "rb")
        self._meter = meter
        self._key = str(Path(path).resolve())

    def readinto(self, buffer: WriteableBuffer, /) -> int | None:
        at = self.tell()
        n = super().readinto(buffer)
        if n:
            self._meter.read(self._key, at, n)
        return n

    def readall(self) -> bytes:
        at = self.tell()
        data = super().readall()
        self._meter.read(self._key, at, len(data))
        return data
