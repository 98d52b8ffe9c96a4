"""Every output of `vsfs analyze`, end to end on the sample logs: the files are written, and what the
tools read back from them is what the slip CSV says."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.cli.viewer import rerun_executable
from vsfs_cli.writers import output_stem

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_logs"
SAMPLE = SAMPLES / "slow_gait_slips.mcap"
# every log in sample_logs/: MCAP, ROS 1 bags, CSV and ROS 2 bag directories (the *.truth*.csv files
# are ground truth, not logs)
LOGS = sorted(
    p
    for p in SAMPLES.iterdir()
    if (p.suffix in {".mcap", ".bag", ".csv"} and ".truth" not in p.name)
    or (p.is_dir() and (p / "metadata.yaml").is_file())
)
ALL_FORMATS = "csv,mcap,rrd,png,parquet"
RTOL = 1e-6  # events.csv peak_slip_n: 6 decimals
# the slip CSV's fixed decimals (MCAP and parquet hold float64): half a unit in the last place, plus
# the float64 rounding of parsing the text
HALF_UNIT = {"metre": 0.5e-6 * (1 + 1e-9), "newton": 0.5e-4 * (1 + 1e-9)}


def csv_atol(name: str) -> float:
    """How far a value of slip CSV column `name` may be from the float64 it was written from."""
    if name.startswith(("ext_force_", "est_", "meas_", "slip_")) and name[-2:] in ("_x", "_y"):
        return HALF_UNIT["newton"]
    if name.startswith(("com_", "zmp_", "vel_", "traction_", "score_")) or name == "alpha":
        return HALF_UNIT["metre"]
    return 0.0  # integers


runner = CliRunner()


def _analyze(log: Path, out: Path, *extra: str) -> list[Path]:
    result = runner.invoke(app, ["analyze", str(log), "--out", str(out), *extra])
    assert result.exit_code == 0, result.output
    return sorted(out.iterdir())


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("all_formats")
    _analyze(SAMPLE, out, "--format", ALL_FORMATS)
    return out


@pytest.fixture(scope="module")
def slip_csv(outputs: Path) -> pd.DataFrame:
    return pd.read_csv(outputs / f"{SAMPLE.stem}.slip.csv")


@pytest.fixture(scope="module")
def events_csv(outputs: Path) -> pd.DataFrame:
    return pd.read_csv(outputs / f"{SAMPLE.stem}.events.csv")


def test_every_format_is_written(outputs: Path) -> None:
    stem = SAMPLE.stem
    expected = {
        f"{stem}.slip.csv",
        f"{stem}.events.csv",
        f"{stem}.steps.csv",
        f"{stem}.summary.json",
        f"{stem}.slip.mcap",
        f"{stem}.rrd",
        f"{stem}.png",
        f"{stem}.slip.parquet",
        f"{stem}.vsfs-run.json",  # the record of the run (README, Outputs of one name ...)
    }
    written = {p.name: p.stat().st_size for p in outputs.iterdir()}
    assert set(written) == expected  # and no temporary file left behind
    assert all(size > 0 for size in written.values())


def test_default_formats_are_csv_mcap_rrd(tmp_path: Path) -> None:
    stem = SAMPLE.stem
    names = {p.name for p in _analyze(SAMPLE, tmp_path)}
    assert names == {
        f"{stem}.slip.csv",
        f"{stem}.events.csv",
        f"{stem}.steps.csv",
        f"{stem}.summary.json",
        f"{stem}.slip.mcap",
        f"{stem}.rrd",
        f"{stem}.vsfs-run.json",
    }


def _columns_of(by_topic: dict[str, list[tuple[int, object]]]) -> dict[str, np.ndarray]:
    """The slip CSV's columns as the MCAP's messages carry them."""
    cols: dict[str, np.ndarray] = {}

    def put(prefix: str, values: list[tuple[float, float]]) -> None:
        arr = np.asarray(values, dtype=float)
        cols[f"{prefix}_x"], cols[f"{prefix}_y"] = arr[:, 0], arr[:, 1]

    for leg in ("left", "right"):
        for kind, topic in (("slip", "slip"), ("est", "estimated"), ("meas", "measured")):
            put(
                f"{kind}_{leg}",
                [(m.wrench.force.x, m.wrench.force.y) for _, m in by_topic[f"/vsfs/{topic}/{leg}"]],
            )
    put("ext_force", [(m.wrench.force.x, m.wrench.force.y) for _, m in by_topic["/vsfs/external_force"]])
    put("com", [(m.point.x, m.point.y) for _, m in by_topic["/vsfs/com"]])
    put("zmp", [(m.point.x, m.point.y) for _, m in by_topic["/vsfs/zmp"]])
    contact = [m for _, m in by_topic["/vsfs/contact"]]
    cols["contact_left"] = np.array([int(m.left) for m in contact])
    cols["contact_right"] = np.array([int(m.right) for m in contact])
    cols["slip_left"] = np.array([int(m.slip_left) for m in contact])
    cols["slip_right"] = np.array([int(m.slip_right) for m in contact])
    cols["alpha"] = np.array([m.alpha for m in contact])
    com = by_topic["/vsfs/com"]
    cols["stamp_ns"] = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in com])
    cols["log_time"] = np.array([t for t, _ in com])
    return cols


def _assert_equals_csv(
    by_topic: dict[str, list[tuple[int, object]]], csv: pd.DataFrame, events: pd.DataFrame
) -> None:
    cols = _columns_of(by_topic)
    n = len(csv)
    assert all(len(v) == n for v in cols.values()), {k: len(v) for k, v in cols.items()}
    np.testing.assert_array_equal(cols.pop("stamp_ns"), csv["stamp_ns"].to_numpy())
    np.testing.assert_array_equal(cols.pop("log_time"), csv["stamp_ns"].to_numpy())
    for name, values in cols.items():
        np.testing.assert_allclose(values, csv[name].to_numpy(), rtol=0, atol=csv_atol(name), err_msg=name)
    got = [
        (m.leg, m.start.sec * 10**9 + m.start.nanosec, m.end.sec * 10**9 + m.end.nanosec, m.peak_force)
        for _, m in by_topic["/vsfs/events"]
    ]
    assert len(got) == len(events) > 0
    for (leg, start, end, peak), row in zip(got, events.itertuples(), strict=True):
        assert (leg, start, end) == (row.leg, row.start_stamp_ns, row.end_stamp_ns)
        assert peak == pytest.approx(row.peak_slip_n, rel=RTOL)


# the default run decodes the writer's MCAP so in
# tests/writers/test_mcap_writer.py::test_mcap_ros2_support_decodes_the_values
@pytest.mark.slow
def test_mcap_read_by_mcap_ros2_support_equals_the_csv(
    outputs: Path, slip_csv: pd.DataFrame, events_csv: pd.DataFrame
) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    by_topic: dict[str, list[tuple[int, object]]] = {}
    with open(outputs / f"{SAMPLE.stem}.slip.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages():
            by_topic.setdefault(channel.topic, []).append((message.log_time, msg))
    _assert_equals_csv(by_topic, slip_csv, events_csv)


# the default run decodes the writer's MCAP so in
# tests/writers/test_mcap_writer.py::test_rosbags_anyreader_decodes_the_values
@pytest.mark.slow
def test_mcap_read_by_rosbags_anyreader_equals_the_csv(
    outputs: Path, slip_csv: pd.DataFrame, events_csv: pd.DataFrame
) -> None:
    from rosbags.highlevel import AnyReader

    by_topic: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([outputs / f"{SAMPLE.stem}.slip.mcap"]) as reader:
        for conn, t, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    _assert_equals_csv(by_topic, slip_csv, events_csv)


def test_parquet_has_the_csv_columns(outputs: Path, slip_csv: pd.DataFrame) -> None:
    table = pd.read_parquet(outputs / f"{SAMPLE.stem}.slip.parquet")
    assert list(table.columns) == list(slip_csv.columns)
    assert len(table) == len(slip_csv)
    np.testing.assert_array_equal(table["stamp_ns"].to_numpy(), slip_csv["stamp_ns"].to_numpy())
    for name in table.columns:
        np.testing.assert_allclose(table[name], slip_csv[name], rtol=0, atol=csv_atol(name), err_msg=name)
    assert csv_atol("time_s") == 0.0  # exact decimals of the integer nanoseconds


def test_sample_logs_are_all_here() -> None:
    names = {p.name for p in LOGS}
    assert names >= {"slow_gait_slips.mcap", "slow_gait_slips.csv", "slow_gait_slips.bag", "clean_gait.mcap"}
    assert any(p.is_dir() for p in LOGS), "no ROS 2 bag directory among the sample logs"


@pytest.mark.parametrize("log", LOGS, ids=[p.name for p in LOGS])
def test_rrd_of_every_sample_log_verifies(tmp_path: Path, log: Path) -> None:
    _analyze(log, tmp_path, "--format", "rrd")
    rrd = tmp_path / f"{output_stem(log)}.rrd"
    done = subprocess.run(
        [rerun_executable(), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout + done.stderr
