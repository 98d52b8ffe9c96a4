from __future__ import annotations

import csv
import dataclasses
import re
import subprocess
import sys
import time
from decimal import Decimal
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vsfs_cli.errors import ConfigError
from vsfs_cli.model.signals import Analysis
from vsfs_cli.writers import OutputJob, output_stem, parse_formats, planned_outputs, writer_module
from vsfs_cli.writers.csv_writer import EVENT_COLUMNS, SLIP_COLUMNS, write, write_slip_csv

T0 = 1_700_000_000_123_000_000  # the first stamp of conftest.make_analysis

# The README's slip CSV columns, written out again on purpose (not imported), in order.
DESIGN_COLUMNS = [
    "stamp_ns", "time_s", "com_x", "com_y", "com_vx", "com_vy", "com_ax", "com_ay",
    "com_offset_x", "com_offset_y", "ext_force_x", "ext_force_y", "zmp_x", "zmp_y", "alpha",
    "contact_left", "contact_right", "est_left_x", "est_left_y", "est_right_x", "est_right_y",
    "meas_left_x", "meas_left_y", "meas_right_x", "meas_right_y",
    "slip_left_x", "slip_left_y", "slip_right_x", "slip_right_y", "slip_left", "slip_right",
    # §5: the fused detector's evidence
    "vel_left_x", "vel_left_y", "vel_right_x", "vel_right_y", "traction_left", "traction_right",
    "score_left", "score_right",
]  # fmt: skip


def _write(tmp_path: Path, analysis: Analysis) -> list[Path]:
    job = OutputJob(analysis=analysis, out_dir=tmp_path, stem="walk", log_path=tmp_path / "walk.mcap")
    return write(job)


def test_columns_exact_and_in_order(tmp_path: Path, analysis: Analysis) -> None:
    slip, _, _ = _write(tmp_path, analysis)
    assert slip.name == "walk.slip.csv"
    header = slip.read_text().splitlines()[0]
    assert header.split(",") == DESIGN_COLUMNS == list(SLIP_COLUMNS)


# the written precision: 6 decimals (m, m/s, m/s², alpha), 4 (N); half a unit in the last place,
# plus the float64 rounding of parsing the text back
HALF_UM, HALF_DN = 0.5e-6 * (1 + 1e-9), 0.5e-4 * (1 + 1e-9)
METRE_COLUMNS = [
    c for c in DESIGN_COLUMNS if c.startswith(("com_", "zmp_", "vel_", "traction_", "score_")) or c == "alpha"
]
NEWTON_COLUMNS = [
    c for c in DESIGN_COLUMNS if c.startswith(("ext_force_", "est_", "meas_", "slip_")) and c[-2] == "_"
]
INTEGER_COLUMNS = ["stamp_ns", "contact_left", "contact_right", "slip_left", "slip_right"]


def test_every_column_has_one_precision() -> None:
    groups = METRE_COLUMNS + NEWTON_COLUMNS + INTEGER_COLUMNS + ["time_s"]
    assert sorted(groups) == sorted(DESIGN_COLUMNS)
    assert len(set(groups)) == len(groups)


def _expected_columns(est) -> dict[str, np.ndarray]:  # type: ignore[no-untyped-def]
    """The table's columns from the Estimate, built here on purpose (not with slip_columns)."""
    cols = {"stamp_ns": est.stamp_ns, "time_s": (est.stamp_ns - est.stamp_ns[:1]) / 1e9}
    pairs = {
        "com_": (est.com, "x", "y"), "com_v": (est.com_vel, "x", "y"), "com_a": (est.com_acc, "x", "y"),
        "com_offset_": (est.com_offset, "x", "y"), "ext_force_": (est.ext_force, "x", "y"),
        "zmp_": (est.zmp, "x", "y"), "est_left_": (est.est_left, "x", "y"),
        "est_right_": (est.est_right, "x", "y"), "meas_left_": (est.meas_left, "x", "y"),
        "meas_right_": (est.meas_right, "x", "y"), "slip_left_": (est.slip_left, "x", "y"),
        "slip_right_": (est.slip_right, "x", "y"), "vel_left_": (est.vel_left, "x", "y"),
        "vel_right_": (est.vel_right, "x", "y"), "traction_": (est.traction, "left", "right"),
        "score_": (est.score, "left", "right"),
    }  # fmt: skip
    for prefix, (values, *axes) in pairs.items():
        for i, axis in enumerate(axes):
            cols[prefix + axis] = values[:, i]
    cols["alpha"] = est.alpha
    for i, leg in enumerate(("left", "right")):
        cols[f"contact_{leg}"] = est.contact[:, i].astype(int)
        cols[f"slip_{leg}"] = est.slipping[:, i].astype(int)
    return cols


