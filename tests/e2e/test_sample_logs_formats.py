"""The bag, TF-only and gap samples of sample_logs/ (issue 3): each analyses, against its truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def _run(name: str, tmp_path: Path):
    return analyze_log(SAMPLES / name, Options(out_dir=tmp_path, formats=("csv",)))


def _slip(result) -> np.ndarray:
    e = result.analysis.estimate
    return np.column_stack([e.stamp_ns, e.slip_left, e.slip_right])


def test_ros1_bag_gives_the_mcap_answer(tmp_path) -> None:
    bag, mcap = _run("slow_gait_slips.bag", tmp_path / "b"), _run("slow_gait_slips.mcap", tmp_path / "m")
    a, b = _slip(bag), _slip(mcap)
    np.testing.assert_array_equal(a[:, 0], b[:, 0])
    assert np.abs(a[:, 1:] - b[:, 1:]).max() <= 1e-6
    assert [e.leg for e in bag.analysis.events] == [e.leg for e in mcap.analysis.events]


@pytest.mark.parametrize("name", ["short_gait_ros2_sqlite3", "short_gait_ros2_mcap"])
def test_ros2_bags_find_the_slip(tmp_path, name) -> None:
    result = _run(name, tmp_path)
    truth = pd.read_csv(SAMPLES / "short_gait.truth_events.csv")
    right = [e for e in result.analysis.events if e.leg == "right"]
    assert right, result.analysis.events
    start = int(truth.start_stamp_ns[0])
    assert any(abs(e.start_ns - start) < 100_000_000 for e in right)
    assert (tmp_path / f"{name}.slip.csv").is_file()


def test_ros2_bags_agree(tmp_path) -> None:
    a = _slip(_run("short_gait_ros2_sqlite3", tmp_path / "s"))
    b = _slip(_run("short_gait_ros2_mcap", tmp_path / "m"))
    assert a.shape == b.shape
    assert np.abs(a - b).max() <= 1e-6


def test_tf_feet_zmp_from_tf_against_truth(tmp_path) -> None:
    result = _run("tf_feet.mcap", tmp_path)
    truth = pd.read_csv(SAMPLES / "tf_feet.truth.csv")
    e = result.analysis.estimate
    for k, axis in enumerate("xy"):
        want = np.interp(e.stamp_ns, truth.stamp_ns, truth[f"zmp_{axis}"])
        err = np.abs(e.zmp[:, k] - want)
        assert np.percentile(err, 99) < 0.01  # noise: 2 N on F_z, 0.5 N horizontal
        assert np.median(err) < 0.003
    assert any(ev.leg == "right" for ev in result.analysis.events)


def test_gap_splits_the_log(tmp_path) -> None:
    result = _run("gap_gait.mcap", tmp_path)
    segments = result.summary["segments"]
    assert len(segments) == 2
    assert any("gaps longer than 20 ms" in w for w in result.warnings)
    stamps = result.analysis.estimate.stamp_ns
    assert np.diff(stamps).max() >= 100_000_000  # grid rows inside the gap are absent
