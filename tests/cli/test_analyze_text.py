"""Issue 21, item 15: the text summary of `vsfs analyze` says what each detector found: the fused one
how far, how fast and where to each contact point slid (the paper's force beside), the paper's one its
peak force, as the README shows."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from types import SimpleNamespace

import pytest
from typer.testing import CliRunner
from writers.conftest import make_analysis

from vsfs_cli.cli.analyze import _analysis_text
from vsfs_cli.cli.app import app
from vsfs_cli.model.params import RobotParams
from vsfs_cli.writers.summary import build_summary

ROOT = Path(__file__).resolve().parents[2]


def _text(detector: str, evidence: tuple[str, ...]) -> str:
    analysis = dataclasses.replace(make_analysis(), detector=detector, evidence=evidence)
    summary = build_summary(analysis, log_path="walk.mcap", split="fz")
    result = SimpleNamespace(
        summary=summary, log_path=Path("walk.mcap"), robot=RobotParams(60.0, 0.8), outputs=[], kept=[]
    )
    return _analysis_text(result)  # type: ignore[arg-type]


def test_fused_events_give_distance_speed_direction_and_the_force_beside() -> None:
    text = _text("fused", ("kinematic", "friction", "vsfs"))
    lines = text.splitlines()
    header = lines[lines.index("events:") + 1].split()
    assert " ".join(header) == "leg start s duration s distance mm peak m/s direction peak F_slip N"
    # make_analysis: left 30 mm at 0.40 m/s towards 170° (back), 41.5 N; right 12.5 mm, 0.21 m/s, -35.5°
    left = next(line for line in lines if line.lstrip().startswith("left") and "0.010" in line).split()
    assert left == ["left", "0.010", "0.019", "30.0", "0.40", "+170°", "back", "41.5"]
    right = next(line for line in lines if line.lstrip().startswith("right") and "0.120" in line).split()
    assert right == ["right", "0.120", "0.004", "12.5", "0.21", "-36°", "forward", "33.2"]
    assert re.search(r"left\s+1 slip event\s+up to 30 mm, 0.40 m/s\s+in contact", text), text


def test_the_fused_text_says_the_kinematics_source_and_the_tf_lag() -> None:
    """Second line of a fused analysis: the kinematics' source and the lag (summary's facts); the paper
    detector's text has no such line."""
    analysis = dataclasses.replace(make_analysis(), detector="fused", evidence=("kinematic", "vsfs"))
    summary = build_summary(analysis, log_path="walk.mcap", split="fz")
    summary["kinematics_source"] = {"description": "joint_states+urdf (/joint_states, URDF from robot.urdf)"}
    summary["tf_lag"] = {"estimate_ms": -12.34, "correlation": 0.987, "applied": True}
    result = SimpleNamespace(
        summary=summary, log_path=Path("walk.mcap"), robot=RobotParams(60.0, 0.8), outputs=[], kept=[]
    )
    line = _analysis_text(result).splitlines()[1]  # type: ignore[arg-type]
    assert line == ("  kinematics joint_states+urdf (/joint_states, URDF from robot.urdf); TF lag -12.3 ms"
                    " (correlation 0.99, undone)")  # fmt: skip
    summary["tf_lag"] = None
    assert "TF lag not estimated" in _analysis_text(result).splitlines()[1]  # type: ignore[arg-type]
    assert "kinematics" not in _text("paper", ("vsfs",))


def test_paper_events_keep_their_peak_force_lines() -> None:
    text = _text("paper", ("vsfs",))
    lines = text.splitlines()
    assert lines[lines.index("events:") + 1].split() == ["leg", "start", "s", "duration", "s", "peak", "N"]
    assert re.search(r"left\s+1 slip event\s+peak 41.5 N\s+in contact", text), text
    assert "mm" not in text


def _readme_sample(command: str) -> list[str]:
    """The lines a README block shows after `$ {command}`, up to the files written."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split(f"$ {command}", 1)[1].split("\n", 1)[1].split("```", 1)[0]
    return block.split("wrote:")[0].rstrip().splitlines()


def _printed(*args: str) -> list[str]:
    out = CliRunner().invoke(app, ["analyze", *args, "--format", "csv", "--no-progress"])
    assert out.exit_code == 0, out.output
    return out.stdout.split("wrote:")[0].rstrip().splitlines()


@pytest.mark.slow
def test_the_readme_fused_sample_is_what_analyze_prints(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The fused sample: the physics scenario patch_single (simulated here, 5-10 s; the fast tests
    above cover the same lines)."""
    monkeypatch.chdir(tmp_path)
    simulate = ["simulate", "walk.mcap", "--engine", "physics", "--scenario", "patch_single"]
    made = CliRunner().invoke(app, simulate)  # the scenarios shipped with the package
    assert made.exit_code == 0, made.output
    assert _printed("walk.mcap", "--out", "o") == _readme_sample("vsfs analyze walk.mcap")


def test_the_readme_sample_is_what_analyze_prints(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The Quick start's sample, up to the files written (their listing is another section's)."""
    monkeypatch.chdir(ROOT)
    printed = _printed("sample_logs/slow_gait_slips.mcap", "--out", str(tmp_path))
    assert printed == _readme_sample("vsfs analyze sample_logs/slow_gait_slips.mcap")
