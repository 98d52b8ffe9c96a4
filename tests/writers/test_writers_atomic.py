from __future__ import annotations

from pathlib import Path

import pytest

from vsfs_cli.writers.atomic import atomic_path, atomic_write


def test_success_replaces_and_leaves_no_temp(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_write(target) as f:
        f.write("new")
        assert target.read_text() == "old"  # not visible until the block ends
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def _crash_mid_write(target: Path, mode: str, data: str | bytes, exc: BaseException) -> None:
    with atomic_write(target, mode) as f:
        f.write(data)
        raise exc


def test_exception_mid_write_leaves_no_file(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    with pytest.raises(RuntimeError, match="boom"):
        _crash_mid_write(target, "w", "half a row,", RuntimeError("boom"))
    assert list(tmp_path.iterdir()) == []


def test_exception_keeps_old_file_intact(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_bytes(b"complete old content\n")
    with pytest.raises(KeyboardInterrupt):
        _crash_mid_write(target, "wb", b"partial", KeyboardInterrupt())
    assert target.read_bytes() == b"complete old content\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_atomic_path_for_libraries(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "x.bin"
    with atomic_path(target) as tmp:
        assert tmp.parent == target.parent
        assert tmp.exists()
        tmp.write_bytes(b"abc")
    assert target.read_bytes() == b"abc"

    def crash() -> None:
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"zz")
            raise ValueError("library failed")

    with pytest.raises(ValueError, match="library failed"):
        crash()
    assert target.read_bytes() == b"abc"
    assert [p.name for p in target.parent.iterdir()] == ["x.bin"]


def test_bad_mode_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="mode"), atomic_write(tmp_path / "a", "a"):
        pass


# A process that holds a signal back over its commit (a rename block), as `vsfs analyze` and a batch
# worker do; argv: how it handles the signal, which signal it gets inside the block, a file to write.
_DEFERRED = """
import os, signal, sys
from pathlib import Path
from vsfs_cli.writers.atomic import interrupts_deferred
how, name, out = sys.argv[1:]
sig = getattr(signal, name)
handlers = {"ignored": signal.SIG_IGN, "default": signal.SIG_DFL, "python": signal.default_int_handler}
signal.signal(sig, handlers[how])
try:
    with interrupts_deferred():
        os.kill(os.getpid(), sig)
        Path(out).write_text("renamed")
except KeyboardInterrupt:
    sys.exit(130)
print("went on", signal.getsignal(sig) == handlers[how])
"""


@pytest.mark.parametrize(
    ("how", "name", "code", "went_on"),
    [
        ("python", "SIGINT", 130, False),  # Ctrl-C: KeyboardInterrupt, once the block is done
        ("ignored", "SIGINT", 0, True),  # a batch worker's Ctrl-C (its parent's to handle): still nothing
        ("default", "SIGTERM", -15, False),  # a worker told to end by its pool: it ends, after the block
    ],
)
def test_a_signal_held_over_a_commit_is_delivered_as_it_would_have_been(
    tmp_path: Path, how: str, name: str, code: int, went_on: bool
) -> None:
    import subprocess
    import sys

    out = tmp_path / "renamed"
    done = subprocess.run(
        [sys.executable, "-c", _DEFERRED, how, name, str(out)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == code, done.stderr
    assert out.read_text() == "renamed"  # the block ran to its end first
    assert ("went on True" in done.stdout) == went_on
