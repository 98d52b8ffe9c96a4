"""A scenario names the layout its log is written in (`tf_layout`), so the bench can run a walk logged
as /joint_states + URDF beside its TF twin (`same_events_as`); a patch the walk never reaches is one
clear error before any simulating."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.errors import ConfigError
from vsfs_cli.sim.physics import PatchSpec, Scenario
from vsfs_cli.sim.physics.scenarios import load_scenarios

runner = CliRunner()


def test_the_joints_copies_are_their_parents_walk_logged_otherwise() -> None:
    scenarios = load_scenarios()
    copies = {n: s for n, s in scenarios.items() if s.tf_layout == "joints"}
    assert len(copies) >= 3
    groups = set()
    for name, scn in copies.items():
        twin = scenarios[scn.same_events_as]
        assert twin.tf_layout == "simple", name
        assert scn.physics == twin.physics, name  # one MuJoCo run for both (run.run)
        assert scn.expect_slip == twin.expect_slip, name
        assert scn.tags == twin.tags, name
        groups.add("no slip" if not scn.expect_slip else "micro" if "micro" in scn.tags else "slip")
    assert groups == {"slip", "micro", "no slip"}


def test_an_unknown_layout_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="tf_layout 'urdf': use one of simple, robot, joints"):
        Scenario(name="x", tf_layout="urdf")
    bad = tmp_path / "s.toml"
    bad.write_text('[scenario.a]\nsteps = 2\ntf_layout = "tf"\n')
    with pytest.raises(ConfigError, match="scenario a: tf_layout 'tf'"):
        load_scenarios(bad)


def test_a_patch_the_walk_never_reaches_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"footstep 3, which a walk of 2 steps never reaches.*--steps 3"):
        Scenario(name="p", steps=2, patches=(PatchSpec(mu=0.05, stance=3),))
    with pytest.raises(ConfigError, match="footstep -2, which"):
        Scenario(name="p", steps=2, patches=(PatchSpec(mu=0.05, stance=-2),))
    for stance in (-1, 0, 1, 2):  # the starting feet and each landing
        Scenario(name="p", steps=2, patches=(PatchSpec(mu=0.05, stance=stance),))


def test_simulate_says_so_in_one_line_with_exit_2(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    out = tmp_path / "walk.mcap"
    result = runner.invoke(app, ["simulate", str(out), "--engine", "physics", "--scenario", "patch_one",
                                 "--steps", "2"])  # fmt: skip
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("vsfs: error: scenario patch_one: a patch lies under footstep 3")
    assert "--steps 3 or more" in lines[0]
    assert not tmp_path.joinpath("walk.mcap").exists()


def test_simulate_writes_the_scenario_s_layout_unless_told_otherwise(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    scenarios = tmp_path / "s.toml"
    # a short walk: the test reads which files simulate writes and what info says, it analyses nothing
    scenarios.write_text(
        '[scenario.walk]\nsteps = 1\nstand_start = 1.0\nstand_end = 0.5\ntf_layout = "joints"\n'
    )

    def simulate(name: str, *flags: str) -> list[str]:
        out = tmp_path / name / "walk.mcap"
        args = ["simulate", str(out), "--engine", "physics", "--scenarios", str(scenarios)]
        result = runner.invoke(app, [*args, "--scenario", "walk", *flags])
        assert result.exit_code == 0, result.output
        return sorted(p.name for p in out.parent.iterdir())

    assert "walk.urdf" in simulate("own")  # the joints layout writes its URDF beside the log
    assert "walk.urdf" not in simulate("flag", "--tf-layout", "simple")
    info = runner.invoke(app, ["info", str(tmp_path / "own" / "walk.mcap")])
    assert "kinematics:   joint_states+urdf" in info.output
