"""`vsfs view --web` as a user sees it: the web viewer, served on 127.0.0.1, shows the recording in
headless Chromium (software WebGL via SwiftShader; --disable-gpu would turn WebGL off)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser
CHROMIUM = "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_logs" / "slow_gait_slips.mcap"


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


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="needs Debian's chromium (.ci/browser-setup)")
@pytest.mark.xfail(
    reason="KNOWN OPEN: the page loads but shows Rerun's welcome screen, not the recording "
    "(URL/proxy connection to be fixed)",
    strict=False,
)
def test_web_viewer_shows_the_recording(tmp_path: Path) -> None:
    from playwright.sync_api import sync_playwright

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
        with sync_playwright() as pw:
            browser = pw.chromium.launch(
                executable_path=CHROMIUM,
                headless=True,
                args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"],
            )
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            shot = tmp_path / "web.png"
            # the wasm viewer starts, connects to the gRPC proxy and draws the blueprint
            colors = 0
            for _ in range(60):
                page.wait_for_timeout(1000)
                page.screenshot(path=str(shot))
                colors = _distinct_colors(shot)
                if colors > 200:
                    break
            title = page.title()
            browser.close()
        if os.environ.get("VSFS_BROWSER_SHOT"):  # keep the picture, e.g. as a CI artifact
            Path(os.environ["VSFS_BROWSER_SHOT"]).write_bytes(shot.read_bytes())
        assert "Rerun" in title or "rerun" in title.lower()
        assert colors > 200, f"the viewer page looks blank ({colors} colors); see {shot}"
        # Rerun's welcome screen is almost all light background; the blueprint's panels are not
        assert _light_fraction(shot) < 0.6, (
            f"the viewer shows its welcome screen, not the recording; see {shot}"
        )
    finally:
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()


def _distinct_colors(png: Path) -> int:
    import matplotlib.image as mpimg
    import numpy as np

    img = (mpimg.imread(png)[..., :3] * 255).astype(np.uint8)
    return len(np.unique(img.reshape(-1, 3)[::7], axis=0))


def _light_fraction(png: Path) -> float:
    import matplotlib.image as mpimg

    img = mpimg.imread(png)[..., :3]
    return float((img.mean(axis=2) > 0.9).mean())
