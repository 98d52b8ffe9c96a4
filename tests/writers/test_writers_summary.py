from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vsfs_cli.model.signals import Analysis
from vsfs_cli.writers.summary import build_summary, write_summary


def test_summary_json(tmp_path: Path, analysis: Analysis) -> None:
    summary = build_summary(
        analysis,
        log_path="logs/walk.mcap",
        parameters={"detect": {"slip_threshold": 15.0}},
        segments=((0, 150), (150, 200)),
        split="fz",
        outputs=[tmp_path / "walk.slip.csv"],
        warnings=("IMU has no orientation",),
    )
    path = write_summary(tmp_path / "walk.summary.json", summary)
    data = json.loads(path.read_text())
    assert data["log"] == "logs/walk.mcap"
    assert data["samples"] == 200
    assert data["duration_s"] == pytest.approx(0.199)
    assert [s["samples"] for s in data["segments"]] == [150, 50]
    left, right = data["legs"]["left"], data["legs"]["right"]
    assert (left["events"], right["events"]) == (1, 1)
    assert (left["peak_slip_n"], right["peak_slip_n"]) == (41.5, 33.25)
    assert left["time_in_contact_s"] == pytest.approx(0.100)  # 100 rows of 1 ms
    assert right["time_in_contact_s"] == pytest.approx(0.150)
    assert left["slip_time_s"] == pytest.approx(0.020)
    assert right["slip_time_s"] == pytest.approx(0.005)
    assert data["bias"] == {"x": 0.01, "y": -0.02}
    assert data["c_ymax"] == 0.08
    assert data["split"] == "fz"
    assert data["parameters"]["detect"]["slip_threshold"] == 15.0
    assert data["warnings"] == ["IMU has no orientation"]
    assert data["events"][0]["leg"] == "left"
    assert data["outputs"] == [str(tmp_path / "walk.slip.csv")]


def test_nan_becomes_null(analysis: Analysis) -> None:
    a = Analysis(estimate=analysis.estimate, events=(), bias=np.array([np.nan, 0.0]), c_ymax=None)
    data = json.loads(json.dumps(build_summary(a, log_path="x")))
    assert data["bias"]["x"] is None
    assert data["legs"]["left"]["peak_slip_n"] is None
    assert data["c_ymax"] is None
