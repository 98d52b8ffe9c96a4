"""The Python API (issue 15): `vsfs_cli.analyze`, `analyze_frame` and their `Result`.

The CLI runs the API (api.analyze_log), so what is checked here is that the two give the same files
byte for byte, the same errors with the same messages, and tables that say what the files say; that
the API prints nothing; that every public docstring example and the README's "From Python" section run.
"""

from __future__ import annotations

import doctest
import importlib
import json
import os
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import vsfs_cli
from vsfs_cli import api
from vsfs_cli.cli.app import app
from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation
from vsfs_cli.writers.csv_writer import EVENT_COLUMNS, SLIP_COLUMNS

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
SPEC = GaitSpec(steps=3, stand_start=1.0, seed=5, slips=(InjectedSlip("left", 3.2, 0.2, 45.0),))
ROBOT = {"mass": SPEC.mass, "com_height": SPEC.com_height}
# every format but rrd: Rerun gives each .rrd a fresh recording id and start time (two CLI runs differ)
BYTE_FORMATS = ("csv", "mcap", "png", "parquet", "foxglove", "plotjuggler")


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("api")
    return write_simulation(simulate(SPEC), folder / "walk.mcap")[0]


@pytest.fixture(scope="module")
def result(log: Path) -> api.Result:
    return vsfs_cli.analyze(log, **ROBOT)


def test_the_package_names_the_api_and_it_is_typed() -> None:
    assert vsfs_cli.analyze is api.analyze
    assert vsfs_cli.analyze_frame is api.analyze_frame
    assert vsfs_cli.Result is api.Result
    assert set(vsfs_cli.__all__) <= set(dir(vsfs_cli))
    assert (ROOT / "vsfs_cli" / "py.typed").is_file()
    # `vsfs_cli.analyze` is the function, never a submodule that would shadow it
    assert importlib.util.find_spec("vsfs_cli.analyze") is None
    from vsfs_cli import analyze

    assert callable(analyze)


def test_one_public_api_without_plumbing_or_typing_names() -> None:
    assert api.__all__ == vsfs_cli.__all__
    assert dir(vsfs_cli) == sorted(vsfs_cli.__all__)
    for leaked in ("Any", "TYPE_CHECKING", "annotations", "importlib"):
        assert leaked not in vars(vsfs_cli), leaked
    for plumbing in ("AnalyzeOptions", "analyze_log", "fresh_outputs", "log_inspection", "outputs_at_stake",
                     "view_dir"):  # fmt: skip
        assert plumbing not in api.__all__, plumbing
    # the CLI's helpers live in the engine (engine/record.py, engine/inspect.py), not re-exported here
    for plumbing in ("AnalyzeOptions", "fresh_outputs", "log_inspection", "outputs_at_stake", "view_dir"):
        assert not hasattr(api, plumbing), plumbing
    for name in api.__all__:
        assert getattr(vsfs_cli, name) is getattr(api, name), name


def _cli(log: Path, out: Path, *args: str) -> None:
    got = runner.invoke(app, ["analyze", str(log), "--out", str(out), "--mass", str(SPEC.mass),
                              "--com-height", str(SPEC.com_height), *args])  # fmt: skip
    assert got.exit_code == 0, got.output


def test_api_and_cli_write_the_same_bytes(log: Path, tmp_path: Path, monkeypatch) -> None:
    """Both write into `out` of their own working directory, so the summaries' output lists agree."""
    formats = ",".join(BYTE_FORMATS)
    (tmp_path / "cli").mkdir()
    (tmp_path / "py").mkdir()
    monkeypatch.chdir(tmp_path / "cli")
    _cli(log, Path("out"), "--format", formats, "--start", "0.5", "--end", "6", "--slip-threshold", "12")
    monkeypatch.chdir(tmp_path / "py")
    r = vsfs_cli.analyze(log, **ROBOT, start=0.5, end="6", slip_threshold=12.0)
    written = r.write("out", formats=formats)
    names = sorted(p.name for p in (tmp_path / "cli" / "out").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "py" / "out").iterdir())
    assert sorted(p.name for p in written) == [n for n in names if n != "walk.vsfs-run.json"]
    assert len(names) == 10  # slip, events, steps, mcap, png, parquet, two layouts, summary, run record
    for name in names:
        a, b = (tmp_path / side / "out" / name for side in ("cli", "py"))
        assert a.read_bytes() == b.read_bytes(), name


