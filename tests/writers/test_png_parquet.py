"""The PNG report and the Parquet table."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from vsfs_cli.model.signals import Analysis, Signals
from vsfs_cli.writers import parquet_writer, png_writer
from vsfs_cli.writers.base import OutputJob

CSV_COLUMNS = [
    "stamp_ns",
    "time_s",
    "com_x",
    "com_y",
    "com_vx",
    "com_vy",
    "com_ax",
    "com_ay",
    "com_offset_x",
    "com_offset_y",
    "ext_force_x",
    "ext_force_y",
    "zmp_x",
    "zmp_y",
    "alpha",
    "contact_left",
    "contact_right",
    "est_left_x",
    "est_left_y",
    "est_right_x",
    "est_right_y",
    "meas_left_x",
    "meas_left_y",
    "meas_right_x",
    "meas_right_y",
    "slip_left_x",
    "slip_left_y",
    "slip_right_x",
    "slip_right_y",
    "slip_left",
    "slip_right",
    "vel_left_x",
    "vel_left_y",
    "vel_right_x",
    "vel_right_y",
    "traction_left",
    "traction_right",
    "score_left",
    "score_right",
]


@pytest.fixture(scope="module")
def analysis(gait_analysis: Analysis) -> Analysis:
    """The walking gait of conftest.make_gait (not the random table of make_analysis)."""
    return gait_analysis


@pytest.fixture(scope="module")
def signals(gait_signals: Signals) -> Signals:
    return gait_signals


def test_png_is_a_nonblank_image(tmp_path: Path, analysis: Analysis, signals: Signals) -> None:
    import matplotlib.image as mpimg

    [path] = png_writer.write(OutputJob(analysis, tmp_path, "walk", signals=signals))
    img = mpimg.imread(path)
    assert img.shape[0] > 700
    assert img.shape[1] > 1200
    assert img[..., :3].std() > 0.05  # not a blank canvas
    assert [p.name for p in tmp_path.iterdir()] == ["walk.png"]  # no temp file left


def test_png_without_signals_still_draws(tmp_path: Path, analysis: Analysis) -> None:
    [path] = png_writer.write(OutputJob(analysis, tmp_path, "a"))
    assert path.stat().st_size > 10_000


def test_writers_do_not_import_heavy_libraries_at_import_time() -> None:
    code = (
        "import sys, vsfs_cli.writers.png_writer, vsfs_cli.writers.rerun_writer, "
        "vsfs_cli.writers.parquet_writer, vsfs_cli.writers.mcap_writer; "
        "print([m for m in ('matplotlib', 'rerun', 'pyarrow') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_parquet_has_the_csv_columns_and_values(tmp_path: Path, analysis: Analysis) -> None:
    [path] = parquet_writer.write(OutputJob(analysis, tmp_path, "walk", timeline="header_time"))
    table = pq.read_table(path)
    assert table.column_names == CSV_COLUMNS
    e = analysis.estimate
    np.testing.assert_array_equal(table["stamp_ns"].to_numpy(), e.stamp_ns)
    np.testing.assert_array_equal(table["slip_right_y"].to_numpy(), e.slip_right[:, 1])
    np.testing.assert_array_equal(table["com_vx"].to_numpy(), e.com_vel[:, 0])
    np.testing.assert_array_equal(table["slip_left"].to_numpy(), e.slipping[:, 0].astype(np.int8))
    assert table.schema.metadata[b"vsfs.timeline"] == b"header_time"
