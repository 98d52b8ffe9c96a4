"""A 200 ms hole in /tf on the paper's path (`--detector paper`, the robot layout's physics log without
/zmp; and the default detector on a log whose TF has no base -> foot chain, which then runs the
paper's path): the feet's world poses, the wrenches' rotations and the ZMP from them are interpolated
across it, and the summary's `kinematic_gaps` and one warning say so; the uncut log has neither."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from tests.cut_log import drop_span
from vsfs_cli.cli.app import app

HOLE_S = (2.0, 2.2)


def _paper(
    log: Path, out: Path, detector: tuple[str, ...] = ("--detector", "paper")
) -> tuple[dict[str, object], list[str]]:
    result = CliRunner().invoke(
        app, ["analyze", str(log), "--out", str(out), "--format", "csv", *detector, "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((out / f"{log.stem}.summary.json").read_text())
    return summary, [line for line in result.stderr.splitlines() if "interpolated across it" in line]


def test_a_tf_hole_on_the_paper_path_is_reported_as_interpolated(
    layout_logs: dict[str, Path], tmp_path: Path
) -> None:
    whole, whole_lines = _paper(layout_logs["robot"], tmp_path / "whole")
    assert whole["kinematic_gaps"] is None
    assert whole_lines == []
    cut = tmp_path / "cut.mcap"
    assert drop_span(layout_logs["robot"], cut, "/tf", *HOLE_S) > 0
    (tmp_path / "vsfs.toml").write_bytes((layout_logs["robot"].parent / "vsfs.toml").read_bytes())
    summary, lines = _paper(cut, tmp_path / "cut")
    gaps = summary["kinematic_gaps"]
    assert isinstance(gaps, dict)
    assert gaps["topic"] == "/tf"
    assert gaps["gaps"] == 1
    # the hole's rows: strictly between the last pose before it and the first after (TF at 500 Hz)
    assert abs(float(gaps["longest_s"]) - 0.2) < 0.01
    assert abs(float(gaps["longest_at_s"]) - HOLE_S[0]) < 0.02
    assert len(lines) == 1
    assert lines[0].startswith("vsfs: warning: /tf has 1 gap over ")
    assert lines[0].endswith(
        "the feet's world poses, the wrenches' rotations and the ZMP from them are interpolated"
        " across it there"
    )
    assert lines[0].removeprefix("vsfs: warning: ") in summary["warnings"]


def test_the_default_detector_without_a_base_chain_reports_its_tf_holes(tmp_path: Path) -> None:
    """sample_logs/tf_feet.mcap: the feet only as world -> l_sole, r_sole on /tf at 100 Hz, no base, so
    the default detector has no kinematics and runs the paper's path, interpolating across the hole."""
    samples = Path(__file__).resolve().parents[2] / "sample_logs"
    whole, whole_lines = _paper(samples / "tf_feet.mcap", tmp_path / "whole", ())
    assert whole["kinematic_gaps"] is None
    assert whole_lines == []
    cut = tmp_path / "tf_feet.mcap"
    assert drop_span(samples / "tf_feet.mcap", cut, "/tf", 1.0, 1.2) > 0
    (tmp_path / "vsfs.toml").write_bytes((samples / "vsfs.toml").read_bytes())
    summary, lines = _paper(cut, tmp_path / "cut", ())
    gaps = summary["kinematic_gaps"]
    assert isinstance(gaps, dict)
    assert gaps["gaps"] == 1
    assert abs(float(gaps["longest_s"]) - 0.2) < 0.02
    assert len(lines) == 1
