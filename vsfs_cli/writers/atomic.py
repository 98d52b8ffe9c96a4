"""Atomic file writes: write a temporary file in the target directory, then rename it into place.

A crash or exception leaves no half-written output; an existing file is replaced only on success.
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
import signal
import socket
import threading
import time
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


STALE_AFTER_S = 24 * 3600  # a staging folder untouched this long is a dead run's, whatever its host


def _host() -> str:
    """This host's name, with the pid namespace where the OS has one (containers sharing a host name
    number their processes apart, so a pid is only looked up in its own), in letters, digits and
    dashes only: no dot, so that a staging folder's name splits unambiguously from the right."""
    name = socket.gethostname() or "host"
    with contextlib.suppress(OSError):
        name += "-" + os.readlink("/proc/self/ns/pid").strip("pid:[]")
    return re.sub(r"[^A-Za-z0-9-]", "_", name)[:64]


@contextlib.contextmanager
def staging_dir(target_dir: Path, name: str) -> Iterator[Path]:
    """A fresh hidden folder `.NAME.HOST.PID.XXXXXXXX.tmp` in `target_dir` (which must exist), removed
    with what is left in it when the block ends, however it ends. Files written there and renamed into
    `target_dir` at the end appear together (same file system: a rename each), or not at all. The host
    and pid let `remove_dead_staging` tell a killed run's folder from a live one's."""
    while True:
        tmp = Path(target_dir) / f".{name}.{_host()}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
        try:
            tmp.mkdir()
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue
        break
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# .NAME.HOST.PID.XXXXXXXX.tmp (staging_dir), or .NAME.XXXXXXXX.tmp (the folders of earlier versions)
_STAGING = re.compile(r"\.(?P<name>.+?)(?:\.(?P<host>[A-Za-z0-9_-]+)\.(?P<pid>[0-9]+))?\.[0-9a-f]{8}\.tmp")


def remove_dead_staging(target_dir: Path, *, now: float | None = None) -> list[Path]:
    """Remove the staging folders and temporary files in `target_dir` that a run killed outright
    (SIGKILL, power loss) left behind, and only those: runs on other hosts, processes and threads may
    write there at once. A staging folder is dead if it is this host's and its pid runs no more; any
    temporary (a staging folder of any host or of an earlier version, an `atomic_path` file) is dead
    once neither it nor a file in it has changed for STALE_AFTER_S. Never raises: what cannot be read
    or removed stays. -> the paths removed."""
    now = time.time() if now is None else now
    removed = []
    try:
        entries = [e for e in os.scandir(target_dir) if e.name.startswith(".") and e.name.endswith(".tmp")]
    except OSError:
        return []
    host = _host()
    for entry in entries:
        match = _STAGING.fullmatch(entry.name)
        try:
            if match is None or entry.is_symlink():
                continue
            folder = entry.is_dir()
            ours = folder and match["host"] == host and match["pid"] is not None
            if (ours and not _runs(int(match["pid"]))) or now - _last_change(entry) > STALE_AFTER_S:
                shutil.rmtree(entry.path) if folder else os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            continue  # gone meanwhile (another run removed it), or not ours to remove
    return removed


def _runs(pid: int) -> bool:
    """Whether a process of this pid exists (True where that cannot be told: kept is safe)."""
    if os.name != "posix":  # pragma: no cover - os.kill would end the process there
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process (EPERM): it runs
        return True
    return True


def _last_change(entry: os.DirEntry[str]) -> float:
    """The latest modification time of a temporary file, or of a folder and the files in it (a live
    writer keeps its file's fresh even when no file is added for a long time)."""
    times = [entry.stat(follow_symlinks=False).st_mtime]
    if entry.is_dir(follow_symlinks=False):
        with os.scandir(entry.path) as inside:
            for e in inside:
                with contextlib.suppress(OSError):
                    times.append(e.stat(follow_symlinks=False).st_mtime)
    return max(times)


@contextlib.contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) and SIGTERM back for a block of renames that must not stop halfway; a
    signal that came in is delivered when the block ends, as it would have been: its Python handler
    is called (Ctrl-C's default raises KeyboardInterrupt), one left to its default action ends the
    process, and an ignored one stays ignored. A batch worker (batch/pool.py) ignores Ctrl-C and ends
    on its parent's SIGTERM: both once came out of its commit as KeyboardInterrupt, which the pool
    catches like any exception, so the worker lived on and the interrupted parent waited for it.
    Off the main thread (where no signal arrives) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def hold(signum: int, frame: object) -> None:
        caught.append(signum)

    previous = {
        sig: signal.signal(sig, hold)
        for sig in (signal.SIGINT, signal.SIGTERM)
        if signal.getsignal(sig) != signal.SIG_IGN
    }
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
    for signum in dict.fromkeys(caught):  # each once, in the order they came
        handler = previous[signal.Signals(signum)]
        if callable(handler):
            handler(signum, None)
        else:  # its default action (SIG_DFL, or a handler set outside Python, restored as the default)
            signal.raise_signal(signum)
