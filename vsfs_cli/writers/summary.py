"""`<stem>.summary.json`: the facts of one analysis, for people and for scripts (`vsfs analyze --json`)."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vsfs_cli.model.signals import GRID_PERIOD_NS, Analysis, Salvage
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
    outputs: Sequence[Path | str] = (),
    warnings: Sequence[str] = (),
    salvage: Salvage | None = None,
) -> dict[str, Any]:
    """A JSON-ready dict. Times in s, forces in N, bias in m/s². `segments` are [start, stop) rows.
    `salvage`: what the reader recovered of a cut-off recording (the summary's "salvage"; null if intact)."""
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
        }

    bias = np.asarray(analysis.bias, dtype=np.float64).ravel()
    return {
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
            }
            for e in sorted(analysis.events, key=lambda e: (e.start_ns, e.leg))
        ],
        "bias": {"x": _num(bias[0]) if bias.size > 0 else 0.0, "y": _num(bias[1]) if bias.size > 1 else 0.0},
        "c_ymax": _num(analysis.c_ymax) if analysis.c_ymax is not None else None,
        "split": split,
        "parameters": parameters or {},
        "outputs": [str(p) for p in outputs],
        "salvage": salvage_dict(salvage, t0),
        "warnings": list(warnings),
    }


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


def _default(obj: Any) -> Any:
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, tuple | set):
        return list(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to the summary JSON")
