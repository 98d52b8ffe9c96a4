"""`vsfs view --web` as a user sees it: the web viewer, served on 127.0.0.1, shows the recording in
headless Chromium (software WebGL via SwiftShader; --disable-gpu would turn WebGL off).

The viewer is egui drawing into one <canvas>: there is no DOM or accessibility tree to query (Chromium's
AX tree holds only the page root). What the viewer shows is read from its own state instead:
`window._handle` is the viewer's WebHandle (re_viewer's wasm-bindgen export, the object the
@rerun-io/web-viewer package drives) and `viewer_state()` returns its state as protobuf bytes. On the
welcome screen that is only the examples catalog; with the recording open it names the active
recording (`about:recording?app_id=vsfs&recording_id=…`), its timeline and the blueprint's views.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlsplit

import pytest

pytestmark = pytest.mark.browser
CHROMIUM = "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_logs" / "slow_gait_slips.mcap"
# view names of the default blueprint (writers/rerun_writer.py)
VIEWER_STATE = "window._handle ? Array.from(window._handle.viewer_state()) : []"
VIEWS = ("top-down: CoM, ZMP, feet, forces", "lateral CoM and ZMP (m)", "slip events")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_for(port: int, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port}")


def _recording_id(rrd: Path) -> str:
    """The recording's store id, as `rerun rrd print` shows it."""
    from vsfs_cli.cli.viewer import rerun_executable

    out = subprocess.run(
        [rerun_executable(), "rrd", "print", str(rrd)], capture_output=True, text=True, check=True
    ).stdout
    found = re.search(r'Recording,\s*"vsfs",\s*"([0-9a-f]+)"', out)
    assert found, f"no vsfs recording in {rrd}"
    return found.group(1)


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="needs Debian's chromium (.ci/browser-setup)")
def test_web_viewer_shows_the_recording(tmp_path: Path) -> None:
    from playwright.sync_api import Route, sync_playwright

    port = _free_port()
    cmd = [
        sys.executable,
        "-m",
        "vsfs_cli",
        "view",
        str(SAMPLE),
        "--out",
        str(tmp_path),
        "--web",
        "--no-open",  # serve only: the test's own Chromium opens the page
        "--web-port",
        str(port),
    ]
    server = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    try:
        _wait_for(port)
        line = ""
        while "web viewer:" not in line:
            line = server.stdout.readline() if server.stdout else ""
            assert line or server.poll() is None, "vsfs view exited early"
        url = line.split("web viewer:", 1)[1].split()[0]
        assert url.startswith(f"http://127.0.0.1:{port}/")
        rec_id = _recording_id(tmp_path / f"{SAMPLE.stem}.rrd")
        expected = f"about:recording?app_id=vsfs&recording_id={rec_id}"

        blocked: set[str] = set()

        def local_only(route: Route) -> None:
            # the page asks for web fonts, a version check, the examples list and analytics
            # (tel.rerun.io): nothing may leave the machine, so only 127.0.0.1 is served
            host = urlsplit(route.request.url).hostname
            if host == "127.0.0.1":
                route.continue_()
            else:
                blocked.add(str(host))
                route.abort()

        with sync_playwright() as pw:
            browser = pw.chromium.launch(
                executable_path=CHROMIUM,
                headless=True,
                args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"],
            )
            context = browser.new_context(viewport={"width": 1600, "height": 900})
            context.route("**/*", local_only)
            page = context.new_page()
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            state = b""
            for _ in range(120):  # the wasm viewer loads, connects to the gRPC proxy, receives the data
                page.wait_for_timeout(500)
                state = bytes(page.evaluate(VIEWER_STATE))
                if expected.encode() in state and all(v.encode() in state for v in VIEWS):
                    break
            page.wait_for_timeout(1000)  # let it draw the views
            shot = tmp_path / "web.png"
            page.screenshot(path=str(shot))
            title = page.title()
            browser.close()
        if os.environ.get("VSFS_BROWSER_SHOT"):  # keep the picture, e.g. as a CI artifact
            Path(os.environ["VSFS_BROWSER_SHOT"]).write_bytes(shot.read_bytes())
        assert "rerun" in title.lower()
        text = state.decode("utf-8", "replace")
        assert expected in text, f"the viewer has not opened the recording (welcome screen?); see {shot}"
        for view in VIEWS:
            assert view in text, f"the blueprint's view {view!r} is missing; see {shot}"
        assert "header_time" in text, "the recording's timeline is not the active one"
        assert _distinct_colors(shot) > 200, f"the viewer page looks blank; see {shot}"
    finally:
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
    # vsfs view ends the rerun server with itself: nothing listens any more
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0, "the web viewer outlived vsfs view"


def _distinct_colors(png: Path) -> int:
    import matplotlib.image as mpimg
    import numpy as np

    img = (mpimg.imread(png)[..., :3] * 255).astype(np.uint8)
    return len(np.unique(img.reshape(-1, 3)[::7], axis=0))
