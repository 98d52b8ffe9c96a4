"""Issue 21, data integrity: no silent reparameterisation (item 1), no vsfs output taken for a log
(item 2), a run's outputs all together or not at all (item 3), viewing never deletes results (item 4),
`wrote:` lists what this run wrote (item 5), an unwritable batch --out (item 7), no progress bar off a
terminal (item 10)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner, Result

from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options

SAMPLES = Path(__file__).resolve().parent.parent / "sample_logs"
MCAP = SAMPLES / "slow_gait_slips.mcap"  # its metadata: 114 kg, CoM height 0.8 m


def vsfs(*args: Any, cwd: Path | None = None) -> Result:
    from vsfs_cli.cli.app import app

    if cwd is None:
        return CliRunner().invoke(app, [str(a) for a in args])
    import os

    here = Path.cwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(app, [str(a) for a in args])
    finally:
        os.chdir(here)


def summary_of(out: Path, stem: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / f"{stem}.summary.json").read_text())
    return data


# --- item 1: one precedence rule for the robot ----------------------------------------------------


@pytest.fixture
def far_config(tmp_path: Path) -> Path:
    """The issue's reproduction: `vsfs simulate x/w.mcap` (mass 60) writes x/vsfs.toml; x/bb/good.mcap
    carries its own metadata, 114 kg, and no vsfs.toml of its own."""
    made = vsfs("simulate", tmp_path / "x" / "w.mcap", "--mass", "60", "--steps", "2")
    assert made.exit_code == 0, made.output
    good = tmp_path / "x" / "bb" / "good.mcap"
    good.parent.mkdir()
    shutil.copy(MCAP, good)
    return good


def test_simulate_writes_its_vsfs_toml_only_beside_the_log(far_config: Path, tmp_path: Path) -> None:
    assert sorted(p.name for p in tmp_path.rglob("vsfs.toml")) == ["vsfs.toml"]
    assert (tmp_path / "x" / "vsfs.toml").is_file()
    assert "mass = 60.0" in (tmp_path / "x" / "vsfs.toml").read_text()


def test_batch_uses_the_logs_metadata_over_a_vsfs_toml_further_up(far_config: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    done = vsfs("batch", far_config.parent, "--out", out, "--jobs", "1", "--no-progress")
    assert done.exit_code == 0, done.output
    assert summary_of(out, "good")["parameters"]["robot"]["mass"] == 114.0
    [row] = json.loads((out / "batch_summary.json").read_text())["logs"]
    [warning] = [w for w in row["warnings"] if "metadata" in w]
    assert "mass 60 kg" in warning
    assert str(tmp_path / "x" / "vsfs.toml") in warning
    assert "uses the metadata's 114 kg" in warning


def test_analyze_ranks_the_sources_as_the_readme_says(far_config: Path, tmp_path: Path) -> None:
    """flags > --config > a vsfs.toml in the log's own folder > the log's metadata > one further up."""
    far = tmp_path / "x" / "vsfs.toml"

    def mass(**kw: Any) -> float:
        opts = Options(out_dir=tmp_path / "o", formats=("csv",), **kw)
        return analyze_log(far_config, opts).robot.mass

    assert mass() == 114.0  # the metadata over the file further up
    assert mass(config=far) == 60.0  # --config names the file: it outranks the metadata
    assert mass(config=far, mass=80.0) == 80.0  # flags over everything
    (far_config.parent / "vsfs.toml").write_text("[robot]\nmass = 70.0\ncom_height = 0.8\n")
    assert mass() == 70.0  # the log's own folder outranks its metadata
    assert mass(config=far) == 60.0


def test_a_file_further_up_still_gives_what_the_metadata_lacks(tmp_path: Path) -> None:
    """The CSV sample has no metadata: the far file's robot is used, without a warning."""
    log = tmp_path / "x" / "bb" / "walk.csv"
    log.parent.mkdir(parents=True)
    shutil.copy(SAMPLES / "slow_gait_slips.csv", log)
    (tmp_path / "x" / "vsfs.toml").write_text("[robot]\nmass = 114.0\ncom_height = 0.8\n")
    result = analyze_log(log, Options(out_dir=tmp_path / "o", formats=("csv",)))
    assert result.robot.mass == 114.0
    assert not [w for w in result.warnings if "metadata" in w]