def _assert_table(df: pd.DataFrame, est) -> None:  # type: ignore[no-untyped-def]
    expected = _expected_columns(est)
    assert list(df.columns) == DESIGN_COLUMNS
    assert len(df) == len(est.stamp_ns)
    if not len(df):
        return  # pandas reads the columns of a header-only file as text
    for name in DESIGN_COLUMNS:
        got, want = df[name].to_numpy(), expected[name]
        if name in METRE_COLUMNS or name in NEWTON_COLUMNS:
            tol = HALF_UM if name in METRE_COLUMNS else HALF_DN
            np.testing.assert_allclose(got, want, rtol=0, atol=tol, err_msg=name)
        elif name == "time_s":
            np.testing.assert_array_equal(got, want)  # exact decimals: parses to the same double
        else:
            np.testing.assert_array_equal(got, want, err_msg=name)


def test_values_round_trip(tmp_path: Path, analysis: Analysis) -> None:
    slip, _, _ = _write(tmp_path, analysis)
    df = pd.read_csv(slip)
    est = analysis.estimate
    assert df["stamp_ns"].dtype == np.int64
    assert df["stamp_ns"].iloc[0] == T0
    for leg in ("left", "right"):
        assert set(df[f"contact_{leg}"].unique()) <= {0, 1}
    _assert_table(df, est)


@pytest.mark.parametrize("rows", [0, 1, 3 * 4096 + 7])
def test_sizes_and_chunk_boundaries_read_back(tmp_path: Path, build_analysis, rows: int) -> None:  # type: ignore[no-untyped-def]
    """0 and 1 rows, and rows across chunk boundaries (formatted on the thread pool), read back by
    pandas and by the csv module as the right numbers."""
    from vsfs_cli.writers import csv_format

    assert 2 * csv_format._CHUNK_ROWS < 3 * 4096 + 7
    est = build_analysis(n=rows, seed=rows).estimate
    est.com[:, 0] += np.linspace(0, 150.0, rows)  # walking away from the origin: same resolution
    path = write_slip_csv(tmp_path / "walk.slip.csv", est)
    _assert_table(pd.read_csv(path), est)
    with path.open(newline="") as f:
        rows_read = list(csv.reader(f))
    assert rows_read[0] == DESIGN_COLUMNS
    assert len(rows_read) == rows + 1
    expected = _expected_columns(est)
    for r, row in enumerate(rows_read[1:]):
        assert len(row) == len(DESIGN_COLUMNS)
        assert int(row[0]) == est.stamp_ns[r]
        assert abs(float(row[2]) - expected["com_x"][r]) <= HALF_UM
        assert abs(float(row[17]) - expected["est_left_x"][r]) <= HALF_DN
        assert int(row[DESIGN_COLUMNS.index("slip_right")]) == expected["slip_right"][r]


def test_text_has_fixed_decimals_per_unit(tmp_path: Path, build_analysis) -> None:  # type: ignore[no-untyped-def]
    est = build_analysis(n=20).estimate
    est.com[3, 0], est.com[4, 0], est.alpha[5] = -1e-9, -0.0, 0.0  # round to zero: no "-0.000000"
    path = write_slip_csv(tmp_path / "walk.slip.csv", est)
    header, *lines = path.read_text().splitlines()
    names = header.split(",")
    for line in lines:
        for name, text in zip(names, line.split(","), strict=True):
            if name in METRE_COLUMNS:  # traction: nan out of contact
                assert re.fullmatch(r"-?\d+\.\d{6}", text) or (
                    name.startswith("traction") and text == "nan"
                ), (
                    name,
                    text,
                )
            elif name in NEWTON_COLUMNS:
                assert re.fullmatch(r"-?\d+\.\d{4}", text), (name, text)
            elif name == "time_s":
                assert re.fullmatch(r"\d+\.\d{3}", text), (name, text)
            else:
                assert re.fullmatch(r"\d+", text), (name, text)
            assert not re.fullmatch(r"-0\.0*", text), (name, text)
    assert lines[3].split(",")[2] == lines[4].split(",")[2] == "0.000000"
    assert [line.split(",")[1] for line in lines[:3]] == ["0.000", "0.001", "0.002"]


