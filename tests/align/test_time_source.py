"""Per-channel time_source: one sensor's header clock 200 ms off, fixed for that channel only (issue 3)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vsfs_cli.api import analyze_log
from vsfs_cli.config.options import Options
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

SPEC = GaitSpec(steps=1, stand_start=0.6, stand_end=0.4, imu_rate=500.0, ft_rate=500.0, zmp_rate=250.0,
                seed=11, slips=(InjectedSlip("right", 0.75, 0.2, 40.0),))  # fmt: skip
OFFSET_NS = 200_000_000
ROBOT = "[robot]\nmass = 114.0\ncom_height = 0.8\n"
LEFT_LOG = '[channels]\nleft = { topic = "/left_foot/wrench", time_source = "log" }\n'


def _run(tmp: Path, name: str, offset_ns: int, channels: str) -> tuple[np.ndarray, tuple[str, ...]]:
    sim = simulate(SPEC)
    left = sim.channels["left"]
    sim.channels["left"] = replace(left, header_ns=left.header_ns + offset_ns)  # its clock runs ahead
    (tmp / name).mkdir()
    (tmp / name / "vsfs.toml").write_text(ROBOT + channels, encoding="utf-8")
    path = write_simulation(sim, tmp / name / "log.mcap")[0]
    result = analyze_log(path, Options(out_dir=tmp / name / "out", formats=("csv",)))
    e = result.analysis.estimate
    return np.column_stack([e.stamp_ns, e.slip_left, e.slip_right, e.com]), result.warnings


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, tuple[np.ndarray, tuple[str, ...]]]:
    tmp = tmp_path_factory.mktemp("clocks")
    return {
        "reference": _run(tmp, "reference", 0, LEFT_LOG),  # no offset, left on log time
        "offset": _run(tmp, "offset", OFFSET_NS, ""),  # offset, every channel on header stamps
        "fixed": _run(tmp, "fixed", OFFSET_NS, LEFT_LOG),  # offset, left on log time
    }


def _clock(warnings: tuple[str, ...]) -> list[str]:
    return [w for w in warnings if w.startswith("log time minus header stamp differs")]


def test_the_offset_is_warned_with_the_per_channel_fix(runs) -> None:
    ref, _ = runs["reference"]
    got, warnings = runs["offset"]
    (clock,) = _clock(warnings)
    assert "left -200 ms" in clock
    assert "the sensors' clocks disagree" in clock
    assert clock.endswith(
        'use the log time for left: [channels] left = { topic = "/left_foot/wrench", time_source = "log" } '
        "(or --time-source log for all)"
    )
    n = min(len(ref), len(got))
    assert len(got) != len(ref) or np.abs(got[:n, 1:] - ref[:n, 1:]).max() > 1.0  # the offset does harm


def test_time_source_log_on_that_channel_only_fixes_it(runs) -> None:
    ref, ref_warnings = runs["reference"]
    got, warnings = runs["fixed"]
    np.testing.assert_array_equal(got[:, 0], ref[:, 0])
    assert np.abs(got[:, 1:] - ref[:, 1:]).max() <= 1e-6  # the left log times are the same in both
    (clock,) = _clock(warnings)
    assert clock.endswith("log time is used for left, as it should be")
    assert not _clock(ref_warnings)
