from __future__ import annotations

import csv
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vsfs_cli.errors import ConfigError
from vsfs_cli.signals import Analysis
from vsfs_cli.writers import OutputJob, output_stem, parse_formats, planned_outputs, writer_module
from vsfs_cli.writers.csv_writer import EVENT_COLUMNS, SLIP_COLUMNS, write, write_slip_csv

T0 = 1_700_000_000_123_000_000  # the first stamp of conftest.make_analysis

# DESIGN.md §2, written out again on purpose (not imported), in order.
DESIGN_COLUMNS = [
    "stamp_ns", "time_s", "com_x", "com_y", "com_vx", "com_vy", "com_ax", "com_ay",
    "com_offset_x", "com_offset_y", "ext_force_x", "ext_force_y", "zmp_x", "zmp_y", "alpha",
    "contact_left", "contact_right", "est_left_x", "est_left_y", "est_right_x", "est_right_y",
    "meas_left_x", "meas_left_y", "meas_right_x", "meas_right_y",
    "slip_left_x", "slip_left_y", "slip_right_x", "slip_right_y", "slip_left", "slip_right",
]  # fmt: skip


def _write(tmp_path: Path, analysis: Analysis) -> list[Path]:
    job = OutputJob(analysis=analysis, out_dir=tmp_path, stem="walk", log_path=tmp_path / "walk.mcap")
    return write(job)


def test_columns_exact_and_in_order(tmp_path: Path, analysis: Analysis) -> None:
    slip, _ = _write(tmp_path, analysis)
    assert slip.name == "walk.slip.csv"
    header = slip.read_text().splitlines()[0]
    assert header.split(",") == DESIGN_COLUMNS == list(SLIP_COLUMNS)


