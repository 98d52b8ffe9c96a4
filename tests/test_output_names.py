"""Issue 14, item 1: one naming rule for every command, and names that never collide."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from vsfs_cli.api import analyze_log
from vsfs_cli.batch.execute import execute
from vsfs_cli.config.discover import find_logs
from vsfs_cli.config.options import Options
from vsfs_cli.writers import output_stem

SAMPLES = Path(__file__).resolve().parent.parent / "sample_logs"


def _touch(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix:
        path.write_bytes(b"")
    else:
        path.mkdir()
        (path / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    return path


def test_a_unique_stem_is_the_name(tmp_path: Path) -> None:
    assert output_stem(_touch(tmp_path / "walk.mcap")) == "walk"
    assert output_stem(_touch(tmp_path / "run_bag")) == "run_bag"


def test_logs_sharing_a_stem_keep_their_format_and_the_mcap_keeps_the_stem(tmp_path: Path) -> None:
    logs = [_touch(tmp_path / n) for n in ("walk.mcap", "walk.bag", "walk.csv", "walk.db3")]
    assert [output_stem(p) for p in logs] == ["walk", "walk.bag", "walk.csv", "walk.db3"]
    bag_dir = _touch(tmp_path / "walk")  # a ROS 2 bag directory has no format to keep: it keeps the stem
    names = [output_stem(p) for p in (*logs, bag_dir)]
    assert names == ["walk.mcap", "walk.bag", "walk.csv", "walk.db3", "walk"]


def test_no_collision_with_a_stem_that_is_another_file_name(tmp_path: Path) -> None:
    logs = [_touch(tmp_path / n) for n in ("walk.mcap", "walk.bag", "walk.mcap.csv", "walk.bag.csv")]
    names = [output_stem(p) for p in logs]
    assert len(set(names)) == len(names), names


def test_batch_over_the_sample_logs_analyses_every_log(tmp_path: Path) -> None:
    shutil.copytree(SAMPLES, tmp_path / "samples")
    logs = find_logs([tmp_path / "samples"])
    assert len(logs) >= 9
    result = execute([tmp_path / "samples"], tmp_path / "out", Options(), show_progress=False, jobs=2)
    assert result.failed == 0, [r["error"] for r in result.rows if r["status"] != "ok"]
    assert len(result.rows) == len(logs)
    slip_tables = sorted(p.name for p in (tmp_path / "out").rglob("*.slip.csv"))
    assert len(slip_tables) == len(logs), slip_tables
    assert "slow_gait_slips.slip.csv" in slip_tables  # the MCAP keeps the stem (README, Quick start)
    assert {"slow_gait_slips.bag.slip.csv", "slow_gait_slips.csv.slip.csv"} <= set(slip_tables)


@pytest.mark.parametrize(("first", "second"), [("slow_gait_slips.bag", "slow_gait_slips.csv")])
def test_analyze_of_two_logs_with_one_stem_into_one_out_keeps_both(tmp_path: Path, first, second) -> None:
    out = tmp_path / "out"
    a = analyze_log(SAMPLES / first, Options(out_dir=out, formats=("csv",)))
    b = analyze_log(SAMPLES / second, Options(out_dir=out, formats=("csv",)))
    assert not set(a.outputs) & set(b.outputs)
    assert all(p.is_file() for p in (*a.outputs, *b.outputs))
