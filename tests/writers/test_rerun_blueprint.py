"""Issue 21, item 17: the `.rrd` blueprint names only entities the recording holds, read back from the
file with Rerun's own CLI: a log without kinematics gets no speed plot, a foot without a kinetic μ no
μ line, and a fused analysis keeps all of them."""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from vsfs_cli.model.signals import Analysis, Friction, Signals
from vsfs_cli.writers import rerun_writer
from vsfs_cli.writers.base import OutputJob

RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or "rerun"
ENTITY = re.compile(r" - (/\S+) - ")
BLUEPRINT_STORE = ("/view", "/container", "/viewport", "/time_panel", "/blueprint_panel", "/selection_panel",
                   "/top_panel", "/__properties")  # fmt: skip


def _views(node: Any) -> list[Any]:
    """The views of a blueprint's container tree."""
    if hasattr(node, "root_container"):
        return _views(node.root_container)
    if hasattr(node, "origin"):
        return [node]
    return [v for child in node.contents for v in _views(child)]


def _named(views: list[Any]) -> set[str]:
    """Every entity a view names by path (its contents without the `/**` subtree queries)."""
    out = set()
    for view in views:
        contents = view.contents if isinstance(view.contents, list | tuple) else []
        out |= {f"/{c.lstrip('/')}" for c in contents if isinstance(c, str) and "*" not in c}
    return out


def _entities(path: Path) -> set[str]:
    text = subprocess.run(
        [RERUN, "rrd", "print", str(path)], capture_output=True, text=True, check=True
    ).stdout
    return {e for e in ENTITY.findall(text) if not e.startswith(BLUEPRINT_STORE)}


def _check(tmp_path: Path, analysis: Analysis, signals: Signals | None) -> set[str]:
    """What the blueprint names, having checked that the recording written beside it holds it."""
    job = OutputJob(analysis, tmp_path, "walk", signals=signals, timeline="header_time")
    [rrd] = rerun_writer.write(job)
    named, written = _named(_views(rerun_writer.blueprint(job, job.threshold()))), _entities(rrd)
    assert named <= written, f"the blueprint names entities the recording lacks: {sorted(named - written)}"
    return named


def test_without_kinematics_the_blueprint_has_no_speed_and_no_missing_mu(
    tmp_path: Path, gait_analysis: Analysis, gait_signals: Signals
) -> None:
    """As on the LIPM sample: traction and a static μ bound, no kinematics, no kinetic μ."""
    e = gait_analysis.estimate
    traction = np.where(e.contact, 0.05, np.nan)
    lipm = dataclasses.replace(gait_analysis, estimate=dataclasses.replace(e, traction=traction),
                               friction={"left": Friction(np.nan, np.nan, 0, 0.03, 0.01)})  # fmt: skip
    named = _check(tmp_path, lipm, gait_signals)
    assert not any(n.startswith("/motion/") for n in named)
    assert "/friction/left/traction" in named
    assert "/friction/left/mu_static_min" in named
    assert not any(n.endswith("/mu_kinetic") for n in named)
    assert "/friction/right/mu_static_min" not in named


def test_without_traction_or_friction_there_is_no_friction_view(
    tmp_path: Path, gait_analysis: Analysis, gait_signals: Signals
) -> None:
    named = _check(tmp_path, gait_analysis, gait_signals)
    assert not any(n.startswith(("/motion/", "/friction/")) for n in named)
    names = [v.name for v in _views(rerun_writer.blueprint(OutputJob(gait_analysis, tmp_path, "w"), 15.0))]
    assert not any("friction" in str(n) or "speed" in str(n) for n in names)


def test_a_fused_analysis_keeps_every_view(tmp_path: Path, analysis: Analysis) -> None:
    """make_analysis: velocities, traction, scores and events with speeds, and μ for the left foot."""
    rich = dataclasses.replace(analysis, friction={"left": Friction(0.2, 0.01, 30, 0.3, 0.02)})
    named = _check(tmp_path, rich, None)
    for leg in ("left", "right"):
        assert {f"/motion/{leg}/speed", f"/motion/{leg}/score", f"/friction/{leg}/traction"} <= named
    assert {"/motion/left/events", "/friction/left/mu_kinetic", "/friction/left/mu_static_min"} <= named


def _top(view: Any) -> float:
    return float(view.properties["ScalarAxis"].range.as_arrow_array().to_pylist()[0][1])


def test_fused_plots_are_not_scaled_by_a_touchdown_spike(tmp_path: Path, gait_analysis: Analysis) -> None:
    """The fused detector's events come from the contact point's motion: |F_slip| is scaled to its
    bulk in contact, and the speed plot shows the speed in contact (a swinging foot's is no slip)."""
    analysis, e = gait_analysis, gait_analysis.estimate
    k = int(np.flatnonzero(e.contact[:, 0])[5])
    slip_left = e.slip_left.copy()
    slip_left[k] = [700.0, 0.0]
    vel_left = np.where(e.contact[:, :1], 0.01, 3.0) * np.array([1.0, 0.0])  # 3 m/s in swing
    est = dataclasses.replace(e, slip_left=slip_left, vel_left=vel_left, score=np.zeros((len(e.stamp_ns), 2)))
    fused = dataclasses.replace(
        analysis, detector="fused", evidence=("kinematic", "friction", "vsfs"), estimate=est
    )
    views = {v.name: v for v in _views(rerun_writer.blueprint(OutputJob(fused, tmp_path, "w"), 15.0))}
    assert _top(views["left foot: |slip force| (N), threshold 15 N"]) < 350
    assert _top(views["left foot: contact-point speed (m/s) and slip score"]) < 2.0
    paper = dataclasses.replace(fused, detector="paper", evidence=("vsfs",))
    views = {v.name: v for v in _views(rerun_writer.blueprint(OutputJob(paper, tmp_path, "w"), 15.0))}
    peak = max(ev.peak_n for ev in paper.events if ev.leg == "left")
    assert _top(views["left foot: |slip force| (N), threshold 15 N"]) >= 1.15 * peak  # its events' peaks
