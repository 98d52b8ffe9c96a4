"""writers/atomic.py's atomic_write(sync_early=True): a thread syncs what is written while the block
runs (the big slip table's last fsync then waits only for the rest); the file and its atomicity are
those of a plain atomic_write, and the thread never outlives the block."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from vsfs_cli.writers import atomic
from vsfs_cli.writers.atomic import atomic_write


def _syncers() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "vsfs-sync"]


@pytest.fixture
def synced(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The fds the early sync was called with (a fast period, so a short block sees several)."""
    calls: list[int] = []
    real = atomic._datasync
    monkeypatch.setattr(atomic, "SYNC_PERIOD_S", 0.001)
    monkeypatch.setattr(atomic, "_datasync", lambda fd: (calls.append(fd), real(fd))[1])
    return calls


def test_the_file_is_what_was_written_and_synced_meanwhile(tmp_path: Path, synced: list[int]) -> None:
    parts = [bytes([i]) * 10_000 for i in range(20)]
    target = tmp_path / "out.bin"
    with atomic_write(target, "wb", sync_early=True) as f:
        for part in parts:
            f.write(part)
            f.flush()
            time.sleep(0.005)
    assert target.read_bytes() == b"".join(parts)
    assert synced, "nothing was synced while the block wrote"
    assert not _syncers()
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]


def test_without_it_nothing_syncs_early(tmp_path: Path, synced: list[int]) -> None:
    with atomic_write(tmp_path / "out.txt") as f:
        f.write("a,b\n")
        time.sleep(0.02)
    assert synced == []
    assert (tmp_path / "out.txt").read_text() == "a,b\n"


def test_an_error_in_the_block_leaves_no_file_and_no_thread(tmp_path: Path, synced: list[int]) -> None:
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")

    def write_then_fail() -> None:
        with atomic_write(target, "wb", sync_early=True) as f:
            f.write(b"new")
            time.sleep(0.01)
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        write_then_fail()
    assert target.read_bytes() == b"old"
    assert not _syncers()
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]


def test_a_file_system_that_cannot_sync_still_gets_its_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(fd: int) -> None:
        raise OSError(22, "Invalid argument")

    monkeypatch.setattr(atomic, "SYNC_PERIOD_S", 0.001)
    monkeypatch.setattr(atomic, "_datasync", refuse)
    with atomic_write(tmp_path / "out.bin", "wb", sync_early=True) as f:
        f.write(b"data")
        time.sleep(0.01)
    assert (tmp_path / "out.bin").read_bytes() == b"data"
    assert not _syncers()
