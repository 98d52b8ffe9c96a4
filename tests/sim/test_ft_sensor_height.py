"""`[robot] ft_sensor_height` against the robot layout's /tf_static (l_foot_link -> l_sole and -> l_ft:
the sensors FT_HEIGHT above the soles): a config that disagrees by more than a few mm gets one warning
naming both heights and the one the analysis used; one that agrees gets none."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from vsfs_cli.align.grid import to_grid
from vsfs_cli.cli.app import app
from vsfs_cli.config.loading import Config, RobotConfig
from vsfs_cli.engine import agreement
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers import read_log
from vsfs_cli.sim.physics.model import FT_HEIGHT


def test_the_robot_layouts_tf_gives_the_sensor_height(layout_logs: dict[str, Path]) -> None:
    signals = to_grid(read_log(layout_logs["robot"], ChannelParams()), channels=ChannelParams())
    heights = {(h.leg, h.sole, h.sensor): h.height_m for h in signals.ft_sensor_heights}
    assert heights.keys() == {("left", "l_sole", "l_ft"), ("right", "r_sole", "r_ft")}
    assert all(abs(h - FT_HEIGHT) < 1e-9 for h in heights.values())
    # within a few mm: no warning; beyond: one, for both legs
    near = Config(robot=RobotConfig(ft_sensor_height=FT_HEIGHT + 0.004))
    assert agreement.ft_sensor_height(near, signals.ft_sensor_heights) == []
    unset = agreement.ft_sensor_height(Config(), signals.ft_sensor_heights)  # no file: the default 0
    assert len(unset) == 1
    assert unset[0].startswith("ft_sensor_height 0 m from the default disagrees")


def test_a_config_that_disagrees_with_tf_is_warned_about(
    layout_logs: dict[str, Path], tmp_path: Path
) -> None:
    log = tmp_path / "walk.mcap"
    log.symlink_to(layout_logs["robot"])
    toml = (layout_logs["robot"].parent / "vsfs.toml").read_text()
    assert f"ft_sensor_height = {FT_HEIGHT:g}" in toml
    (tmp_path / "vsfs.toml").write_text(
        toml.replace(f"ft_sensor_height = {FT_HEIGHT:g}", "ft_sensor_height = 0.07")
    )
    result = CliRunner().invoke(
        app, ["analyze", str(log), "--out", str(tmp_path / "out"), "--format", "csv", "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    lines = [line for line in result.stderr.splitlines() if "ft_sensor_height" in line]
    assert lines == [
        f"vsfs: warning: ft_sensor_height 0.07 m from [robot] ft_sensor_height in {tmp_path / 'vsfs.toml'}"
        " disagrees with the log's TF (l_sole -> l_ft 0.040 m, r_sole -> r_ft 0.040 m); the analysis uses"
        " 0.07 m, which places the feet's centres of pressure: check that the config belongs to this robot"
    ]
    summary = json.loads((tmp_path / "out" / "walk.summary.json").read_text())
    assert summary["parameters"]["robot"]["ft_sensor_height"] == 0.07  # what the analysis used
    assert [w for w in summary["warnings"] if "ft_sensor_height" in w] == [
        lines[0].removeprefix("vsfs: warning: ")
    ]