def test_values_round_trip(tmp_path: Path, analysis: Analysis) -> None:
    slip, _ = _write(tmp_path, analysis)
    df = pd.read_csv(slip)
    est = analysis.estimate
    assert len(df) == len(est.stamp_ns)
    assert df["stamp_ns"].dtype == np.int64
    np.testing.assert_array_equal(df["stamp_ns"].to_numpy(), est.stamp_ns)
    assert df["stamp_ns"].iloc[0] == T0
    np.testing.assert_allclose(df["time_s"], (est.stamp_ns - T0) / 1e9, rtol=0, atol=1e-12)
    pairs = {
        "com": est.com, "com_offset": est.com_offset, "ext_force": est.ext_force, "zmp": est.zmp,
        "est_left": est.est_left, "est_right": est.est_right, "meas_left": est.meas_left,
        "meas_right": est.meas_right, "slip_left": est.slip_left, "slip_right": est.slip_right,
    }  # fmt: skip
    for prefix, values in pairs.items():
        for i, axis in enumerate("xy"):
            np.testing.assert_allclose(df[f"{prefix}_{axis}"], values[:, i], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(df["com_vx"], est.com_vel[:, 0], rtol=1e-6)
    np.testing.assert_allclose(df["com_ay"], est.com_acc[:, 1], rtol=1e-6)
    np.testing.assert_allclose(df["alpha"], est.alpha, rtol=1e-6, atol=1e-9)
    for i, leg in enumerate(("left", "right")):
        assert set(df[f"contact_{leg}"].unique()) <= {0, 1}
        np.testing.assert_array_equal(df[f"contact_{leg}"].to_numpy(), est.contact[:, i].astype(int))
        np.testing.assert_array_equal(df[f"slip_{leg}"].to_numpy(), est.slipping[:, i].astype(int))


def test_nan_written_readably(tmp_path: Path, build_analysis) -> None:  # type: ignore[no-untyped-def]
    analysis = build_analysis(n=5)
    analysis.estimate.alpha[2] = np.nan
    slip, _ = _write(tmp_path, analysis)
    df = pd.read_csv(slip)
    assert np.isnan(df["alpha"].iloc[2])
    assert not np.isnan(df["alpha"].iloc[1])


def test_events_csv(tmp_path: Path, analysis: Analysis) -> None:
    _, events = _write(tmp_path, analysis)
    assert events.name == "walk.events.csv"
    rows = list(csv.reader(events.open()))
    assert tuple(rows[0]) == EVENT_COLUMNS
    assert [r[0] for r in rows[1:]] == ["left", "right"]  # time order
    left = dict(zip(rows[0], rows[1], strict=True))
    assert int(left["start_stamp_ns"]) == T0 + 10_000_000
    assert int(left["end_stamp_ns"]) == T0 + 29_000_000
    assert float(left["start_s"]) == pytest.approx(0.010)
    assert float(left["end_s"]) == pytest.approx(0.029)
    assert float(left["duration_s"]) == pytest.approx(0.019)
    assert float(left["peak_slip_n"]) == 41.5


def test_no_events_still_has_header(tmp_path: Path, build_analysis) -> None:  # type: ignore[no-untyped-def]
    a = build_analysis(n=10)
    a = Analysis(estimate=a.estimate, events=(), bias=a.bias, c_ymax=None)
    _, events = _write(tmp_path, a)
    assert events.read_text() == ",".join(EVENT_COLUMNS) + "\n"


@pytest.mark.slow  # speed is measured by benchmarks; run with -m slow
def test_300k_rows_write_fast(tmp_path: Path, build_analysis) -> None:  # type: ignore[no-untyped-def]
    write_slip_csv(tmp_path / "warm.slip.csv", build_analysis(n=10).estimate)  # imports pyarrow
    analysis = build_analysis(n=300_000)  # random values: the widest numbers, the worst case
    start = time.perf_counter()
    write_slip_csv(tmp_path / "big.slip.csv", analysis.estimate)
    elapsed = time.perf_counter() - start
    with (tmp_path / "big.slip.csv").open() as f:
        assert sum(1 for _ in f) == 300_001
    # ~1 s on an idle 2-core machine (pandas.to_csv: ~9 s); the margin is for a loaded CI box
    assert elapsed < 6.0, f"300k rows took {elapsed:.2f} s"


def test_registry() -> None:
    assert parse_formats("csv") == ("csv",)
    assert parse_formats(["CSV", "csv"]) == ("csv",)
    assert writer_module("csv").OUTPUTS == (".slip.csv", ".events.csv")
    assert parse_formats("csv,mcap,rrd,png,parquet") == ("csv", "mcap", "rrd", "png", "parquet")
    with pytest.raises(ConfigError, match=r"'xlsx'.*available: csv, mcap, rrd, png, parquet"):
        parse_formats("csv,xlsx")
    with pytest.raises(ConfigError, match="available"):
        writer_module("xlsx")
    assert [p.name for p in planned_outputs(["csv"], Path("o"), "w")] == ["w.slip.csv", "w.events.csv"]
    assert [p.name for p in planned_outputs(["mcap", "rrd", "png", "parquet"], Path("o"), "w")] == [
        "w.slip.mcap",
        "w.rrd",
        "w.png",
        "w.slip.parquet",
    ]


def test_output_stem(tmp_path: Path) -> None:
    assert output_stem(tmp_path / "walk_01.mcap") == "walk_01"
    bag = tmp_path / "rosbag2_2024_05_01"
    bag.mkdir()
    assert output_stem(bag) == "rosbag2_2024_05_01"


@pytest.mark.parametrize("rows", [1, 1000, 150_001])
def test_fast_formatter_equals_pyarrow_csv_writer(tmp_path: Path, rows: int) -> None:
    """The cast-and-join formatter writes exactly the bytes of pyarrow.csv.write_csv (float32 columns,
    -0 as 0, NaN as nan), across chunk boundaries and on the thread pool."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from vsfs_cli.writers import csv_writer

    rng = np.random.default_rng(rows)
    cols = {
        "stamp_ns": np.arange(rows, dtype=np.int64) * 1_000_000 + 1_765_000_000 * 10**9,
        "time_s": np.arange(rows) / 1000.0,
        "x": rng.normal(size=rows) * 10.0 ** rng.integers(-8, 4, size=rows),
        "flag": (rng.random(rows) < 0.5).astype(np.int8),
    }
    cols["x"][: min(rows, 3)] = [np.nan, -0.0, 1e-45][: min(rows, 3)]
    fast = b"".join(bytes(part) for part in csv_writer._format_rows(cols))
    arrays = [pa.array(v.astype(np.float32) + np.float32(0) if k == "x" else v) for k, v in cols.items()]
    sink = pa.BufferOutputStream()
    table = pa.Table.from_arrays(arrays, names=list(cols))
    pacsv.write_csv(table, sink, pacsv.WriteOptions(include_header=False, quoting_style="none"))
    assert fast == sink.getvalue().to_pybytes()


def test_analyzing_an_mcap_imports_neither_pandas_nor_scipy(tmp_path: Path) -> None:
    # pa.array, pa.scalar and str arguments to pyarrow.compute import pandas (~0.15 s);
    # scipy.signal costs ~0.9 s
    log = Path(__file__).parents[2] / "sample_logs" / "clean_gait.mcap"
    code = (
        "import sys, vsfs_cli.__main__ as m\n"
        "sys.argv = ['vsfs', 'analyze', sys.argv[1], '--out', sys.argv[2], '--format', 'csv']\n"
        "try:\n    m.main()\nexcept SystemExit:\n    pass\n"
        "print([n for n in ('pandas', 'scipy') if n in sys.modules], file=sys.stderr)"
    )
    run = subprocess.run(
        [sys.executable, "-c", code, str(log), str(tmp_path)], capture_output=True, text=True
    )
    assert (tmp_path / "clean_gait.slip.csv").exists(), run.stderr
    assert run.stderr.strip().splitlines()[-1] == "[]"
