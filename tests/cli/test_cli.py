"""The CLI over stubbed stages: exit codes, one-line errors, text and JSON output."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.engine import compute as compute_stage
from vsfs_cli.engine import inspect as inspect_stage
from vsfs_cli.engine import read as read_stage
from vsfs_cli.errors import InputError
from vsfs_cli.model.signals import Analysis, Channel, Estimate, RawLog, Signals, SlipEvent, TopicInfo
from vsfs_cli.readers import Inspection

runner = CliRunner()
T0 = 1_765_000_000_000_000_000
N = 500


def _raw(path: Path, metadata: dict[str, str] | None = None) -> RawLog:
    empty = Channel("/x", "t", np.zeros(0, np.int64), np.zeros(0, np.int64), {})
    return RawLog(str(path), {"imu": empty}, metadata or {}, warnings=("IMU has no orientation",))


def _signals() -> Signals:
    z3 = np.zeros((N, 3))
    return Signals(
        stamp_ns=T0 + np.arange(N, dtype=np.int64) * 1_000_000,
        imu_acc=z3, imu_quat=None, left_force=z3, right_force=z3, zmp=np.zeros((N, 2)),
    )  # fmt: skip


def _analysis(sig: Signals) -> Analysis:
    z2 = np.zeros((N, 2))
    contact = np.ones((N, 2), dtype=bool)
    slipping = np.zeros((N, 2), dtype=bool)
    slipping[100:150, 0] = True
    est = Estimate(
        stamp_ns=sig.stamp_ns, com=z2, com_vel=z2, com_acc=z2, com_offset=z2, ext_force=z2, zmp=z2,
        alpha=np.zeros(N), contact=contact, phase=np.zeros(N, np.int8), est_left=z2, est_right=z2,
        meas_left=z2, meas_right=z2, slip_left=z2, slip_right=z2, slipping=slipping,
    )  # fmt: skip
    event = SlipEvent("left", T0 + 100_000_000, T0 + 149_000_000, 42.0)
    return Analysis(estimate=est, events=(event,), bias=np.zeros(2), c_ymax=None)


@pytest.fixture
def stages(monkeypatch: pytest.MonkeyPatch) -> dict[str, object]:
    """Replace read/align/estimate by stubs; returns what the stubs saw."""
    seen: dict[str, object] = {"metadata": {}}

    def read(path: Path, channels: object, meter: object = None) -> RawLog:
        seen["channels"] = channels
        return _raw(path, seen["metadata"])  # type: ignore[arg-type]

    def estimate(sig: Signals, robot: object, filt: object, detect: object) -> Analysis:
        seen["robot"], seen["detect"] = robot, detect
        return _analysis(sig)

    monkeypatch.setattr(read_stage, "_read_log", read)
    monkeypatch.setattr(compute_stage, "_to_grid", lambda raw, channels, *a: _signals())
    monkeypatch.setattr(compute_stage, "_analyze_signals", estimate)
    return seen


@pytest.fixture
def log(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)  # no stray vsfs.toml from the working directory; outputs land here
    path = tmp_path / "logs" / "walk.mcap"
    path.parent.mkdir()
    path.write_bytes(b"")
    return path


def _stderr_lines(result) -> list[str]:  # type: ignore[no-untyped-def]
    return result.stderr.strip().splitlines()


def test_help_lists_commands() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in ("analyze", "info", "simulate"):
        assert command in result.stdout


def test_version() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.startswith("vsfs ")


def test_analyze_text(stages: dict[str, object], log: Path) -> None:
    result = runner.invoke(app, ["analyze", str(log), "--mass", "40", "--com-height", "0.8"])
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "left" in out
    assert "1 slip event" in out
    assert "peak 42.0 N" in out
    assert "right" in out
    assert "0 slip events" in out
    assert "in contact 0.50 s" in out
    for name in ("walk.slip.csv", "walk.events.csv", "walk.summary.json"):
        assert name in out
        assert (log.parent.parent / "vsfs_out" / name).is_file()
    assert "vsfs: warning: IMU has no orientation" in result.stderr


def test_analyze_json_and_flags(stages: dict[str, object], log: Path, tmp_path: Path) -> None:
    (log.parent / "vsfs.toml").write_text(
        "[robot]\nmass = 40\ncom_height = 0.8\n[detect]\nslip_threshold = 9\n"
    )
    args = ["analyze", str(log), "--out", str(tmp_path / "o"), "--json", "--mass", "55", "--split", "alpha",
            "--imu", "/my/imu", "--time-source", "log", "--min-slip-duration", "0.05"]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["legs"]["left"]["events"] == 1
    assert data["parameters"]["robot"]["mass"] == 55.0  # flag beats file
    assert data["parameters"]["robot"]["com_height"] == 0.8  # file
    assert data["parameters"]["detect"]["slip_threshold"] == 9.0
    assert data["split"] == "alpha"
    assert stages["robot"].mass == 55.0  # type: ignore[attr-defined]
    assert stages["channels"].imu == "/my/imu"  # type: ignore[attr-defined]
    assert stages["channels"].time_source == "log"  # type: ignore[attr-defined]
    assert data == json.loads((tmp_path / "o" / "walk.summary.json").read_text())


def test_mass_from_log_metadata(stages: dict[str, object], log: Path) -> None:
    stages["metadata"] = {"mass": "33", "com_height": "0.7"}
    result = runner.invoke(app, ["analyze", str(log), "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["parameters"]["robot"]["mass"] == 33.0


def test_missing_mass_exit_2_one_line(stages: dict[str, object], log: Path) -> None:
    result = runner.invoke(app, ["analyze", str(log), "--com-height", "0.8"])
    assert result.exit_code == 2
    lines = _stderr_lines(result)
    assert len(lines) == 1
    assert lines[0].startswith("vsfs: error: ")
    assert "--mass" in lines[0]
    assert "[robot] mass" in lines[0]
    assert "Traceback" not in result.output


def test_missing_file_exit_3_one_line(tmp_path: Path) -> None:
    result = runner.invoke(app, ["analyze", str(tmp_path / "nope.mcap"), "--mass", "1", "--com-height", "1"])
    assert result.exit_code == 3
    assert _stderr_lines(result) == [f"vsfs: error: log {tmp_path / 'nope.mcap'} not found; check the path"]


def test_missing_channel_exit_3(monkeypatch: pytest.MonkeyPatch, log: Path) -> None:
    def read(path: Path, channels: object, meter: object = None) -> RawLog:
        raise InputError(f"{path}: no IMU channel (sensor_msgs/msg/Imu); choose one with --imu TOPIC")

    monkeypatch.setattr(read_stage, "_read_log", read)
    result = runner.invoke(app, ["analyze", str(log), "--mass", "40", "--com-height", "0.8"])
    assert result.exit_code == 3
    lines = _stderr_lines(result)
    assert len(lines) == 1
    assert "no IMU channel" in lines[0]
    assert lines[0].startswith("vsfs: error: ")


def test_unexpected_error_one_line_and_debug_traceback(monkeypatch: pytest.MonkeyPatch, log: Path) -> None:
    def read(path: Path, channels: object, meter: object = None) -> RawLog:
        raise ZeroDivisionError("oops\nsecond line")

    monkeypatch.setattr(read_stage, "_read_log", read)
    args = ["analyze", str(log), "--mass", "40", "--com-height", "0.8"]
    result = runner.invoke(app, args)
    assert result.exit_code == 3
    assert _stderr_lines(result) == [
        "vsfs: error: unexpected ZeroDivisionError: oops second line (rerun with --debug for the traceback)"
    ]
    for debug_args in ([*args, "--debug"], ["--debug", *args]):
        result = runner.invoke(app, debug_args)
        assert result.exit_code == 3
        assert "Traceback" in result.stderr
        assert result.stderr.strip().splitlines()[-1].startswith("vsfs: error: unexpected ZeroDivisionError")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["--format", "pdf"],
            "unknown or unavailable output format 'pdf'; available: csv, mcap, rrd, png, parquet",
        ),
        (["--split", "beta"], "--split 'beta': choose one of alpha, fz"),
        (["--mass", "-2"], "--mass -2: must be greater than 0"),
        (["--config", "missing.toml"], "config file missing.toml not found"),
    ],
)
def test_usage_errors_exit_2(stages: dict[str, object], log: Path, extra: list[str], message: str) -> None:
    result = runner.invoke(app, ["analyze", str(log), "--com-height", "0.8", *extra])
    assert result.exit_code == 2
    lines = _stderr_lines(result)
    assert len(lines) == 1
    assert message in lines[0]


def test_bad_config_file_exit_2(stages: dict[str, object], log: Path) -> None:
    (log.parent / "vsfs.toml").write_text("[filter]\ntau1 = 0.01\n")
    result = runner.invoke(app, ["analyze", str(log)])
    assert result.exit_code == 2
    (line,) = _stderr_lines(result)
    assert "vsfs.toml" in line
    assert "tau1" in line


def test_typer_usage_error_is_2() -> None:
    assert runner.invoke(app, ["analyze"]).exit_code == 2
    assert runner.invoke(app, ["analyze", "x.mcap", "--mass", "heavy"]).exit_code == 2


def test_info(monkeypatch: pytest.MonkeyPatch, log: Path) -> None:
    topics = [
        TopicInfo("/imu", "sensor_msgs/msg/Imu", 1001, T0, T0 + 1_000_000_000, "imu", "auto"),
        TopicInfo("/cam", "sensor_msgs/msg/Image", 31, T0, T0 + 1_000_000_000, None, "not a VSFS input"),
    ]
    seen = {}

    def inspect(path: Path, channels: object) -> Inspection:
        seen["channels"] = channels
        return Inspection(str(path), "mcap", tuple(topics), {}, ())

    monkeypatch.setattr(inspect_stage, "_inspect", inspect)
    result = runner.invoke(app, ["info", str(log), "--imu", "/imu"])
    assert result.exit_code == 0, result.output
    facts, table = result.stdout.split("\n\n", 1)  # the log's facts first (mcap info style)
    assert facts.startswith(f"file:         {log}")
    assert "messages:     1032" in facts
    header, imu, cam = table.strip().splitlines()
    assert header.split()[:3] == ["CHANNEL", "TYPE", "COUNT"]
    assert imu.split()[:6] == ["/imu", "sensor_msgs/msg/Imu", "1001", "1000.0", "1.00", "imu"]
    assert "not a VSFS input" in cam
    assert seen["channels"].imu == "/imu"  # type: ignore[attr-defined]
    data = json.loads(runner.invoke(app, ["info", str(log), "--json"]).stdout)["channels"]
    assert data[0]["rate_hz"] == 1000.0
    assert data[1]["role"] is None


def test_info_missing_file(tmp_path: Path) -> None:
    result = runner.invoke(app, ["info", str(tmp_path / "none.bag")])
    assert result.exit_code == 3
    assert len(_stderr_lines(result)) == 1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--clean", "--slip", "left:1:0.1:40"], "--clean and --slip contradict"),
        (["--imu-bias", "1,2"], "--imu-bias '1,2': give three numbers"),
        (["--steps", "0"], "--steps 0: must be greater than 0"),
    ],
)
def test_simulate_usage_errors(tmp_path: Path, args: list[str], message: str) -> None:
    result = runner.invoke(app, ["simulate", str(tmp_path / "w.mcap"), *args])
    assert result.exit_code == 2
    (line,) = _stderr_lines(result)
    assert message in line
    assert not (tmp_path / "w.mcap").exists()


def test_unwritable_out_exit_2(stages: dict[str, object], log: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "afile"
    blocker.write_text("")
    result = runner.invoke(
        app, ["analyze", str(log), "--mass", "40", "--com-height", "0.8", "--out", str(blocker)]
    )
    assert result.exit_code == 2
    (line,) = _stderr_lines(result)
    assert "cannot write outputs" in line
    assert "--out" in line
