"""sim/bags.py writes a ROS 2 bag directory (and a bare .db3) in a staging folder named as
writers.atomic names an analysis's (`.NAME.HOST.PID.XXXXXXXX.tmp`), so `remove_dead_staging` clears a
killed writer's leftovers beside the logs and keeps a live one's."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from vsfs_cli.sim import bags
from vsfs_cli.writers import atomic
from vsfs_cli.writers.atomic import remove_dead_staging


@pytest.mark.parametrize("write", [bags.write_rosbag2_mcap, bags.write_db3], ids=["bag dir", "db3"])
def test_a_bag_is_staged_in_a_folder_remove_dead_staging_knows(
    tmp_path: Path, short_walk, write: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[str] = []
    fill = bags._fill

    def fill_and_look(*args: object) -> None:  # the staging folder, as a run killed here leaves it
        seen.extend(os.listdir(tmp_path))
        assert remove_dead_staging(tmp_path) == []  # this process runs: kept
        fill(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(bags, "_fill", fill_and_look)
    target = tmp_path / ("walk.db3" if write is bags.write_db3 else "walk_bag")
    write(short_walk.sim, target)  # type: ignore[operator]
    assert len(seen) == 1
    assert seen[0].startswith(f".{target.name}.{atomic._host()}.{os.getpid()}.")
    assert sorted(os.listdir(tmp_path)) == [target.name]  # the staging folder went with the block

    (tmp_path / seen[0]).mkdir()  # the same name as a dead writer's: cleared
    monkeypatch.setattr(atomic, "_runs", lambda pid: False)
    assert remove_dead_staging(tmp_path) == [tmp_path / seen[0]]
