"""Issue 21.9: `vsfs view --web --no-open` serves the web viewer and prints its address without
opening a browser; a --web-port already taken is one error line naming the port (exit 2), before
anything runs."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vsfs_cli.cli import viewer
from vsfs_cli.cli.app import app


@pytest.fixture
def plans(monkeypatch: pytest.MonkeyPatch) -> list[viewer.ViewPlan]:
    """The plans `vsfs view` would run (no viewer process is started)."""
    seen: list[viewer.ViewPlan] = []

    def record(p: viewer.ViewPlan) -> int:
        seen.append(p)
        return 0

    monkeypatch.setattr(viewer, "run", record)
    return seen


def _rrd(tmp_path: Path) -> Path:
    rrd = tmp_path / "walk.rrd"
    rrd.write_bytes(b"")  # `view` of a .rrd opens it as it is: its content is the viewer's business
    return rrd


def test_web_no_open_serves_and_prints_the_address(tmp_path: Path, plans, monkeypatch) -> None:
    monkeypatch.setenv("DISPLAY", ":0")  # even with a display: no browser
    done = CliRunner().invoke(app, ["view", str(_rrd(tmp_path)), "--web", "--no-open"])
    assert done.exit_code == 0, done.output
    (plan,) = plans
    assert "--serve-web" in plan.command
    assert "--web-viewer" not in plan.command  # Rerun's flag that opens a browser
    assert plan.command[plan.command.index("--bind") + 1] == "127.0.0.1"
    assert f"web viewer: {plan.url}" in done.stdout
    assert plan.url is not None
    assert plan.url.startswith("http://127.0.0.1:")


@pytest.mark.parametrize(("display", "flag"), [(":0", "--web-viewer"), (None, "--serve-web")])
def test_web_opens_a_browser_only_where_there_is_a_display(
    tmp_path: Path, plans, monkeypatch, display: str | None, flag: str
) -> None:
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if display is None:
        monkeypatch.delenv("DISPLAY", raising=False)
    else:
        monkeypatch.setenv("DISPLAY", display)
    monkeypatch.setattr(sys, "platform", "linux")
    done = CliRunner().invoke(app, ["view", str(_rrd(tmp_path)), "--web"])
    assert done.exit_code == 0, done.output
    assert flag in plans[0].command
    assert "web viewer: http://127.0.0.1:" in done.stdout


def test_no_open_alone_only_writes(tmp_path: Path, plans) -> None:
    done = CliRunner().invoke(app, ["view", str(_rrd(tmp_path)), "--no-open"])
    assert done.exit_code == 0, done.output
    assert plans[0].command == ()
    assert "web viewer" not in done.stdout


def test_a_taken_port_is_one_error_line_naming_it(tmp_path: Path, plans) -> None:
    with socket.socket() as other:  # another program's server
        other.bind(("127.0.0.1", 0))
        other.listen()
        port = other.getsockname()[1]
        done = CliRunner().invoke(app, ["view", str(_rrd(tmp_path)), "--web", "--web-port", str(port)])
    assert done.exit_code == 2
    assert plans == []  # checked before the viewer (and before any analysis)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"vsfs: error: --web-port {port}: 127.0.0.1:{port} is in use")
    assert "web viewer:" not in done.stdout


def test_web_no_open_really_serves(tmp_path: Path) -> None:
    """The real server: `--web --no-open` listens on the port it prints until it is stopped."""
    port = viewer.free_port()
    cmd = [sys.executable, "-m", "vsfs_cli", "view", str(_rrd(tmp_path)), "--web", "--no-open",
           "--web-port", str(port)]  # fmt: skip
    server = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = server.stdout.readline() if server.stdout else ""
        while line and "web viewer:" not in line:
            line = server.stdout.readline() if server.stdout else ""
        assert f"http://127.0.0.1:{port}/" in line, line
        end = time.monotonic() + 60
        while True:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert server.poll() is None, server.stderr.read() if server.stderr else ""
            assert time.monotonic() < end, "nothing listens on the printed port"
            time.sleep(0.2)
    finally:
        server.terminate()
        server.wait(timeout=20)


def test_view_takes_the_analysis_flags_a_robot_log_needs(tmp_path: Path) -> None:
    """A log whose kinematics need a URDF beside it, or another detector or time source, is viewed as
    it is analysed: --urdf (and --detector, --time-source, the channel flags) reach the analysis."""
    help_text = CliRunner().invoke(app, ["view", "--help"]).stdout
    for flag in ("--urdf", "--detector", "--time-source", "--imu", "--left", "--right", "--zmp"):
        assert flag in help_text, flag
    log = Path(__file__).resolve().parents[2] / "sample_logs" / "tf_feet.mcap"
    res = CliRunner().invoke(app, ["view", str(log), "--no-open", "--out", str(tmp_path), "--imu", "/nope"])
    assert res.exit_code == 3, res.output  # the analysis' own error for a topic the log lacks
    assert "/nope" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
