"""A joints-layout log: `vsfs info --json` and summary.json say the kinematics come from /joint_states
and the URDF, from where, and why (a robot-layout log: from TF)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

pytest.importorskip("mujoco")

from vsfs_cli.cli.app import app
from vsfs_cli.sim.physics import PhysicsSimulation, write_physics

runner = CliRunner()


# the TF source's JSON is covered fast by tests/cli/test_cli_kinematics_json.py (a TF log of its own)
@pytest.mark.parametrize(
    ("layout", "source"),
    [("joints", "joint_states+urdf"), pytest.param("robot", "tf", marks=pytest.mark.slow)],
)
def test_info_and_summary_name_the_source(
    layout_sims: dict[str, PhysicsSimulation], tmp_path: Path, layout: str, source: str
) -> None:
    log = write_physics(layout_sims[layout], tmp_path / "walk.mcap")[0]
    info = runner.invoke(app, ["info", str(log), "--json"])
    assert info.exit_code == 0, info.output
    kin = json.loads(info.stdout)["kinematics"]
    assert kin["source"] == source
    result = runner.invoke(app, ["analyze", str(log), "--out", str(tmp_path / "out"), "--format", "csv",
                                 "--detector", "fused"])  # fmt: skip
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "out" / "walk.summary.json").read_text())
    assert summary["kinematics_source"] == kin  # what info foresaw is what the analysis used
    if layout == "joints":
        assert kin["inputs"] == "/joint_states, URDF from /robot_description"
        assert kin["why"] == "/tf has no foot frames"
        assert summary["kinematics"] == "base_link: imu imu_link, left l_ft, right r_ft"
