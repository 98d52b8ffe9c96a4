"""`vsfs analyze --detector paper|fused` end to end on a log with the encoders' TF: the default, the
new columns and tables, the summary's μ and evidence, and the paper's outputs kept as they were."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

runner = CliRunner()
STEP_COLUMNS = ["leg", "step", "start_stamp_ns", "end_stamp_ns", "start_s", "end_s", "mean_fz_n",
                "peak_traction", "slipped", "distance_m", "peak_speed_mps", "peak_slip_n",
                "mu_kinetic"]  # fmt: skip
EVENT_COLUMNS = ["leg", "start_stamp_ns", "end_stamp_ns", "start_s", "end_s", "duration_s", "peak_slip_n",
                 "distance_m", "peak_speed_mps", "direction_deg", "phase"]  # fmt: skip
NEW_SLIP = ["vel_left_x", "vel_left_y", "vel_right_x", "vel_right_y", "traction_left", "traction_right",
            "score_left", "score_right"]  # fmt: skip


@pytest.fixture(scope="module")
def tf_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A LIPM walk with base -> foot TF at 200 Hz and an injected force-deficit slip (no foot moves)."""
    spec = GaitSpec(steps=3, stand_start=1.0, stand_end=0.5, seed=4, publish_tf=True, tf_rate=200.0,
                    tf_base=True, slips=(InjectedSlip("right", 3.4, 0.25, 60.0),))  # fmt: skip
    return write_simulation(simulate(spec), tmp_path_factory.mktemp("tf") / "walk_tf.mcap")[0]


def _analyze(log: Path, out: Path, *extra: str) -> dict:  # type: ignore[type-arg]
    result = runner.invoke(app, ["analyze", str(log), "--out", str(out), "--format", "csv", "--json", *extra])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout[result.stdout.index("{") :])


def test_fused_is_the_default_with_kinematics(tf_log: Path, tmp_path: Path) -> None:
    s = _analyze(tf_log, tmp_path)
    assert s["detector"] == "fused"
    assert s["evidence"] == ["kinematic", "friction", "vsfs"]
    assert s["kinematics"].startswith("base_link:")
    for leg in ("left", "right"):
        assert {"mu_kinetic", "mu_kinetic_sd", "mu_static_min", "mu_static_min_sd"} <= set(s["legs"][leg])
        assert s["legs"][leg]["mu_static_min"] is not None
    slip = pd.read_csv(tmp_path / "walk_tf.slip.csv")
    assert list(slip.columns)[-8:] == NEW_SLIP
    assert np.isfinite(slip[["vel_left_x", "vel_right_y"]].to_numpy()).all()
    assert slip["score_left"].between(0, 1).all()
    # the injected slip is a force deficit: the feet do not move, so physically there is no slip
    assert s["legs"]["right"]["events"] == 0
    steps = pd.read_csv(tmp_path / "walk_tf.steps.csv")
    assert list(steps.columns) == STEP_COLUMNS
    assert len(steps) == len(s["steps"]) >= 4
    assert set(steps["leg"]) == {"left", "right"}
    assert (steps["slipped"] == 0).all()
    assert list(pd.read_csv(tmp_path / "walk_tf.events.csv").columns) == EVENT_COLUMNS


def test_paper_detector_on_the_same_log(tf_log: Path, tmp_path: Path) -> None:
    s = _analyze(tf_log, tmp_path, "--detector", "paper")
    assert s["detector"] == "paper"
    assert s["evidence"] == ["vsfs"]
    assert s["legs"]["right"]["events"] >= 1  # the injected deficit is what the paper's method sees
    slip = pd.read_csv(tmp_path / "walk_tf.slip.csv")
    assert slip["vel_left_x"].isna().all()
    events = pd.read_csv(tmp_path / "walk_tf.events.csv")
    assert events["distance_m"].isna().all()
    assert set(events["phase"]) <= {"double", "left", "right", "flight"}


def test_paper_columns_are_the_same_whatever_the_detector(tf_log: Path, tmp_path: Path) -> None:
    _analyze(tf_log, tmp_path / "p", "--detector", "paper")
    _analyze(tf_log, tmp_path / "f", "--detector", "fused")
    p = pd.read_csv(tmp_path / "p" / "walk_tf.slip.csv")
    f = pd.read_csv(tmp_path / "f" / "walk_tf.slip.csv")
    same = [c for c in p.columns if c not in NEW_SLIP and c not in ("slip_left", "slip_right")]
    pd.testing.assert_frame_equal(p[same], f[same])


def test_bad_detector_is_a_usage_error(tf_log: Path, tmp_path: Path) -> None:
    result = runner.invoke(app, ["analyze", str(tf_log), "--out", str(tmp_path), "--detector", "magic"])
    assert result.exit_code == 2
    assert "--detector" in result.output


def test_detector_from_the_config(tf_log: Path, tmp_path: Path) -> None:
    cfg = tmp_path / "my.toml"
    cfg.write_text('[detect]\ndetector = "paper"\n[channels]\nbase_frame = "base_link"\n')
    s = _analyze(tf_log, tmp_path / "o", "--config", str(cfg))
    assert s["detector"] == "paper"
    cfg.write_text("[detect]\nslip_speed = 0.01\nslip_speed_release = 0.02\n")
    result = runner.invoke(app, ["analyze", str(tf_log), "--out", str(tmp_path), "--config", str(cfg)])
    assert result.exit_code == 2
    assert "slip_speed_release" in result.output
