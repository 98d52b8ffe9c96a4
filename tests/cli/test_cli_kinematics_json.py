"""`vsfs info --json` and summary.json name the kinematics source and why, as `vsfs info` words it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.model.signals import kinematics_facts

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
runner = CliRunner()


def _info(log: Path) -> dict[str, object]:
    result = runner.invoke(app, ["info", str(log), "--json"])
    assert result.exit_code == 0, result.output
    doc: dict[str, object] = json.loads(result.stdout)
    return doc


def _text_line(log: Path) -> str:
    result = runner.invoke(app, ["info", str(log)])
    assert result.exit_code == 0, result.output
    line = next(row for row in result.output.splitlines() if row.startswith("kinematics:"))
    return line.removeprefix("kinematics:").strip()


@pytest.mark.parametrize(("name", "source"), [("tf_feet.mcap", "tf"), ("slow_gait_slips.mcap", "none")])
def test_info_json_names_the_source_and_why(name: str, source: str) -> None:
    log = SAMPLES / name
    doc = _info(log)
    kin = doc["kinematics"]
    assert isinstance(kin, dict)
    assert kin["source"] == source
    assert kin["why"]  # never without a reason
    assert kin["description"] == _text_line(log)  # the text output's sentence, whole
    channels = doc["channels"]
    assert isinstance(channels, list)
    assert {c["topic"] for c in channels} >= {"/imu/data"}
    assert doc["format"] == "mcap"


def test_the_summary_names_the_source_the_reader_chose(tmp_path: Path) -> None:
    log = SAMPLES / "tf_feet.mcap"
    result = runner.invoke(app, ["analyze", str(log), "--out", str(tmp_path), "--format", "csv", "--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "tf_feet.summary.json").read_text())
    assert summary["kinematics_source"] == {
        "source": "tf", "inputs": "/tf, /tf_static", "why": "TF holds a frame of each foot",
        "description": "tf (/tf, /tf_static)",
    }  # fmt: skip
    assert json.loads(result.stdout)["kinematics_source"] == summary["kinematics_source"]


@pytest.mark.parametrize(
    ("text", "source", "inputs", "why"),
    [
        ("tf (/tf, /tf_static)", "tf", "/tf, /tf_static", "TF holds a frame of each foot"),
        ("tf (/tf): it holds both feet, so /joint_states is not read", "tf", "/tf",
         "it holds both feet, so /joint_states is not read"),
        ("joint_states+urdf (/joint_states, URDF from /robot_description): /tf has no foot frames",
         "joint_states+urdf", "/joint_states, URDF from /robot_description", "/tf has no foot frames"),
        ("none: the log has no /tf, and /js comes without a URDF (record /robot_description or give "
         "--urdf FILE)", "none", "", "the log has no /tf, and /js comes without a URDF (record "
         "/robot_description or give --urdf FILE)"),
        ("not known: the TF topics cannot be read (x: y)", "not known", "",
         "the TF topics cannot be read (x: y)"),
    ],
)  # fmt: skip
def test_every_wording_of_the_source_splits(text: str, source: str, inputs: str, why: str) -> None:
    assert kinematics_facts(text) == {"source": source, "inputs": inputs, "why": why, "description": text}
    assert kinematics_facts("") is None
