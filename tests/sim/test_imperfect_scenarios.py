"""The imperfect-sensor scenarios end to end: `vsfs simulate --engine physics --scenario imperfect_*`
then `vsfs analyze`, which must find the TF's clock offset by itself and the slides despite it, and
raise its thresholds to coarse encoders' noise. All -m slow (a MuJoCo walk and an analysis each, 20-60
s); the default run covers the same path in pieces: the sensor models and their channels
(test_imperfect_sensors.py), the lag's estimate and its hook in to_grid (tests/align/test_tf_lag.py),
the noise floors (tests/core/test_core_noise_floors.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.sim.physics.score import Event, score_events

pytest.importorskip("mujoco")
runner = CliRunner()


def _simulate_and_analyze(
    tmp_path: Path, scenario: str, *more: str
) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    log = tmp_path / scenario / "walk.mcap"
    done = runner.invoke(app, ["simulate", str(log), "--engine", "physics", "--scenario", scenario, *more])
    assert done.exit_code == 0, done.output
    out = log.parent / "out"
    done = runner.invoke(app, ["analyze", str(log), "--out", str(out), "--format", "csv", "--json"])
    assert done.exit_code == 0, done.output
    return (
        json.loads(done.stdout),
        pd.read_csv(out / "walk.events.csv"),
        pd.read_csv(log.parent / "walk.truth_events.csv"),
    )


def _score(events: pd.DataFrame, truth: pd.DataFrame) -> tuple[int, int, int]:
    """(truth events of >= 2 mm found, of them, detections that meet no truth event)."""
    t0 = int(truth["start_stamp_ns"].min() - round(truth["start_s"].min() * 1e9)) if len(truth) else 0
    det = [
        Event(e.leg, (e.start_stamp_ns - t0) / 1e9, (e.end_stamp_ns - t0) / 1e9) for e in events.itertuples()
    ]
    every = [Event(t.leg, t.start_s, t.end_s) for t in truth.itertuples()]
    required = [Event(t.leg, t.start_s, t.end_s) for t in truth.itertuples() if t.distance_m >= 0.002]
    return score_events(required, det).found, len(required), score_events(every, det).false_events


def _lag_found(summary: dict, expected_ms: float) -> None:
    lag = summary["tf_lag"]
    assert lag["applied"], lag
    assert lag["estimate_ms"] == pytest.approx(expected_ms, abs=1.0)  # 7.2 ms on the slip walk, 8.0 clean
    assert any("TF stamps" in w and "behind the IMU" in w for w in summary["warnings"])


@pytest.mark.slow
@pytest.mark.parametrize(
    "parent",
    [
        pytest.param(
            "slip",
            marks=pytest.mark.xfail(
                strict=True,
                reason="known failure (issue 23): strict false events at the label's edge: 8.08-8.23 s,"
                " where the left foot really moves ~3 mm in contact (1.5 mm of it above the label's 2 cm/s,"
                " so no truth event), with the lag estimated (7.2 ms; 11 ms before) and forced to the true"
                " 8 ms alike; and with 7.2 ms a 2.5 mm right one at 7.18-7.23 s (tolerant: neutral)",
            ),
        ),
        "clean",
    ],
)
def test_the_packaged_tf_offset_scenarios(tmp_path: Path, parent: str) -> None:
    summary, events, truth = _simulate_and_analyze(tmp_path, f"imperfect_tf_offset_{parent}")
    _lag_found(summary, 8.0)
    found, required, false = _score(events, truth)
    assert (found, false) == (required, 0)
    if parent == "clean":
        assert len(events) == 0


@pytest.mark.slow
def test_coarse_encoders_raise_the_speed_floor_and_make_no_false_slips(tmp_path: Path) -> None:
    summary, events, _ = _simulate_and_analyze(tmp_path, "imperfect_encoders_clean")
    floors = summary["noise_floors"]
    assert floors["speed_mps"] > 0.005  # 14-bit encoders with backlash: ten times the bench's floor
    assert floors["slip_speed_mps"] > 0.035
    # 0.2 deg of backlash through the leg: the foot seen moves ~1 mm in a held stance's median, up to
    # the play's ~3 mm; the bench's exact encoders ~0.1 mm
    assert 0.0005 < floors["position_m"] < 0.003
    assert not summary["tf_lag"]["applied"]
    assert len(events) == 0
