"""`<stem>.summary.json`: the facts of one analysis, for people and for scripts (`vsfs analyze --json`)."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vsfs_cli.model.signals import GRID_PERIOD_NS, Analysis, Salvage, Step, kinematics_facts
from vsfs_cli.version import __version__

SUFFIX = ".summary.json"
LEGS = ("left", "right")


def build_summary(
    analysis: Analysis,
    *,
    log_path: Path | str,
    parameters: dict[str, Any] | None = None,
    segments: Sequence[tuple[int, int]] = (),
    period_ns: int = GRID_PERIOD_NS,
    split: str | None = None,
    kinematics: str = "",
    kinematics_source: str = "",
    tf_lag: dict[str, float | bool] | None = None,
    kinematic_gaps: dict[str, float | int | str] | None = None,
    outputs: Sequence[Path | str] = (),
    warnings: Sequence[str] = (),
    salvage: Salvage | None = None,
) -> dict[str, Any]:
    """The summary as plain JSON data (dicts, lists, str, int, float, bool, None; no NaN), exactly what
    its file holds when read back. Times in s, forces in N, bias in m/s². `segments` are [start, stop)
    rows. `salvage`: what the reader recovered of a cut-off recording (the summary's "salvage"; null if
    intact). `kinematics_source`: RawLog's, which kinematics the reader chose and why (the summary's
    "kinematics_source", model.signals.kinematics_facts; null when no reader decided)."""
    est = analysis.estimate
    stamp = np.asarray(est.stamp_ns, dtype=np.int64)
    n = len(stamp)
    t0 = int(stamp[0]) if n else 0
    period_s = period_ns / 1e9
    segs = list(segments) or ([(0, n)] if n else [])
    contact = np.asarray(est.contact, dtype=bool).reshape(n, 2)
    slipping = np.asarray(est.slipping, dtype=bool).reshape(n, 2)

    legs: dict[str, Any] = {}
    for i, leg in enumerate(LEGS):
        events = [e for e in analysis.events if e.leg == leg]
        slip = np.asarray(est.leg(leg).slip, dtype=np.float64).reshape(n, 2)
        magnitude = np.hypot(slip[:, 0], slip[:, 1])
        in_contact = magnitude[contact[:, i]]
        legs[leg] = {
            "events": len(events),
            "peak_slip_n": _num(max(e.peak_n for e in events)) if events else None,
            # the largest |F_slip| in contact, event or not: what a threshold could be compared with
            "max_slip_force_in_contact_n": (
                _num(np.nanmax(in_contact)) if np.isfinite(in_contact).any() else None
            ),
            "time_in_contact_s": _num(int(contact[:, i].sum()) * period_s),
            "slip_time_s": _num(int(slipping[:, i].sum()) * period_s),
            **_friction(analysis, leg),
        }

    bias = np.asarray(analysis.bias, dtype=np.float64).ravel()
    summary = {
        "vsfs_version": __version__,
        "log": str(log_path),
        "start_stamp_ns": t0,
        "duration_s": _num((int(stamp[-1]) - t0) / 1e9) if n else 0.0,
        "samples": n,
        "period_s": period_s,
        "segments": [
            {
                "start_s": _num((int(stamp[a]) - t0) / 1e9),
                "end_s": _num((int(stamp[b - 1]) - t0) / 1e9),
                "samples": int(b - a),
            }
            for a, b in segs
            if b > a
        ],
        "legs": legs,
        # the columns of <stem>.events.csv, by the same names
        "events": [
            {
                "leg": e.leg,
                "start_stamp_ns": int(e.start_ns),
                "end_stamp_ns": int(e.end_ns),
                "start_s": _num((e.start_ns - t0) / 1e9),
                "end_s": _num((e.end_ns - t0) / 1e9),
                "duration_s": _num(e.duration_s),
                "peak_slip_n": _num(e.peak_n),
                "distance_m": _num(e.distance_m),
                "peak_speed_mps": _num(e.peak_speed_mps),
                "direction_deg": _num(e.direction_deg),
                "phase": e.phase,
            }
            for e in sorted(analysis.events, key=lambda e: (e.start_ns, e.leg))
        ],
        "bias": {"x": _num(bias[0]) if bias.size > 0 else 0.0, "y": _num(bias[1]) if bias.size > 1 else 0.0},
        "c_ymax": _num(analysis.c_ymax) if analysis.c_ymax is not None else None,
        "split": split,
        "detector": analysis.detector,
        "evidence": list(analysis.evidence),
        "kinematics": kinematics or None,
        "kinematics_source": kinematics_facts(kinematics_source),
        # the TF stamps' lag behind the IMU's, estimated from their motion and taken out (align/lag.py)
        "tf_lag": _nums(dict(tf_lag)) if tf_lag else None,
        # the holes in the kinematics' topic, whose rows have no contact point (align/kinematics.py)
        "kinematic_gaps": dict(kinematic_gaps) if kinematic_gaps else None,
        "odometry_noise_mps": _num(analysis.odometry_noise) if analysis.odometry_noise is not None else None,
        # the noise floors measured in the log and the fused detector's thresholds scaled to them
        "noise_floors": _nums(dict(analysis.noise_floors)) if analysis.noise_floors else None,
        "steps": [_step(s, t0) for s in analysis.steps],
        "parameters": parameters or {},
        "outputs": [str(p) for p in outputs],
        "salvage": salvage_dict(salvage, t0),
        "warnings": list(warnings),
    }
    plain: dict[str, Any] = _plain(summary)
    return plain


def _friction(analysis: Analysis, leg: str) -> dict[str, Any]:
    """μ of one foot (None where the log cannot tell; see core/friction.py)."""
    f = analysis.friction.get(leg)
    if f is None:
        return {}
    return {
        "mu_kinetic": _num(f.mu_kinetic),
        "mu_kinetic_sd": _num(f.mu_kinetic_sd),
        "mu_kinetic_samples": f.mu_kinetic_samples,
        "mu_static_min": _num(f.mu_static_min),
        "mu_static_min_sd": _num(f.mu_static_min_sd),
        "steps": sum(1 for s in analysis.steps if s.leg == leg),
        "slipped_steps": sum(1 for s in analysis.steps if s.leg == leg and s.slipped),
    }


def _step(step: Step, t0: int) -> dict[str, Any]:
    """One row of <stem>.steps.csv."""
    return {
        "leg": step.leg,
        "step": step.step,
        "start_stamp_ns": step.start_ns,
        "end_stamp_ns": step.end_ns,
        "start_s": _num((step.start_ns - t0) / 1e9),
        "end_s": _num((step.end_ns - t0) / 1e9),
        "mean_fz_n": _num(step.mean_fz_n),
        "peak_traction": _num(step.peak_traction),
        "slipped": step.slipped,
        "distance_m": _num(step.distance_m),
        "peak_speed_mps": _num(step.peak_speed_mps),
        "peak_slip_n": _num(step.peak_slip_n),
        "mu_kinetic": _num(step.mu_kinetic),
    }


def _nums(d: dict[str, Any]) -> dict[str, Any]:
    """Floats that JSON can hold (NaN -> null)."""
    return {k: _num(v) if isinstance(v, float) else v for k, v in d.items()}


def salvage_dict(salvage: Salvage | None, t0: int = 0) -> dict[str, Any] | None:
    """The summary's "salvage": bytes read of bytes present, messages recovered, the last good time
    (absolute, and in s from the analysis' first row when t0 is given). None for an intact log."""
    if salvage is None:
        return None
    return {
        "reason": salvage.reason,
        "bytes_read": salvage.bytes_read,
        "bytes_present": salvage.bytes_present,
        "messages": salvage.messages,
        "last_good_stamp_ns": salvage.last_good_ns,
        "last_good_s": _num((salvage.last_good_ns - t0) / 1e9) if t0 else None,
    }


def write_summary(path: Path, summary: dict[str, Any]) -> Path:
    from vsfs_cli.writers.atomic import atomic_write

    with atomic_write(path) as f:
        f.write(dumps(summary) + "\n")
    return path


def dumps(summary: dict[str, Any]) -> str:
    return json.dumps(summary, indent=2, allow_nan=False, default=_default)


def _num(value: Any) -> float | None:
    """A float for JSON; NaN/inf become null (JSON has neither)."""
    value = float(value)
    return value if math.isfinite(value) else None


def _plain(obj: Any) -> Any:
    """obj with everything JSON holds differently made what reading it back gives (the parameters come
    as dataclass fields: tuples, Paths, numpy scalars)."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | set):
        return [_plain(v) for v in obj]
    if isinstance(obj, bool) or obj is None:
        return obj
    if isinstance(obj, float):
        return float(obj)  # NaN stays: the file refuses it (allow_nan=False), as it always did
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, str):
        return str.__str__(obj)
    return _plain(_default(obj))


def _default(obj: Any) -> Any:
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple | set):
        return list(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to the summary JSON")
