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


def test_exception_mid_write_leaves_no_file(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    with pytest.raises(RuntimeError), atomic_write(target) as f:
        f.write("half a row,")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_exception_keeps_old_file_intact(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_bytes(b"complete old content\n")
    with pytest.raises(KeyboardInterrupt), atomic_write(target, "wb") as f:
        f.write(b"partial")
        raise KeyboardInterrupt
    assert target.read_bytes() == b"complete old content\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_atomic_path_for_libraries(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "x.bin"
    with atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.exists()
        tmp.write_bytes(b"abc")
    assert target.read_bytes() == b"abc"
    with pytest.raises(ValueError), atomic_path(target) as tmp:
        tmp.write_bytes(b"zz")
        raise ValueError
    assert target.read_bytes() == b"abc"
    assert [p.name for p in target.parent.iterdir()] == ["x.bin"]


def test_bad_mode_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="mode"), atomic_write(tmp_path / "a", "a"):
        pass
