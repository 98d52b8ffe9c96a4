"""Remake docs/report.png and docs/rerun.png from the current code: python docs/make_pictures.py

1. `vsfs analyze sample_logs/slow_gait_slips.mcap --format png,rrd` into a temporary folder;
   the PNG report is docs/report.png.
2. The recording's default blueprint in Rerun's headless viewer (`rerun --headless --screenshot-to`),
   rendered by Mesa's lavapipe (software Vulkan: `mesa-vulkan-drivers`, which .ci/browser-setup
   installs). Rerun's own log lines are turned off (RUST_LOG=error): they are what its notification
   toasts show, among them "Software rasterizer detected", which would cover a plot.
   The viewer takes its screenshot after a fixed number of frames, which on a busy machine can come
   before the recording has loaded (plots empty, "Loading..."), so the shot is retried until the slip
   plots' red is in the picture.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "sample_logs" / "slow_gait_slips.mcap"
DOCS = ROOT / "docs"
WINDOW = "1600x900"
ATTEMPTS = 5
MIN_RED_PIXELS = 20_000  # the slip traces and event markers of a loaded recording (empty: ~0)


def main() -> None:
    bin_dir = Path(sys.executable).parent
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        subprocess.run(
            [bin_dir / "vsfs", "analyze", SAMPLE, "--out", out, "--format", "png,rrd", "--no-progress"],
            check=True,
        )
        shutil.copy(out / "slow_gait_slips.png", DOCS / "report.png")
        print(f"wrote {DOCS / 'report.png'}")
        shot = out / "rerun.png"
        for attempt in range(1, ATTEMPTS + 1):
            subprocess.run(
                [bin_dir / "rerun", out / "slow_gait_slips.rrd", "--headless", "--bind", "127.0.0.1",
                 "--window-size", WINDOW, "--screenshot-to", shot],
                check=True, env={**os.environ, "RUST_LOG": "error"},
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )  # fmt: skip
            if _loaded(shot):
                shutil.copy(shot, DOCS / "rerun.png")
                print(f"wrote {DOCS / 'rerun.png'} (attempt {attempt})")
                return
        sys.exit(f"make_pictures: the recording had not loaded in {ATTEMPTS} screenshots; try again")


def _loaded(png: Path) -> bool:
    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    red = (rgb[..., 0] > 180) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)
    return int(red.sum()) >= MIN_RED_PIXELS


if __name__ == "__main__":
    main()