def test_rrd_is_written_by_both(log: Path, tmp_path: Path) -> None:
    _cli(log, tmp_path / "cli", "--format", "rrd")
    files = vsfs_cli.analyze(log, **ROBOT).write(tmp_path / "py", formats="rrd")
    assert files[0].name == "walk.rrd"
    assert (tmp_path / "cli" / "walk.rrd").stat().st_size > 0 < files[0].stat().st_size


@pytest.mark.parametrize(
    ("kwargs", "flags", "error"),
    [
        ({**ROBOT, "min_slip_duration": -1.0}, ["--min-slip-duration", "-1.0"], ConfigError),
        ({**ROBOT, "imu": "/nope"}, ["--imu", "/nope"], InputError),
        ({**ROBOT, "start": "99"}, ["--start", "99"], ConfigError),
        ({**ROBOT, "end": "soon"}, ["--end", "soon"], ConfigError),
        ({**ROBOT, "split": "half"}, ["--split", "half"], ConfigError),
    ],
)
def test_api_raises_the_clis_errors(log: Path, tmp_path: Path, kwargs, flags, error) -> None:
    bare = tmp_path / "bare.mcap"
    bare.write_bytes(log.read_bytes())
    with pytest.raises(error) as raised:
        vsfs_cli.analyze(bare, **kwargs)
    robot = ["--mass", str(SPEC.mass), "--com-height", str(SPEC.com_height)]
    got = runner.invoke(app, ["analyze", str(bare), "--out", str(tmp_path / "o"), *robot, *flags])
    assert got.exit_code == raised.value.exit_code == (2 if error is ConfigError else 3)
    assert f"vsfs: error: {raised.value}" in got.output


