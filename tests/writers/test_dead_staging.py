"""writers/atomic.py's remove_dead_staging: the hidden staging folder a run killed outright left in
--out goes at the next run into that folder, and a live run's folder (this host's, another host's,
another thread's) stays."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from vsfs_cli.writers import atomic
from vsfs_cli.writers.atomic import STALE_AFTER_S, remove_dead_staging, staging_dir

_WRITER = """
import sys, time
from pathlib import Path
from vsfs_cli.writers.atomic import staging_dir
with staging_dir(Path(sys.argv[1]), "walk") as tmp:
    (tmp / "walk.mcap").write_bytes(b"partial")
    print(tmp, flush=True)
    time.sleep(60)
"""


def _dead_pid() -> int:
    """The pid of a process that has ended and been reaped."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_run_killed_mid_write_leaves_its_folder_and_the_next_removes_it(tmp_path: Path) -> None:
    writer = [sys.executable, "-c", _WRITER, str(tmp_path)]
    child = subprocess.Popen(writer, stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None
    folder = Path(child.stdout.readline().strip())
    assert (folder / "walk.mcap").exists()
    assert remove_dead_staging(tmp_path) == []  # still running: kept
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert folder.exists()  # what a SIGKILL leaves
    assert remove_dead_staging(tmp_path) == [folder]
    assert list(tmp_path.iterdir()) == []


def test_live_folders_and_other_hosts_fresh_ones_are_kept(tmp_path: Path) -> None:
    host = atomic._host()
    (tmp_path / "walk.mcap").write_bytes(b"output")  # outputs and other hidden files are not touched
    (tmp_path / ".notes.tmp").mkdir()
    (tmp_path / ".walk.mcap.0123abcd.tmp").write_bytes(b"an atomic_path temporary: a file")
    other_host = tmp_path / f".walk.otherhost-4026531836.{_dead_pid()}.0123abcd.tmp"
    other_host.mkdir()
    old_format = tmp_path / ".walk.0123abcd.tmp"  # .NAME.XXXXXXXX.tmp, of earlier versions
    old_format.mkdir()
    dead = tmp_path / f".walk.{host}.{_dead_pid()}.0123abcd.tmp"
    dead.mkdir()
    (dead / "walk.rrd").write_bytes(b"partial")
    with staging_dir(tmp_path, "walk") as live:  # this process's: it runs
        assert remove_dead_staging(tmp_path) == [dead]
        assert live.exists()
        assert other_host.exists()
        assert old_format.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [".notes.tmp", ".walk.mcap.0123abcd.tmp", other_host.name, old_format.name, "walk.mcap"]
    )


def test_a_day_untouched_is_dead_whatever_the_host_and_a_written_file_keeps_it_fresh(tmp_path: Path) -> None:
    other_host = tmp_path / f".walk.otherhost.{os.getpid()}.0123abcd.tmp"
    old_format = tmp_path / ".walk.0123abcd.tmp"
    busy = tmp_path / ".walk.otherhost.1.89abcdef.tmp"  # its folder is old, the file in it is written
    for folder in (other_host, old_format, busy):
        folder.mkdir()
    (busy / "walk.mcap").write_bytes(b"growing")
    old_file = tmp_path / ".walk.summary.json.0123abcd.tmp"  # an atomic_write's, killed in the commit
    old_file.write_text("{")
    fresh_file = tmp_path / ".walk.vsfs-run.json.0123abcd.tmp"  # one being written
    fresh_file.write_text("{")
    day_ago = time.time() - STALE_AFTER_S - 60
    for path in (other_host, old_format, busy, old_file):
        os.utime(path, (day_ago, day_ago))
    assert sorted(remove_dead_staging(tmp_path)) == sorted([other_host, old_format, old_file])
    assert busy.exists()
    assert fresh_file.exists()
    assert remove_dead_staging(tmp_path / "missing") == []  # never raises
