from pathlib import Path

import pytest

from vsfs_cli.config.discover import find_logs, nearest_config
from vsfs_cli.errors import ConfigError


def touch(path: Path, text: str = "x") -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    root = tmp_path / "logs"
    for name in (
        "a/walk1.mcap", "a/walk1.truth.csv", "a/walk1.truth_events.csv", "a/walk2.csv",
        "a/old.slip.csv", "a/old.events.csv", "a/old.slip.mcap", "b/run.bag", "b/bare.db3",
        "b/deep/er/x.CSV", "rosbag/metadata.yaml", "rosbag/rosbag_0.db3", "rosbag2/metadata.yaml",
        "rosbag2/rosbag2_0.mcap", "notes.txt", ".hidden/skip.mcap", "out/batch_summary.csv",
        "out/a/walk2.csv",
    ):  # fmt: skip
        touch(root / name)
    return root


def test_finds_every_format_once_and_skips_outputs(tree: Path) -> None:
    rels = [r.rel for r in find_logs([tree], out=tree / "out")]
    assert rels == [
        "a/walk1.mcap", "a/walk2.csv", "b/bare.db3", "b/deep/er/x.CSV", "b/run.bag", "rosbag", "rosbag2",
    ]  # fmt: skip


def test_bag_directory_is_one_log_named_by_directory(tree: Path) -> None:
    (ref,) = [r for r in find_logs([tree]) if r.rel == "rosbag"]
    assert ref.path.is_dir()
    assert ref.stem == "rosbag"
    assert ref.out_dir(Path("OUT")) == Path("OUT")


def test_glob_matches_names_and_relative_paths(tree: Path) -> None:
    assert [r.rel for r in find_logs([tree], glob="*.mcap")] == ["a/walk1.mcap"]
    assert [r.rel for r in find_logs([tree], glob="b/**/*.CSV")] == ["b/deep/er/x.CSV"]
    assert [r.rel for r in find_logs([tree], glob="a/*")] == ["a/walk1.mcap", "a/walk2.csv"]


def test_several_roots_get_their_own_folder(tmp_path: Path) -> None:
    touch(tmp_path / "one/logs/x.csv")
    touch(tmp_path / "two/logs/x.csv")
    refs = find_logs([tmp_path / "one/logs", tmp_path / "two/logs"])
    assert [r.rel for r in refs] == ["logs-2/x.csv", "logs/x.csv"]


def test_a_file_argument_is_taken_as_it_is(tree: Path) -> None:
    (ref,) = find_logs([tree / "a/walk2.csv"])
    assert ref.rel == "walk2.csv"


def test_missing_path_is_a_usage_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such file"):
        find_logs([tmp_path / "nope"])


def test_nearest_config_wins_and_stops_at_repository_top(tmp_path: Path) -> None:
    touch(tmp_path / ".git/HEAD")
    top = touch(tmp_path / "vsfs.toml")
    sub = touch(tmp_path / "a/vsfs.toml")
    assert nearest_config(touch(tmp_path / "a/b/c/log.csv")) == sub.resolve()
    assert nearest_config(touch(tmp_path / "z/log.csv")) == top.resolve()
    top.unlink()
    assert nearest_config(tmp_path / "z/log.csv") is None
