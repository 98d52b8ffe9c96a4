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
