"""Issue 14, the CLI items: help with defaults and units, one-line usage errors, the events in the
terminal, a clear word for a folder or a display that is not there."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vsfs_cli.cli.app import app

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def _vsfs(*args: object, env: dict[str, str] | None = None):
    return CliRunner().invoke(app, [str(a) for a in args], env=env)


@pytest.mark.parametrize("command", ["analyze", "info", "simulate", "view", "batch", "check"])
def test_help_has_no_placeholders_and_every_option_a_default(command: str) -> None:
    text = _vsfs(command, "--help").stdout
    assert not re.search(r"<\w+(\[\w+\])?>|\{\w+\}", text), text  # <bool>, <list[Path]>, {log}
    assert "The  to" not in text
    for flag in ("--slip-threshold", "--min-slip-duration", "--split", "--time-source", "--steps", "--seed"):
        if flag in text:
            entry = text[text.index(flag) :].split("\n  -", 1)[0]
            assert "default" in entry, entry


def test_the_dask_extra_is_named_in_the_help() -> None:
    assert "cli[dask]" in _vsfs("batch", "--help").stdout


def test_a_bad_value_is_one_line_naming_the_flag_and_the_value() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "vsfs_cli", "analyze", "x.mcap", "--mass", "114kg"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("vsfs: error: --mass '114kg'")


def test_analyze_prints_the_events(tmp_path: Path) -> None:
    out = _vsfs("analyze", SAMPLES / "slow_gait_slips.mcap", "--out", tmp_path, "--format", "csv").stdout
    assert "events:" in out
    assert re.search(r"right\s+2\.15\d\s+0\.\d+\s+\d+\.\d", out), out


def test_analyze_of_a_folder_suggests_batch_and_a_storage_file_the_bag_folder() -> None:
    folder = _vsfs("analyze", SAMPLES)
    assert folder.exit_code == 2
    assert "vsfs batch" in folder.stderr
    storage = _vsfs("analyze", SAMPLES / "short_gait_ros2_mcap" / "short_gait_ros2_mcap.mcap.zstd")
    assert storage.exit_code == 2
    assert "pass the bag folder" in storage.stderr


def test_view_without_a_display_says_web_or_no_open(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    done = _vsfs("view", SAMPLES / "slow_gait_slips.mcap", "--out", tmp_path)
    assert done.exit_code == 2
    assert "--web" in done.stderr
    assert "--no-open" in done.stderr


def test_check_takes_report_and_the_old_format_name(tmp_path: Path) -> None:
    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\nmax_slip_events = 10\n")
    log = tmp_path / "logs" / "walk.mcap"
    log.parent.mkdir()
    log.write_bytes((SAMPLES / "slow_gait_slips.mcap").read_bytes())
    check = ("check", log.parent, "--rules", rules, "--out", tmp_path / "o", "--no-progress")
    new = _vsfs(*check, "--report", "text")
    old = _vsfs(*check, "--format", "text")
    assert new.exit_code == old.exit_code == 0, new.output + old.output
    assert "1 log," in new.stdout
    assert "--format" not in _vsfs("check", "--help").stdout


def test_info_opens_with_a_header_like_mcap_info() -> None:
    out = _vsfs("info", SAMPLES / "slow_gait_slips.mcap").stdout
    head = dict(line.split(":", 1) for line in out.split("\n\n", 1)[0].splitlines())
    assert head["format"].strip() == "mcap, compression zstd"
    assert head["start"].strip().startswith("2025-12-06 05:46:40.001 UTC")
    assert head["duration"].strip() == "7.000 s"
    assert head["messages"].strip() == "12250"
    assert head["metadata"].strip() == "mass 114, com_height 0.8"


# --- the README's own examples and tables, against what vsfs does (issue 21, item 18) ---------------

README = (SAMPLES.parent / "README.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    """The README's text from the heading `title` to the next heading of its level or above."""
    found = re.search(rf"^(#+) {re.escape(title)}\n", README, flags=re.M)
    assert found, f"README has no heading {title!r}"
    rest = README[found.end() :]
    end = re.search(rf"^#{{1,{len(found.group(1))}}} ", rest, flags=re.M)
    return rest[: end.start()] if end else rest