def test_missing_log_and_unknown_option(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found; check the path"):
        vsfs_cli.analyze(tmp_path / "none.mcap", **ROBOT)
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'slip_treshold'"):
        vsfs_cli.analyze(tmp_path / "none.mcap", slip_treshold=3.0)


def test_the_api_prints_nothing(log: Path, tmp_path: Path, capfd) -> None:
    r = vsfs_cli.analyze(log, **ROBOT, start=0.2)
    r.write(tmp_path, formats="csv,mcap,foxglove")
    _ = (r.slip, r.events, r.summary, r.plot())
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")


def test_slip_table_is_the_csv_at_full_precision(result: api.Result, tmp_path: Path) -> None:
    slip = result.slip
    assert slip.index.name == "time_s"
    assert tuple(slip.columns) == tuple(c for c in SLIP_COLUMNS if c != "time_s")
    result.write(tmp_path, formats="csv")
    csv = pd.read_csv(tmp_path / "walk.slip.csv")
    np.testing.assert_array_equal(csv["stamp_ns"], slip["stamp_ns"])
    np.testing.assert_allclose(csv["time_s"], slip.index, atol=5e-4)
    np.testing.assert_allclose(csv["slip_left_x"], slip["slip_left_x"], atol=5e-5)  # 4 decimals in the CSV
    np.testing.assert_allclose(csv["com_y"], slip["com_y"], atol=5e-7)  # 6 decimals
    np.testing.assert_array_equal(csv["contact_right"], slip["contact_right"])


def test_events_and_summary_are_the_files(result: api.Result, tmp_path: Path) -> None:
    assert tuple(result.events.columns) == EVENT_COLUMNS
    assert (result.events["leg"] == "left").sum() >= 1  # the injected slip, on its leg
    files = result.write(tmp_path, formats="csv")
    pd.testing.assert_frame_equal(
        result.events, pd.read_csv(tmp_path / "walk.events.csv", dtype={"leg": str})
    )
    assert result.summary == json.loads((tmp_path / "walk.summary.json").read_text())
    assert result.outputs == tuple(files)
    assert result.summary["outputs"] == [str(p) for p in files]


def _types(value: object) -> object:
    """value's shape with each leaf replaced by its type (dict keys kept, list items in order)."""
    if isinstance(value, dict):
        return {k: _types(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_types(v) for v in value]
    return type(value)


@pytest.mark.parametrize("threshold", [1.0, 1e6])  # many events, none
def test_events_and_summary_are_the_files_value_for_value(
    log: Path, tmp_path: Path, threshold: float
) -> None:
    """Built once, not written and parsed back: still exactly what the files read back as."""
    r = vsfs_cli.analyze(log, **ROBOT, slip_threshold=threshold)
    before = r.summary
    assert _types(before) == _types(json.loads(json.dumps(before)))  # plain JSON data already
    r.write(tmp_path, formats="csv")
    from_file = pd.read_csv(tmp_path / "walk.events.csv", dtype={"leg": str})
    pd.testing.assert_frame_equal(r.events, from_file, check_exact=True)
    assert (len(r.events) > 10) == (threshold == 1.0)
    loaded = json.loads((tmp_path / "walk.summary.json").read_text())
    assert r.summary == loaded
    assert _types(r.summary) == _types(loaded)
    assert {k: v for k, v in before.items() if k != "outputs"} == {
        k: v for k, v in loaded.items() if k != "outputs"
    }


def test_summary_before_writing_lists_no_outputs(log: Path) -> None:
    r = vsfs_cli.analyze(log, **ROBOT)
    assert r.summary["outputs"] == []
    assert r.summary["legs"]["left"]["events"] == len(r.events[r.events["leg"] == "left"])


def test_steps_are_the_steps_csv(result: api.Result, tmp_path: Path) -> None:
    result.write(tmp_path, formats="csv")
    [written] = tmp_path.glob("*.steps.csv")
    on_disk = pd.read_csv(written, dtype={"leg": str})
    table = result.steps
    assert len(table) > 0
    assert list(table.columns) == list(on_disk.columns)
    assert table["leg"].tolist() == on_disk["leg"].tolist()
    assert table["start_stamp_ns"].tolist() == on_disk["start_stamp_ns"].tolist()
    np.testing.assert_allclose(table["mean_fz_n"], on_disk["mean_fz_n"], atol=1e-4)
    np.testing.assert_allclose(table["start_s"], on_disk["start_s"], atol=1e-9)


def test_plot_is_the_png_reports_figure(result: api.Result, tmp_path: Path) -> None:
    fig = result.plot()
    assert len(fig.axes) == 5  # slip force, friction used, lateral CoM/ZMP, vertical forces, contact
    fig.savefig(tmp_path / "api.png", format="png", dpi=110)
    result.write(tmp_path, formats="png")
    assert (tmp_path / "api.png").read_bytes() == (tmp_path / "walk.png").read_bytes()


def test_to_rerun_logs_into_the_given_recording(result: api.Result) -> None:
    import rerun as rr

    rec = rr.RecordingStream("vsfs-test")
    memory = rec.memory_recording()
    assert result.to_rerun(rec) is rec
    assert len(memory.drain_as_bytes()) > 100_000


def test_window_in_the_api(log: Path, result: api.Result) -> None:
    part = vsfs_cli.analyze(log, **ROBOT, start=2.0, end=5.0)
    assert 2990 <= len(part.slip) <= 3001
    assert part.summary["parameters"]["channels"]["start"] == 2.0
    first = int(result.slip["stamp_ns"].iloc[0])
    assert int(part.slip["stamp_ns"].iloc[0]) - first == pytest.approx(2e9, abs=5e6)


@pytest.mark.parametrize(
    ("given", "reported"),
    [(1.5, 1.5), (2, 2), ("1.5", 1.5), ("2", 2), ("1.5s", "1.5s"), ("0002", 2), ("1e0", 1.0)],
)
def test_window_bounds_are_reported_as_numbers(given: object, reported: object) -> None:
    """A bare number of seconds is a number in the summary (as given to the API or as `--start` text);
    a bound with a unit or an ISO time stays text. The window read is the same either way."""
    from vsfs_cli.config.loading import Config
    from vsfs_cli.config.options import Options

    channels = Config().with_options(Options(start=given)).channels
    assert channels.start == reported
    assert type(channels.start) is type(reported)
    assert channels.window().start == Config().with_options(Options(start=str(given))).channels.window().start


def test_window_bounds_in_the_summary_are_numbers_from_the_api_and_the_cli(log: Path, tmp_path: Path) -> None:
    r = vsfs_cli.analyze(log, **ROBOT, start=1.5, end=5)
    assert r.summary["parameters"]["channels"]["start"] == 1.5
    assert r.summary["parameters"]["channels"]["end"] == 5
    _cli(log, tmp_path, "--start", "1.5", "--end", "5", "--format", "csv")
    written = json.loads((tmp_path / "walk.summary.json").read_text())["parameters"]["channels"]
    assert (written["start"], written["end"]) == (1.5, 5)
    assert (type(written["start"]), type(written["end"])) == (float, int)


def test_analyze_frame_is_analyze_on_the_csv(tmp_path: Path) -> None:
    sim_csv = write_simulation(simulate(SPEC), tmp_path / "sim.csv")[0]
    df = pd.read_csv(sim_csv)
    df.insert(0, "time_s", (df.pop("stamp_ns") - 1_765_000_000_000_000_000) / 1e9)  # exact to the ns
    csv_log = tmp_path / "walk.csv"
    df.to_csv(csv_log, index=False, float_format="%.9f")
    from_file = vsfs_cli.analyze(csv_log, **ROBOT)
    frame = pd.read_csv(csv_log)
    pd.testing.assert_frame_equal(vsfs_cli.analyze_frame(frame, **ROBOT).slip, from_file.slip)
    renamed = frame.rename(columns={"time_s": "t", "left_fx": "FxL"}).set_index("t")
    other = vsfs_cli.analyze_frame(renamed, **ROBOT, time_column="t", columns={"left_fx": "FxL"}, name="run7")
    pd.testing.assert_frame_equal(other.slip, from_file.slip)
    assert other.write(tmp_path / "out", formats="csv")[0].name == "run7.slip.csv"
    with pytest.raises(InputError, match="missing column"):
        vsfs_cli.analyze_frame(frame.drop(columns=["right_fz"]), **ROBOT)


@pytest.mark.parametrize(
    "module",
    ["vsfs_cli", "vsfs_cli.api", "vsfs_cli.errors", "vsfs_cli.model.window", "vsfs_cli.sim.logfiles"],
)
def test_docstring_examples_run(module: str, tmp_path: Path, monkeypatch) -> None:
    import tempfile

    monkeypatch.chdir(tmp_path)  # their outputs (vsfs_out)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # example_log()'s folders, gone with tmp_path
    outcome = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert outcome.attempted > 0
    assert outcome.failed == 0


def test_every_public_name_has_an_example() -> None:
    for name in ("analyze", "analyze_frame", "Result", "VsfsError"):
        obj = getattr(vsfs_cli, name)
        doc = (obj.__doc__ or "") + (importlib.import_module(obj.__module__).__doc__ or "")
        assert ">>>" in doc, name
    for method in ("plot", "to_rerun", "write"):
        assert ">>>" in (getattr(api.Result, method).__doc__ or ""), method


def readme_python() -> str:
    """The code of the README's "From Python" section (its first python block)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = re.search(r"^## From Python\n(.*?)(?=^## )", text, flags=re.S | re.M)
    assert section is not None, "README has no '## From Python' section"
    block = re.search(r"```python\n(.*?)```", section.group(1), flags=re.S)
    assert block is not None, "the From Python section has no python block"
    return block.group(1)


def test_readme_from_python_runs(tmp_path: Path, monkeypatch) -> None:
    """Run in a copy of the sample logs, so its relative paths work and nothing is written into the repo."""
    import shutil

    shutil.copytree(ROOT / "sample_logs", tmp_path / "sample_logs")
    monkeypatch.chdir(tmp_path)
    code = readme_python()
    scope: dict[str, object] = {}
    exec(compile(code, "README.md (From Python)", "exec"), scope)
    assert os.listdir(tmp_path / "vsfs_out")  # it wrote what it says it writes


def _stamped_frame() -> pd.DataFrame:
    """The sample in the CSV layout, its time as stamp_ns (ns since the epoch)."""
    return pd.read_csv(ROOT / "sample_logs" / "slow_gait_slips.csv")


@pytest.mark.parametrize("kind", ["datetime", "datetime-tz", "timedelta", "seconds"])
def test_analyze_frame_takes_the_time_from_the_index(kind: str) -> None:
    """Issue 21.12: a DatetimeIndex, a TimedeltaIndex or a numeric index in seconds is the time."""
    frame = _stamped_frame()
    stamps = frame.pop("stamp_ns")
    index = {
        "datetime": pd.DatetimeIndex(pd.to_datetime(stamps, unit="ns")),
        "datetime-tz": pd.DatetimeIndex(pd.to_datetime(stamps, unit="ns", utc=True)).tz_convert("Asia/Tokyo"),
        "timedelta": pd.TimedeltaIndex(pd.to_timedelta(stamps - stamps.iloc[0], unit="ns")),
        "seconds": pd.Index((stamps - stamps.iloc[0]).to_numpy() / 1e9),
    }[kind]
    by_index = vsfs_cli.analyze_frame(frame.set_axis(index), mass=114.0, com_height=0.8)
    if kind.startswith("datetime"):  # absolute: the same as the log's own stamps
        same = _stamped_frame()
    else:  # relative: the same as a time_s column (the grid starts at 0, not at the stamps' phase)
        same = frame.assign(time_s=(stamps - stamps.iloc[0]).to_numpy() / 1e9)
    by_column = vsfs_cli.analyze_frame(same, mass=114.0, com_height=0.8)
    assert len(by_index.events) == 4
    pd.testing.assert_frame_equal(by_index.events, by_column.events)
    pd.testing.assert_frame_equal(by_index.slip, by_column.slip)


def test_analyze_frame_without_a_time_names_what_it_takes() -> None:
    frame = _stamped_frame().drop(columns=["stamp_ns"])
    for bad in (frame, frame.set_axis(pd.Index([f"row{i}" for i in range(len(frame))]))):
        with pytest.raises(InputError) as raised:
            vsfs_cli.analyze_frame(bad, mass=114.0, com_height=0.8)
        message = str(raised.value)
        for named in ("time_s", "stamp_ns", "DatetimeIndex", "TimedeltaIndex", "numeric index in seconds"):
            assert named in message, message


@pytest.mark.parametrize(
    ("mass", "message"),
    [
        ("114kg", "--mass '114kg': must be a number"),
        (-3, "--mass -3: must be greater than 0"),
        (float("nan"), "--mass nan: must be a finite number"),
    ],
)
def test_a_bad_mass_is_the_clis_error_and_says_nothing_of_a_command_line(
    log: Path, tmp_path: Path, mass: object, message: str
) -> None:
    """Issue 21.12: one rule and one message for a mass in Python and on the command line."""
    with pytest.raises(ConfigError) as from_frame:
        vsfs_cli.analyze_frame(_stamped_frame(), mass=mass, com_height=0.8)  # type: ignore[arg-type]
    with pytest.raises(ConfigError) as from_log:
        vsfs_cli.analyze(log, mass=mass, com_height=0.8)  # type: ignore[arg-type]
    cli = runner.invoke(app, ["analyze", str(log), "--out", str(tmp_path), f"--mass={mass}"])
    assert cli.exit_code == 2
    assert str(from_frame.value) == str(from_log.value) == message
    assert cli.stderr.strip() == f"vsfs: error: {message}"
    assert "command line" not in message