@pytest.mark.parametrize(
    ("step_ns", "decimals"), [(1_000_000, 3), (100_000, 4), (2_500_000, 4), (1, 9), (20_000_000, 3)]
)
def test_time_s_exact_fewest_decimals(tmp_path: Path, build_analysis, step_ns: int, decimals: int) -> None:  # type: ignore[no-untyped-def]
    est = build_analysis(n=50).estimate
    stamp = T0 + np.arange(50, dtype=np.int64) * step_ns
    est = dataclasses.replace(est, stamp_ns=stamp)
    path = write_slip_csv(tmp_path / "walk.slip.csv", est)
    texts = [line.split(",")[1] for line in path.read_text().splitlines()[1:]]
    assert {len(t.split(".")[1]) for t in texts} == {decimals}
    for text, ns in zip(texts, stamp - T0, strict=True):
        assert Decimal(text) == Decimal(int(ns)) / 10**9


def test_nan_written_readably(tmp_path: Path, build_analysis) -> None:  # type: ignore[no-untyped-def]
    analysis = build_analysis(n=5)
    analysis.estimate.alpha[2] = np.nan
    analysis.estimate.com[1] = [np.inf, -np.inf]
    analysis.estimate.meas_left[3, 1] = -np.nan
    slip, _, _ = _write(tmp_path, analysis)
    lines = [line.split(",") for line in slip.read_text().splitlines()]
    column = {name: i for i, name in enumerate(lines[0])}
    assert lines[3][column["alpha"]] == "nan"
    assert lines[2][column["com_x"]] == "inf"
    assert lines[2][column["com_y"]] == "-inf"
    assert lines[4][column["meas_left_y"]] == "nan"
    df = pd.read_csv(slip)
    assert np.isnan(df["alpha"].iloc[2])
    assert not np.isnan(df["alpha"].iloc[1])
    assert df["com_x"].iloc[1] == np.inf
    assert df["com_y"].iloc[1] == -np.inf


def test_events_csv(tmp_path: Path, analysis: Analysis) -> None:
    _, events, _ = _write(tmp_path, analysis)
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
    _, events, _ = _write(tmp_path, a)
    assert events.read_text() == ",".join(EVENT_COLUMNS) + "\n"


@pytest.mark.slow  # speed is measured by benchmarks; run with -m slow
def test_300k_rows_write_fast(tmp_path: Path, build_analysis) -> None:  # type: ignore[no-untyped-def]
    write_slip_csv(tmp_path / "warm.slip.csv", build_analysis(n=10).estimate)  # warm the imports
    analysis = build_analysis(n=300_000)  # random values: the widest numbers, the worst case
    start = time.perf_counter()
    write_slip_csv(tmp_path / "big.slip.csv", analysis.estimate)
    elapsed = time.perf_counter() - start
    with (tmp_path / "big.slip.csv").open() as f:
        assert sum(1 for _ in f) == 300_001
    # ~0.3 s on an idle 2-core machine (pandas.to_csv: ~9 s); the margin is for a loaded CI box
    assert elapsed < 6.0, f"300k rows took {elapsed:.2f} s"


def test_registry() -> None:
    assert parse_formats("csv") == ("csv",)
    assert parse_formats(["CSV", "csv"]) == ("csv",)
    assert writer_module("csv").OUTPUTS == (".slip.csv", ".events.csv", ".steps.csv")
    assert parse_formats("csv,mcap,rrd,png,parquet") == ("csv", "mcap", "rrd", "png", "parquet")
    with pytest.raises(ConfigError, match=r"'xlsx'.*available: csv, mcap, rrd, png, parquet"):
        parse_formats("csv,xlsx")
    with pytest.raises(ConfigError, match="available"):
        writer_module("xlsx")
    assert [p.name for p in planned_outputs(["csv"], Path("o"), "w")] == [
        "w.slip.csv",
        "w.events.csv",
        "w.steps.csv",
    ]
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