# --- item 2: no vsfs output is ever an input --------------------------------------------------------

EVERY_FORMAT = "csv,mcap,rrd,png,parquet,foxglove,plotjuggler"


@pytest.fixture(scope="module")
def analysed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`vsfs analyze walk.mcap --out res` with every output format, beside the log."""
    root = tmp_path_factory.mktemp("analysed")
    shutil.copy(MCAP, root / "walk.mcap")
    done = vsfs("analyze", root / "walk.mcap", "--out", root / "res", "--format", EVERY_FORMAT,
                "--no-progress")  # fmt: skip
    assert done.exit_code == 0, done.output
    return root


def test_every_output_format_is_written_by_the_fixture(analysed: Path) -> None:
    from vsfs_cli.writers.recognize import output_suffixes

    names = {p.name for p in (analysed / "res").iterdir()}
    assert names == {f"walk{suffix}" for suffix in output_suffixes()}


@pytest.mark.parametrize("command", ["batch", "check"])
def test_batch_and_check_never_take_vsfs_outputs_for_logs(
    analysed: Path, tmp_path: Path, command: str
) -> None:
    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\nmin_duration_s = 1.0\n")
    extra = ("--rules", rules) if command == "check" else ()
    done = vsfs(command, analysed, "--out", tmp_path / "o", "--jobs", "1", "--no-progress", *extra)
    assert done.exit_code == 0, done.output
    logs = [row["log"] for row in json.loads((tmp_path / "o" / "batch_summary.json").read_text())["logs"]]
    assert logs == [str(analysed / "walk.mcap")]


def test_an_output_named_on_the_command_line_is_refused(analysed: Path, tmp_path: Path) -> None:
    for output in sorted((analysed / "res").iterdir()):
        done = vsfs("batch", output, "--out", tmp_path / "o", "--no-progress")
        assert done.exit_code == 2, (output, done.output)
        assert f"{output} is an output of vsfs" in done.stderr


def test_a_file_a_run_record_names_is_an_output_whatever_its_name(analysed: Path, tmp_path: Path) -> None:
    from vsfs_cli.writers.recognize import OwnOutputs

    folder = tmp_path / "res"
    shutil.copytree(analysed / "res", folder)
    record_file = folder / "walk.vsfs-run.json"
    record = json.loads(record_file.read_text())
    (folder / "walk.slip.csv").rename(folder / "walk-renamed.csv")
    record["outputs"]["walk-renamed.csv"] = record["outputs"].pop("walk.slip.csv")
    record_file.write_text(json.dumps(record))
    own = OwnOutputs()
    assert own(folder / "walk-renamed.csv")
    assert not own(analysed / "walk.mcap")


# --- item 3: all outputs of a run or none ---------------------------------------------------------


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (hidden ones too) with its bytes."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.fixture
def walk(tmp_path: Path) -> Path:
    log = tmp_path / "logs" / "walk.mcap"
    log.parent.mkdir()
    shutil.copy(MCAP, log)
    return log


def _interrupt(*args: Any) -> None:
    raise KeyboardInterrupt


def test_ctrl_c_mid_write_leaves_the_earlier_run_as_it_was(
    walk: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The csv writer has written slip, events and steps when the mcap writer is interrupted."""
    from vsfs_cli.writers import mcap_writer

    out = tmp_path / "o"
    analyze_log(walk, Options(out_dir=out, formats=("csv",)))
    before = _snapshot(out)
    monkeypatch.setattr(mcap_writer, "write", _interrupt)
    other = Options(out_dir=out, formats=("csv", "mcap"), slip_threshold=40.0)
    with pytest.raises(KeyboardInterrupt):
        analyze_log(walk, other)
    assert _snapshot(out) == before


