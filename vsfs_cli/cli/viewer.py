"""The Rerun viewer behind `vsfs view`: open an analysis in it (native, or the web viewer in a browser).

Given a log, the `.rrd` in the output directory is reused only when the record of the run that wrote
it (writers/stamp.py) has the log's content hash and the effective configuration of this call;
otherwise the log is analysed first. Every server binds 127.0.0.1: Rerun's default,
0.0.0.0, would publish the recording to the network.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from vsfs_cli.errors import ConfigError, InputError

BIND = "127.0.0.1"


@dataclass(frozen=True)
class ViewPlan:
    rrd: Path
    reused: bool  # an up-to-date .rrd was found, no analysis ran
    command: tuple[str, ...]  # the rerun invocation (empty: only the .rrd, no viewer, no server)
    url: str | None = None  # the web viewer's address (web=True)


def rerun_executable() -> str:
    """The `rerun` binary of the rerun-sdk wheel installed beside this Python, else from PATH."""
    found = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if not found:
        raise ConfigError(
            "the `rerun` viewer binary was not found; install rerun-sdk==0.41.0 in this environment"
        )
    return found


def free_port() -> int:
    with socket.socket() as s:
        s.bind((BIND, 0))
        return int(s.getsockname()[1])


def require_free_port(port: int | None) -> None:
    """A --web-port another program listens on: vsfs would print that program's address, then Rerun
    would fail with its own error. Checked before any analysis, as one line (exit 2)."""
    if port is None:
        return
    if not 0 < port < 65536:
        raise ConfigError(f"--web-port {port}: give a port from 1 to 65535, or leave it out for a free one")
    with socket.socket() as s:
        # SO_REUSEADDR, as servers bind: only a socket bound or listening there counts, not TIME_WAIT
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((BIND, port))
        except OSError as err:
            raise ConfigError(
                f"--web-port {port}: {BIND}:{port} is in use by another program ({err.strerror});"
                " give another --web-port, or leave it out for a free one"
            ) from None


def has_display() -> bool:
    """Whether a window (the native viewer, a browser) can be opened here."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def viewer_command(
    rrd: Path,
    *,
    web: bool,
    web_port: int | None = None,
    grpc_port: int | None = None,
    open_browser: bool = False,
) -> tuple[tuple[str, ...], str | None]:
    """The rerun invocation: the native viewer, or the web viewer's server (`--serve-web`), which with
    open_browser also opens the page in the default browser (`--web-viewer`)."""
    exe = rerun_executable()
    if not web:
        return (exe, str(rrd), "--bind", BIND, "--port", str(grpc_port or free_port())), None
    web_port = web_port or free_port()
    grpc_port = grpc_port or free_port()
    cmd = (
        exe,
        str(rrd),
        "--web-viewer" if open_browser else "--serve-web",
        "--bind",
        BIND,
        "--web-viewer-port",
        str(web_port),
        "--port",
        str(grpc_port),
    )
    url = f"http://{BIND}:{web_port}/?url=rerun%2Bhttp%3A%2F%2F{BIND}%3A{grpc_port}%2Fproxy"
    return cmd, url


def require_display(web: bool, open_viewer: bool) -> None:
    """The native viewer needs a display: without one Rerun fails with a raw windowing error. Checked
    before any analysis, so the user learns it at once (exit 2, a usage problem)."""
    if web or not open_viewer:
        return
    if not has_display():
        raise ConfigError(
            "no display to open the Rerun viewer on (DISPLAY and WAYLAND_DISPLAY are unset); use --web"
            " to serve the viewer to a browser, or --no-open to only write the .rrd"
        )


# Rerun's own INFO lines (and the second, `localhost` address they give) are not for vsfs's users:
# `vsfs view --web` prints the one address to open. Warnings and errors still come through.
VIEWER_ENV = {"RUST_LOG": "warn"}


def plan(
    target: Path,
    out_dir: Path,
    analyze: Callable[[Path], Path],
    *,
    fresh: Callable[[Path], Path | None] = lambda log: None,
    web: bool = False,
    open_viewer: bool = True,
    web_port: int | None = None,
) -> ViewPlan:
    """Find or make the .rrd for `target`: `fresh(log)` is the .rrd of a run with this input and
    configuration, if there is one; `analyze(log) -> rrd` runs the analysis otherwise.

    open_viewer=False opens no window: without `web` only the .rrd is made; with `web` the server
    runs and its address is printed, but no browser is opened (nor where there is no display)."""
    target = Path(target)
    if not target.exists():
        raise InputError(f"{target}: no such log or recording")
    if target.suffix == ".rrd":
        rrd, reused = target, True
    else:
        found = fresh(target)
        reused = found is not None
        rrd = found if found is not None else analyze(target)
    if not open_viewer and not web:
        return ViewPlan(rrd, reused, ())
    cmd, url = viewer_command(rrd, web=web, web_port=web_port, open_browser=open_viewer and has_display())
    return ViewPlan(rrd, reused, cmd, url)


def run(p: ViewPlan) -> int:
    """Run the viewer in the foreground until it exits, Ctrl-C or SIGTERM.

    `rerun` from the wheel is a Python wrapper around the real binary, and a terminated parent does
    not take its children along: the viewer runs in its own process group, which is ended with it,
    so no server keeps listening after `vsfs view` has gone.
    """
    if not p.command:
        return 0

    def on_term(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    proc = subprocess.Popen(p.command, start_new_session=True, env={**os.environ, **VIEWER_ENV})
    try:
        return proc.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
        _stop_group(proc)


def _stop_group(proc: subprocess.Popen[bytes]) -> None:
    for sig, wait in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
        try:  # the group may outlive its leader (the wrapper's child, the real binary)
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return
