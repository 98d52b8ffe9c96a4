"""Issue 14: results a user can trust. Outputs of one name come from one run, the config matches the
log's own robot or says so, the summary records what was used."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options
from vsfs_cli.engine.record import fresh_outputs
from vsfs_cli.writers.csv_writer import EVENT_COLUMNS

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
MCAP = SAMPLES / "slow_gait_slips.mcap"


@pytest.fixture
def alone(tmp_path: Path) -> Path:
    """The sample MCAP alone in a folder (its metadata: 114 kg, 0.8 m), no vsfs.toml."""
    log = tmp_path / "logs" / "walk.mcap"
    log.parent.mkdir()
    shutil.copy(MCAP, log)
    return log


def test_a_config_that_disagrees_with_the_logs_metadata_is_warned_about(alone: Path, tmp_path: Path) -> None:
    """Item 2: a stale vsfs.toml (60 kg) beside a log whose metadata says 114 kg."""
    (alone.parent / "vsfs.toml").write_text("[robot]\nmass = 60.0\ncom_height = 0.8\n")
    result = analyze_log(alone, Options(out_dir=tmp_path / "o", formats=("csv",)))
    [warning] = [w for w in result.warnings if "metadata" in w]
    assert "mass 60 kg" in warning
    assert "114 kg" in warning
    assert str(alone.parent / "vsfs.toml") in warning
    flag = analyze_log(alone, Options(out_dir=tmp_path / "o", formats=("csv",), mass=100.0))
    assert any("mass 100 kg from --mass" in w and "114 kg" in w for w in flag.warnings)
    same = analyze_log(alone, Options(out_dir=tmp_path / "o", formats=("csv",), mass=115.0))
    assert not [w for w in same.warnings if "metadata" in w]  # within a few percent


def test_a_flag_that_disagrees_with_the_config_file_is_warned_about(alone: Path, tmp_path: Path) -> None:
    """Issue 20: the flag wins over the vsfs.toml beside the log, and says so once, with both values."""
    (alone.parent / "vsfs.toml").write_text("[robot]\nmass = 114.0\ncom_height = 0.8\nc_ymax = 0.09\n")
    options = Options(out_dir=tmp_path / "o", formats=("csv",), com_height=0.7, c_ymax=0.05, mass=115.0)
    result = analyze_log(alone, options)
    toml = alone.parent / "vsfs.toml"
    [height] = [
        w for w in result.warnings if w.startswith("com_height 0.7 m from --com-height disagrees with 0.8")
    ]
    assert f"in {toml}; the analysis uses --com-height's 0.7 m" in height
    assert [
        w for w in result.warnings if w.startswith("c_ymax 0.05 m from the c_ymax option disagrees with 0.09")
    ]
    assert not [
        w for w in result.warnings if w.startswith("mass")
    ]  # 115 against 114 kg: within a few percent
    assert result.robot.com_height == 0.7
    again = analyze_log(alone, Options(out_dir=tmp_path / "o", formats=("csv",), com_height=0.8))
    assert not [w for w in again.warnings if "disagrees" in w]


def test_an_imu_frame_other_than_the_messages_is_warned_about(alone: Path, tmp_path: Path) -> None:
    (alone.parent / "vsfs.toml").write_text('[channels]\nimu_frame = "imu_mount"\n')
    result = analyze_log(alone, Options(out_dir=tmp_path / "o", formats=("csv",)))
    [warning] = [w for w in result.warnings if "imu_frame" in w]
    assert "'imu_mount'" in warning
    assert warning.endswith("the analysis uses 'imu_mount'")


def test_outputs_of_another_configuration_are_removed_not_left_beside_new_ones(
    alone: Path, tmp_path: Path
) -> None:
    """Item 3: after `analyze --slip-threshold 40 --format csv`, no 15 N .rrd or .slip.mcap remains."""
    out = tmp_path / "o"
    first = analyze_log(alone, Options(out_dir=out, formats=("csv", "mcap")))
    assert (out / "walk.slip.mcap").is_file()
    second = analyze_log(alone, Options(out_dir=out, formats=("csv",), slip_threshold=40.0))
    assert not (out / "walk.slip.mcap").exists()
    assert any("removed" in w and "walk.slip.mcap" in w for w in second.warnings)
    assert {p.name for p in out.iterdir() if not p.name.endswith(".vsfs-run.json")} == {
        p.name for p in second.outputs
    }
    assert first.outputs != second.outputs


def test_outputs_of_the_same_run_are_kept_and_reused(alone: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    analyze_log(alone, Options(out_dir=out, formats=("csv", "mcap")))
    again = analyze_log(alone, Options(out_dir=out, formats=("csv",)))
    assert (out / "walk.slip.mcap") in again.kept  # same input and configuration: still valid
    assert (out / "walk.slip.mcap") not in again.outputs  # ... but not written by this run (issue 21)
    assert fresh_outputs(alone, Options(out_dir=out)) is not None


def test_reuse_needs_the_same_input_and_configuration(alone: Path, tmp_path: Path) -> None:
    """Item 3: `vsfs view` reused a recording by file time alone: a new --mass, an edited vsfs.toml,
    another log of the same name."""
    out = tmp_path / "o"
    analyze_log(alone, Options(out_dir=out, formats=("rrd",)))
    assert fresh_outputs(alone, Options(out_dir=out)) is not None
    assert fresh_outputs(alone, Options(out_dir=out, mass=100.0)) is None
    (alone.parent / "vsfs.toml").write_text("[detect]\nslip_threshold = 30.0\n")
    assert fresh_outputs(alone, Options(out_dir=out)) is None
    (alone.parent / "vsfs.toml").unlink()
    other = alone.parent / "elsewhere" / "walk.mcap"
    other.parent.mkdir()
    shutil.copy(SAMPLES / "clean_gait.mcap", other)
    assert fresh_outputs(other, Options(out_dir=out)) is None


def test_the_summary_records_the_values_and_topics_used(alone: Path, tmp_path: Path) -> None:
    """Item 6: no `slip_release: null`, `contact_on: null`, `channels.imu: null`."""
    result = analyze_log(alone, Options(out_dir=tmp_path / "o", formats=("csv",)))
    used = json.loads((tmp_path / "o" / "walk.summary.json").read_text())["parameters"]
    assert used["detect"]["slip_release"] == pytest.approx(7.5)
    weight = 114.0 * 9.806
    assert used["detect"]["contact_on"] == pytest.approx(0.08 * weight)
    assert used["detect"]["contact_off"] == pytest.approx(0.04 * weight)
    assert used["channels"]["imu"] == "/imu/data"
    assert (used["channels"]["left"], used["channels"]["right"]) == (
        "/left_foot/wrench",
        "/right_foot/wrench",
    )
    assert used["channels"]["zmp"] == "/zmp"
    assert used["robot"]["mass"] == result.robot.mass


def test_the_events_table_and_summary_are_always_written(alone: Path, tmp_path: Path) -> None:
    """Item 6: `--format png,parquet` wrote no events table and left an older .parquet in place."""
    out = tmp_path / "o"
    analyze_log(alone, Options(out_dir=out, formats=("parquet",), mass=100.0))
    result = analyze_log(alone, Options(out_dir=out, formats=("png",)))
    assert (out / "walk.events.csv").is_file()
    assert (out / "walk.summary.json").is_file()
    assert not (out / "walk.slip.parquet").exists()
    assert out / "walk.events.csv" in result.outputs


def test_summary_events_use_the_events_csv_names(alone: Path, tmp_path: Path) -> None:
    """Item 6: one set of names for an event, in events.csv and summary.json."""
    out = tmp_path / "o"
    analyze_log(alone, Options(out_dir=out, formats=("csv",)))
    table = pd.read_csv(out / "walk.events.csv")
    events = json.loads((out / "walk.summary.json").read_text())["events"]
    assert len(events) == len(table) > 0
    for row, event in zip(table.to_dict("records"), events, strict=True):
        assert tuple(event) == EVENT_COLUMNS
        for key in EVENT_COLUMNS:
            if key in ("leg", "phase"):
                assert event[key] == row[key]
            elif row[key] != row[key]:  # NaN in the table (no kinematics): null in the JSON
                assert event[key] is None
            else:
                assert event[key] == pytest.approx(row[key])


# --- the CLI side of items 3 and 4 -------------------------------------------------------------------


def _vsfs(*args: str):
    from typer.testing import CliRunner

    from vsfs_cli.cli.app import app

    return CliRunner().invoke(app, [str(a) for a in args])


def test_view_reuses_a_recording_only_for_the_same_input_and_config(alone: Path, tmp_path: Path) -> None:
    """Item 3: `vsfs view LOG --mass 100`, an edited vsfs.toml, another log of the same name all said
    `reusing …rrd`."""
    out = tmp_path / "o"
    view = ("view", "--no-open", "--out", out)
    assert _vsfs(*view, alone).stdout.startswith("wrote ")
    assert _vsfs(*view, alone).stdout.startswith("reusing ")
    assert _vsfs(*view, alone, "--mass", "100").stdout.startswith("wrote ")
    (alone.parent / "vsfs.toml").write_text("[detect]\nslip_threshold = 30.0\n")
    assert _vsfs(*view, alone).stdout.startswith("wrote ")
    assert _vsfs(*view, alone).stdout.startswith("reusing ")
    other = alone.parent / "elsewhere" / "walk.mcap"
    other.parent.mkdir()
    shutil.copy(SAMPLES / "clean_gait.mcap", other)
    assert _vsfs(*view, other).stdout.startswith("wrote ")


@pytest.mark.parametrize(
    ("flag", "topic", "says"),
    [
        ("--imu", "/imu/dat", "/imu/dat"),
        ("--left", "/right_foot/wrench", "right"),
        ("--zmp", "/imu/data", "ZMP"),
    ],
)
def test_info_checks_the_mapping_as_analyze_does(alone: Path, flag: str, topic: str, says: str) -> None:
    """Item 4: a mistyped or wrong channel flag made `info` exit 0 showing no problem."""
    info = _vsfs("info", alone, flag, topic)
    analyze = _vsfs("analyze", alone, flag, topic, "--format", "csv", "--out", alone.parent / "o")
    assert analyze.exit_code == 3
    assert info.exit_code == 3, info.output
    assert "CHANNEL" in info.stdout  # the table is still shown
    [line] = [x for x in info.stderr.splitlines() if x.startswith("vsfs: error:")]
    assert says in line
