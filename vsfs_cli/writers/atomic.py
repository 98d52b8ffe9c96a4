"""Atomic file writes: write a temporary file in the target directory, then rename it into place.

A crash or exception leaves no half-written output; an existing file is replaced only on success.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any


@contextlib.contextmanager
def atomic_path(target: Path | str, *, create: bool = True) -> Iterator[Path]:
    """Yield a fresh temporary path beside `target`; on success it replaces `target`, on error it goes.

    For libraries that want a path to write to (mcap, rerun). The file exists (empty) when yielded,
    created with the usual permissions (0666 minus umask), so a writer opening it keeps them.
    `create=False` yields a name only, for writers that refuse an existing path (rosbags' Writer).
    """
    target = Path(target)
    directory = target.parent
    directory.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = directory / f".{target.name}.{secrets.token_hex(4)}.tmp"
        if not create:
            if tmp.exists():  # pragma: no cover - 32 random bits collided
                continue
            break
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue
        os.close(fd)
        break
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


SYNC_PERIOD_S = 0.05  # sync_early: how often what was written so far goes to the disk


@contextlib.contextmanager
def atomic_write(
    target: Path | str, mode: str = "w", *, sync_early: bool = False, **open_kwargs: Any
) -> Iterator[IO[Any]]:
    """Open a temporary file beside `target` for writing; rename it to `target` when the block succeeds.

    `mode` is "w" (text, utf-8, newline="" unless given) or "wb". The data is flushed and fsynced
    before the rename, so after a crash one finds either the old file or the complete new one.
    sync_early (for big files): while the block writes, a thread syncs what it has written so far
    every SYNC_PERIOD_S, so the disk writes while the data is made and the last fsync waits only for
    the rest (a 5-minute log's slip table: 0.02 s instead of 0.1 s).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', not {mode!r}")
    if mode == "w":
        open_kwargs.setdefault("encoding", "utf-8")
        open_kwargs.setdefault("newline", "")
    with atomic_path(target) as tmp, open(tmp, mode, **open_kwargs) as f:
        with _synced_meanwhile(f.fileno()) if sync_early else contextlib.nullcontext():
            yield f
        f.flush()
        os.fsync(f.fileno())


_datasync = getattr(os, "fdatasync", os.fsync)  # the data without the metadata, where the OS can


@contextlib.contextmanager
def _synced_meanwhile(fd: int) -> Iterator[None]:
    """A thread that syncs `fd` every SYNC_PERIOD_S while the block runs (stopped, joined when it
    ends, however it ends); a file system that cannot sync it just ends the thread's work early."""
    stop = threading.Event()

    def sync() -> None:
        while not stop.wait(SYNC_PERIOD_S):
            try:
                _datasync(fd)
            except OSError:
                return

    thread = threading.Thread(target=sync, name="vsfs-sync", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


@contextlib.contextmanager
def staging_dir(target_dir: Path, name: str) -> Iterator[Path]:
    """A fresh hidden folder `.NAME.XXXXXXXX.tmp` in `target_dir` (which must exist), removed with what
    is left in it when the block ends, however it ends. Files written there and renamed into
    `target_dir` at the end appear together (same file system: a rename each), or not at all."""
    while True:
        tmp = Path(target_dir) / f".{name}.{secrets.token_hex(4)}.tmp"
        try:
            tmp.mkdir()
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue
        break
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) and SIGTERM back for a block of renames that must not stop halfway; a
    signal that came in is raised as KeyboardInterrupt when the block ends. Off the main thread (where
    no signal arrives) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def hold(signum: int, frame: object) -> None:
        caught.append(signum)

    previous = {sig: signal.signal(sig, hold) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
    if caught:
        raise KeyboardInterrupt