def test_ctrl_c_mid_write_leaves_no_output_folder(
    walk: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from vsfs_cli.writers import mcap_writer

    monkeypatch.setattr(mcap_writer, "write", _interrupt)
    done = vsfs("analyze", walk, "--out", tmp_path / "a" / "b", "--format", "csv,mcap", "--no-progress")
    assert done.exit_code == 130
    assert not (tmp_path / "a").exists()


def test_a_signal_during_the_renames_waits_for_them(
    walk: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C while the files are renamed into place: the run ends whole, then stops."""
    import os
    import signal

    from vsfs_cli.engine import write

    real = write._earlier_outputs

    def signalled(*args: Any) -> Any:
        os.kill(os.getpid(), signal.SIGINT)  # between the renames and the summary
        return real(*args)

    monkeypatch.setattr(write, "_earlier_outputs", signalled)
    out = tmp_path / "o"
    with pytest.raises(KeyboardInterrupt):
        analyze_log(walk, Options(out_dir=out, formats=("csv",)))
    record = json.loads((out / "walk.vsfs-run.json").read_text())
    assert sorted(record["outputs"]) == sorted(
        p.name for p in out.iterdir() if p.name != "walk.vsfs-run.json"
    )


@pytest.mark.parametrize(
    "args",
    [
        ("--mass", "-1"),
        ("--mass", "114kg"),
        ("--format", "nope"),
        ("--config", "bad.toml"),
        ("--config", "missing.toml"),
        ("--start", "soon"),
        ("--imu", "/no/such/topic"),
    ],
    ids=lambda a: " ".join(a),
)
def test_a_run_that_fails_leaves_no_output_folder(walk: Path, args: tuple[str, ...]) -> None:
    (walk.parent / "bad.toml").write_text("[robot]\nmas = 3\n")
    done = vsfs("analyze", walk, *args, "--no-progress", cwd=walk.parent)
    assert done.exit_code in (2, 3), done.output
    assert not (walk.parent / "vsfs_out").exists()


# --- item 5: `wrote:` lists only what this run wrote --------------------------------------------------


def test_wrote_lists_this_runs_files_and_the_kept_ones_as_kept(walk: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert vsfs("analyze", walk, "--out", out, "--format", "csv,mcap", "--no-progress").exit_code == 0
    again = vsfs("analyze", walk, "--out", out, "--format", "csv", "--no-progress")
    assert again.exit_code == 0, again.output
    wrote, kept = again.stdout.split("wrote:\n")[1].split("kept (")
    assert str(out / "walk.slip.mcap") not in wrote
    assert str(out / "walk.slip.csv") in wrote
    assert kept.splitlines()[1:] == [f"  {out / 'walk.slip.mcap'}"]
    summary = summary_of(out, "walk")
    assert str(out / "walk.slip.mcap") in summary["outputs"]  # the run's set of files still names it


# --- item 4: viewing never deletes results ------------------------------------------------------------


def test_view_with_other_options_keeps_the_earlier_analysis(walk: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert vsfs("analyze", walk, "--out", out, "--format", "csv,mcap", "--no-progress").exit_code == 0
    before = _snapshot(out)
    viewed = vsfs("view", walk, "--out", out, "--start", "1", "--no-open")
    assert viewed.exit_code == 0, viewed.output
    assert {k: v for k, v in _snapshot(out).items() if not k.startswith(".vsfs-view/")} == before
    rrd = Path(viewed.stdout.split()[1])
    assert rrd.is_file()
    assert rrd.parent.parent == out / ".vsfs-view"
    assert "left as they are" in viewed.stderr
    again = vsfs("view", walk, "--out", out, "--start", "1", "--no-open")
    assert again.stdout.split()[:2] == ["reusing", str(rrd)]


def test_view_writes_into_out_when_nothing_there_is_at_stake(walk: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert vsfs("analyze", walk, "--out", out, "--format", "csv", "--no-progress").exit_code == 0
    viewed = vsfs("view", walk, "--out", out, "--no-open")  # the same run: its csv files are kept
    assert viewed.stdout.split()[:2] == ["wrote", str(out / "walk.rrd")]
    assert (out / "walk.slip.csv").is_file()


# --- item 7: an unwritable batch --out is one error line, before any log -------------------------------


@pytest.mark.parametrize("command", ["batch", "check"])
def test_batch_and_check_refuse_an_unwritable_out_first(walk: Path, tmp_path: Path, command: str) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder\n")
    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\nmax_slip_events = 10\n")
    extra = ("--rules", rules) if command == "check" else ()
    done = vsfs(command, walk.parent, "--out", blocker / "out", "--no-progress", *extra)
    assert done.exit_code == 2, done.output
    [line] = done.stderr.splitlines()
    assert line.startswith("vsfs: error: cannot write outputs to ")
    assert str(blocker / "out") in line
    assert "choose another --out" in line


# --- item 10: no progress bar when stderr is not a terminal ------------------------------------------


@pytest.mark.parametrize("command", ["batch", "check"])
def test_no_progress_bar_when_stderr_is_not_a_terminal(walk: Path, tmp_path: Path, command: str) -> None:
    import os
    import subprocess
    import sys

    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\nmax_slip_events = 10\n")
    extra = ["--rules", str(rules)] if command == "check" else []
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    env.pop("FORCE_COLOR", None)
    env.pop("FORCE_TERMINAL", None)
    cmd = [sys.executable, "-m", "vsfs_cli", command, str(walk.parent), "--out", str(tmp_path / "o"),
           "--jobs", "1", *extra]  # fmt: skip
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""


def test_batch_removes_what_a_killed_run_left_staged(tmp_path: Path) -> None:
    """`kill -9` mid-write leaves the hidden staging folder; the next batch into that --out removes it,
    and not the folder of a run still writing there (another batch, an analyze: this process here)."""
    import os
    import subprocess
    import sys

    from vsfs_cli.batch.tasks import clean_stale
    from vsfs_cli.writers import atomic

    child = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    dead_pid = int(child.stdout)  # a process that runs no more
    staged = tmp_path / "o" / "a" / f".walk.{atomic._host()}.{dead_pid}.0123abcd.tmp"
    staged.mkdir(parents=True)
    (staged / "walk.slip.csv").write_text("half\n")
    (staged / ".walk.rrd.89abcdef.tmp").write_text("half\n")
    kept = tmp_path / "o" / "a" / "walk.slip.csv"
    kept.write_text("a result\n")
    live = tmp_path / "o" / "b" / f".walk.{atomic._host()}.{os.getpid()}.0123abcd.tmp"
    live.mkdir(parents=True)
    (live / ".walk.rrd.89abcdef.tmp").write_text("being written\n")
    assert clean_stale(tmp_path / "o") == 1
    assert sorted((tmp_path / "o").rglob("*")) == sorted(
        [tmp_path / "o" / "a", kept, live.parent, live, live / ".walk.rrd.89abcdef.tmp"]
    )


def test_view_leaves_a_recording_of_no_recorded_run_alone(walk: Path, tmp_path: Path) -> None:
    """A `walk.rrd` an older vsfs wrote (no run record): view would have replaced it."""
    out = tmp_path / "o"
    out.mkdir()
    (out / "walk.rrd").write_bytes(b"an older recording")
    viewed = vsfs("view", walk, "--out", out, "--no-open")
    assert viewed.exit_code == 0, viewed.output
    assert (out / "walk.rrd").read_bytes() == b"an older recording"
    assert sorted(p.name for p in out.iterdir()) == [".vsfs-view", "walk.rrd"]
