"""Helpers for the batch/check tests: real simulated logs, and a stand-in for the analysis seam.

Every test runs the real analysis on short simulated logs, except where a log must behave in a way no
real log does: `fake_analyze` (the seam's signature, per_log.analyze_one(log, options, input_sha256)) can
kill its worker process, to test that a crashing worker fails only its own log.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

from vsfs_cli.errors import InputError
from vsfs_cli.writers import output_stem


def fake_analyze(log: Path, options: Any, input_sha256: str | None = None) -> dict[str, Any]:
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
    from vsfs_cli.config.loading import find_config

    out_dir = options.out_dir
    out_dir.mkdir(parents=True, exist_ok=True)  # as the real analysis makes it (engine/write.py)
    mass = None
    config_file = find_config(log, options.config, options.cwd)
    if config_file is not None:
        mass = tomllib.loads(Path(config_file).read_text()).get("robot", {}).get("mass")
    mass = options.mass if options.mass is not None else mass
    stem = output_stem(log)
    (out_dir / f"{stem}.slip.csv").write_text(
        "time_s,slip_left,slip_right\n" + "\n".join(",".join(r) for r in rows) + "\n"
    )
    left = sum(int(r[1]) for r in rows)
    right = sum(int(r[2]) for r in rows)
    (out_dir / f"{stem}.events.csv").write_text(f"leg,n\nleft,{left}\nright,{right}\n")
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
        "channels": {"imu": "imu_ax", "left": "left_fx", "right": "right_fx"},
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

ANALYZE = None  # the real seam, per_log.analyze_one

MASS, COM_HEIGHT = 114.0, 0.8
_CACHE: list[Path] = []  # made on first use, so the pool's workers (which import this module) make none


def _cache() -> Path:
    """The session's folder of simulated logs: removed by remove_cache at the end of the session
    (tests/conftest.py), else when the process that made it exits."""
    if not _CACHE:
        _CACHE.append(Path(tempfile.mkdtemp(prefix="vsfs-test-logs-")))
        atexit.register(shutil.rmtree, _CACHE[0], ignore_errors=True)
    return _CACHE[0]


def remove_cache() -> None:
    while _CACHE:
        shutil.rmtree(_CACHE.pop(), ignore_errors=True)


def simulated(slips: bool, suffix: str) -> Path:
    """A short simulated walk (4.5 s; one 60 N slip on the left foot, or none), made once per session."""
    path = _cache() / f"{'slippy' if slips else 'clean'}{suffix}"
    if not path.exists():
        from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
        from vsfs_cli.sim.lipm import simulate
        from vsfs_cli.sim.logfiles import write_simulation

        injected = (InjectedSlip("left", 2.5, 0.2, 60.0),) if slips else ()
        spec = GaitSpec(
            mass=MASS, com_height=COM_HEIGHT, steps=2, stand_start=1.0, stand_end=0.5, slips=injected
        )
        write_simulation(simulate(spec), path)
    return path


def good_log(path: Path, slips: bool = False, write_config: bool = True) -> Path:
    """A real simulated log at `path` (.mcap or .csv), with a vsfs.toml beside it unless told not to."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if write_config and not (path.parent / "vsfs.toml").exists():
        (path.parent / "vsfs.toml").write_text(f"[robot]\nmass = {MASS}\ncom_height = {COM_HEIGHT}\n")
    shutil.copyfile(simulated(slips, path.suffix.lower()), path)
    return path


def broken_log(path: Path) -> Path:
    """A CSV log without the channels the analysis needs."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("time_s,temperature\n0.0,20.1\n0.001,20.1\n")
    return path


def crashing_log(path: Path) -> Path:
    """For the stand-in only: a log whose analysis kills its worker process."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("time_s,slip_left,slip_right\nCRASH\n")
    return path


def batch_command(root: Path, out: Path, jobs: int = 2) -> tuple[list[str], dict[str, str]]:
    """`vsfs batch ROOT --out OUT --jobs N` as a subprocess, importing this checkout."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    cmd = [sys.executable, "-m", "vsfs_cli", "batch", str(root), "--out", str(out), "--jobs", str(jobs)]
    return cmd, env