def _simulate_lines(title: str) -> list[list[str]]:
    import shlex

    block = re.findall(r"```bash\n(.*?)```", _section(title), flags=re.S)[0]  # the section's first
    return [shlex.split(line, comments=True)[1:] for line in block.splitlines() if line.startswith("vsfs ")]


def _run_in_sequence(lines: list[list[str]], folder: Path, monkeypatch) -> None:
    monkeypatch.chdir(folder)
    for args in lines:
        done = _vsfs(*args)
        assert done.exit_code == 0, f"vsfs {' '.join(args)}: {done.output}"
        assert Path(args[1]).exists(), args


def test_the_readme_simulate_examples_run_in_sequence_in_one_folder(tmp_path: Path, monkeypatch) -> None:
    lines = _simulate_lines("`vsfs simulate OUT`")
    assert len(lines) == 4
    _run_in_sequence(lines, tmp_path, monkeypatch)


@pytest.mark.slow
def test_the_readme_physics_examples_run_in_sequence_in_one_folder(tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("mujoco")
    lines = _simulate_lines("`--engine physics`: slips from real contact physics")
    assert len(lines) == 4
    _run_in_sequence(_simulate_lines("`vsfs simulate OUT`") + lines, tmp_path, monkeypatch)


def test_the_analyze_option_table_lists_every_option() -> None:
    import typer.main

    command = typer.main.get_command(app).commands["analyze"]  # type: ignore[attr-defined]
    options = {max(p.opts, key=len) for p in command.params if p.param_type_name == "option"}
    options -= {"--debug", "--help"}  # every command's, described above the table
    table = _section("`vsfs analyze LOG`").split("| option | meaning |", 1)[1].split("\n\n", 1)[0]
    listed = {
        flag for row in table.splitlines()[2:] for flag in re.findall(r"--[a-z][a-z-]*", row.split(" | ")[0])
    }
    listed |= {f"--{role}" for role in ("imu", "left", "right", "zmp")}  # one row: `--imu/--left/...`
    assert options - listed == set(), "options missing from the README's analyze table"
    assert listed - options == set(), "the README's analyze table lists options vsfs does not have"


def test_the_slip_mcap_topics_are_the_readmes(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    done = _vsfs(
        "analyze", SAMPLES / "tf_feet.mcap", "--out", tmp_path, "--format", "mcap", "--detector", "fused"
    )
    assert done.exit_code == 0, done.output
    with open(tmp_path / "tf_feet.slip.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    written = {c.topic for c in summary.channels.values()}
    (row,) = [line for line in README.splitlines() if line.startswith("| `<stem>.slip.mcap` |")]
    named = set()
    for topic in re.findall(r"`(/vsfs/[^`]*)`", row):
        stem, _, legs = topic.partition("{")
        named |= {stem + leg for leg in legs.rstrip("}").split(",")} if legs else {topic}
    assert written - named == set(), "topics the README does not name"
    assert named - written == set(), "topics the README names that vsfs does not write"


def test_the_github_annotation_example_is_what_check_prints(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "walk.mcap").write_bytes((SAMPLES / "slow_gait_slips.mcap").read_bytes())
    (tmp_path / "rules.toml").write_text("[rules]\nmax_slip_events = 2\n")
    monkeypatch.chdir(tmp_path)
    done = _vsfs(
        "check", "logs", "--rules", "rules.toml", "--report", "github", "--no-progress", "--jobs", "1"
    )
    assert done.exit_code == 1, done.output
    printed = done.stdout.splitlines()[0]
    example = re.search(
        r"\(`(::error [^`]*)`", " ".join(_section("`vsfs check PATH... --rules RULES.toml`").split())
    )
    assert example, "no ::error example in the README"
    shape = re.sub(r"\d+", r"\\d+", re.escape(example.group(1)))  # the counts differ, nothing else
    assert re.fullmatch(shape, printed), (example.group(1), printed)