def _assert_fixed_point(text: str, v: float, decimals: int) -> None:
    """text is Python's f"{v:.{decimals}f}" (with "-0.000000" as "0.000000"), except where rint(v * 10**d)
    and exact-decimal rounding legitimately differ: v * 10**d rounded to float64 may cross a half when
    it lies within its own rounding error of one. There the written value must be within half a unit
    in the last place plus that rounding error, |v| * 2**-53, of v (checked in exact decimals)."""
    python = f"{v:.{decimals}f}"
    if float(python) == 0:
        python = python.removeprefix("-")
    exact = Decimal(v) * 10**decimals
    distance_to_half = abs(exact - exact.to_integral_value(rounding="ROUND_FLOOR") - Decimal("0.5"))
    if distance_to_half > abs(exact) * Decimal(2) ** -52:
        assert text == python, (v, decimals)
    else:
        limit = Decimal("0.5") * Decimal(10) ** -decimals + abs(Decimal(v)) * Decimal(2) ** -53
        assert abs(Decimal(text) - Decimal(v)) <= limit, (v, text)


def _format(columns: list[tuple[np.ndarray, int]]) -> list[list[str]]:
    from vsfs_cli.writers.csv_format import format_rows

    text = b"".join(bytes(part) for part in format_rows(columns)).decode()
    assert text == "" or text.endswith("\n")
    return [line.split(",") for line in text.splitlines()]


@pytest.mark.parametrize("decimals", [4, 6])
def test_fixed_point_matches_python_formatting(decimals: int) -> None:
    """Random values of both signs from 1e-9 to 1e11, exact halves, zeros, NaN, inf and values beyond
    the int64 path (Python's own formatting), over several chunks on the thread pool."""
    rng = np.random.default_rng(decimals)
    n = 3 * 4096 + 11
    v = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-9, 11, n)
    specials = [0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 1e12, -1e12, 1e15, -3.5e20, 1e300, 5e-324]
    v[: len(specials)] = specials
    halves = (rng.integers(-(10**7), 10**7, 200) + 0.5) / 2 ** rng.integers(0, 6, 200)  # exact in binary
    v[100:300] = halves / 10**decimals  # k.5 units, as close to exact halves as float64 gets
    v[300:500] = rng.integers(-999, 1000, 200) + 0.5  # exact halves of the integer part
    v[500:700] = rng.choice([-1.0, 1.0], 200) * 0.5 * 10.0**-decimals  # round to 0 (half even)
    v[700::5] = rng.choice(specials, len(v[700::5]))  # many, in every chunk: formatted once each
    rows = _format([(v, decimals), (v[::-1].copy(), decimals)])
    assert len(rows) == n
    for (first, second), a, b in zip(rows, v, v[::-1], strict=True):
        for text, value in ((first, a), (second, b)):
            if np.isnan(value):
                assert text == "nan"
            elif np.isinf(value):
                assert text == ("inf" if value > 0 else "-inf")
            else:
                _assert_fixed_point(text, float(value), decimals)
                assert not re.fullmatch(r"-0\.0*", text)
    assert rows[6][0] == f"{1e12:.{decimals}f}"
    assert rows[10][0] == f"{1e300:.{decimals}f}"


def test_integers_exact() -> None:
    """int64 over its whole range (INT64_MIN by Python), small flags, and fixed-point integers."""
    rng = np.random.default_rng(7)
    n = 2 * 4096 + 3
    big = rng.integers(np.iinfo(np.int64).min, np.iinfo(np.int64).max, n, dtype=np.int64, endpoint=True)
    big[:5] = [np.iinfo(np.int64).min, np.iinfo(np.int64).max, 0, -1, 10**18]
    flags = (rng.random(n) < 0.5).astype(np.int8)
    small = rng.integers(-5, 5000, n)  # negatives and 4 digits: not the one-word path
    scaled = rng.integers(-(10**12), 10**12, n) // 10 ** rng.integers(0, 12, n)
    rows = _format([(big, 0), (flags, 0), (small, 0), (scaled, 3), (scaled, 9), (flags, 0)])
    assert len(rows) == n
    for i, row in enumerate(rows):
        assert row[:3] == [str(int(big[i])), str(int(flags[i])), str(int(small[i]))]
        assert row[3] == f"{Decimal(int(scaled[i])).scaleb(-3):f}"
        assert row[4] == f"{Decimal(int(scaled[i])).scaleb(-9):f}"
        assert row[5] == str(int(flags[i]))
    assert _format([(np.array([5, -5, 0, -1234, np.iinfo(np.int64).min]), 3)]) == [
        ["0.005"],
        ["-0.005"],
        ["0.000"],
        ["-1.234"],
        ["-9223372036854775.808"],
    ]


def test_no_rows() -> None:
    assert _format([(np.zeros(0), 6), (np.zeros(0, dtype=np.int64), 0)]) == []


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
