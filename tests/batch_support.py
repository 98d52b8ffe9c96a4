"""Helpers for the batch/check tests: a stand-in for the analysis seam, and log trees to run on.

The stand-in (`fake_analyze`) has the seam's signature, runner.analyze_one(log, out_dir, settings),
and is used only where a test needs a log that behaves in a set way (slow, crashing); everything else
runs the real analysis on simulated logs.
"""

from __future__ import annotations

import json
import os
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

from vsfs_cli.errors import InputError


def fake_analyze(log: Path, out_dir: Path, settings: Any) -> dict[str, Any]:
    """A log is a CSV `time_s,slip_left,slip_right`; a log containing BROKEN cannot be analysed."""
    delay = float(os.environ.get("VSFS_TEST_DELAY", "0"))
    if delay:
        time.sleep(delay)
    text = log.read_text()
    if "BROKEN" in text:
        raise InputError(f"{log}: cannot be parsed (test log marked BROKEN)")
    if "CRASH" in text:
        os._exit(9)
    rows = [line.split(",") for line in text.strip().splitlines()[1:]]
    mass = None
    if settings.config_file is not None:
        mass = tomllib.loads(Path(settings.config_file).read_text()).get("robot", {}).get("mass")
    mass = settings.overrides.get("robot", {}).get("mass", mass)
    stem = log.stem
    (out_dir / f"{stem}.slip.csv").write_text("time_s,slip_left,slip_right\n" + "\n".join(",".join(r) for r in rows) + "\n")
    left = sum(int(r[1]) for r in rows)
    right = sum(int(r[2]) for r in rows)
    (out_dir / f"{stem}.events.csv").write_text("leg,n\n" f"left,{left}\nright,{right}\n")
    duration = float(rows[-1][0]) - float(rows[0][0]) if rows else 0.0
    summary = {"duration_s": duration, "parameters": {"robot": {"mass": mass}}}
    (out_dir / f"{stem}.summary.json").write_text(json.dumps(summary))
    return {
        "duration_s": duration,
        "events_left": left,
        "events_right": right,
        "peak_slip_left_n": 10.0 * left,
        "peak_slip_right_n": 10.0 * right,
        "slip_time_fraction": (left + right) / max(len(rows), 1),
        "warnings": [],
        "outputs": [out_dir / f"{stem}{s}" for s in (".slip.csv", ".events.csv", ".summary.json")],
        "extra": {"channels": {"imu": "imu_ax", "left": "left_fx", "right": "right_fx"}},
    }


def fake_log(path: Path, slips: int = 0, rows: int = 10, broken: bool = False) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["time_s,slip_left,slip_right"]
    lines += [f"{i * 0.5},{1 if i < slips else 0},0" for i in range(rows)]
    if broken:
        lines.append("BROKEN")
    path.write_text("\n".join(lines) + "\n")
    return path


# --- the logs and the analysis the tests run on ----------------------------------------------------

ANALYZE = fake_analyze  # replaced by None (the real seam) once vsfs_cli.analyze is on main


def good_log(path: Path, slips: bool = False, write_config: bool = True) -> Path:
    if write_config and not (path.parent / "vsfs.toml").exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        (path.parent / "vsfs.toml").write_text("[robot]\nmass = 114.0\ncom_height = 0.8\n")
    return fake_log(path, slips=2 if slips else 0, rows=40)


def broken_log(path: Path) -> Path:
    return fake_log(path, broken=True)


def crashing_log(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("time_s,slip_left,slip_right\nCRASH\n")
    return path


def slow_batch_command(root: Path, out: Path) -> tuple[list[str], dict[str, str]]:
    """A `vsfs batch` run slow enough to be killed in the middle."""
    here = str(Path(__file__).parent)
    code = (
        "import sys; from pathlib import Path; from batch_support import fake_analyze;"
        "from vsfs_cli.batch import execute; from vsfs_cli.settings import BatchSettings;"
        f"sys.exit(execute([Path({str(root)!r})], Path({str(out)!r}), BatchSettings(), jobs=2,"
        " analyze=fake_analyze).exit_code)"
    )
    env = {**os.environ, "VSFS_TEST_DELAY": "0.3", "PYTHONPATH": os.pathsep.join([here, *sys.path])}
    return [sys.executable, "-c", code], env
