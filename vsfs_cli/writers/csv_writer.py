"""`<stem>.slip.csv` (one row per grid step) and `<stem>.events.csv` (one row per slip event).

The slip table is written in fixed point, the same absolute resolution anywhere on the walk (float32
would lose it away from the origin: its step at x = 150 m is 1.5e-5 m): metres, m/s, m/s² and alpha
with 6 decimals, newtons with 4; stamp_ns, contact_* and slip_left/right as integers; time_s exactly,
from the integer nanoseconds, with the fewest decimals (at least 3) that every row needs. Trailing
zeros are kept: every value of a unit has the same decimals, and stripping would cost a pass per
column. A value that rounds to zero is "0.000000", never "-0.000000"; NaN is `nan`, infinities
`inf`/`-inf`. csv_format builds the text with integer numpy operations on 2 threads: a 5-minute
1 kHz log (300k rows, 73 MB) takes 0.35-0.45 s of CPU and ~0.3 s wall (arrow's float32 casts before
it: 0.7-0.8 s of CPU, 88 MB).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import IO

import numpy as np

from vsfs_cli.model.signals import LEGS, Analysis, Estimate, LegForces, SlipEvent
from vsfs_cli.writers.atomic import atomic_write
from vsfs_cli.writers.base import OutputJob
from vsfs_cli.writers.csv_format import format_rows

SLIP_SUFFIX = ".slip.csv"
EVENTS_SUFFIX = ".events.csv"
STEPS_SUFFIX = ".steps.csv"
OUTPUTS = (SLIP_SUFFIX, EVENTS_SUFFIX, STEPS_SUFFIX)

SLIP_COLUMNS: tuple[str, ...] = (
    "stamp_ns", "time_s",
    "com_x", "com_y",
    "com_vx", "com_vy", "com_ax", "com_ay",
    "com_offset_x", "com_offset_y",
    "ext_force_x", "ext_force_y",
    "zmp_x", "zmp_y",
    "alpha",
    "contact_left", "contact_right",
    "est_left_x", "est_left_y", "est_right_x", "est_right_y",
    "meas_left_x", "meas_left_y", "meas_right_x", "meas_right_y",
    "slip_left_x", "slip_left_y", "slip_right_x", "slip_right_y",
    "slip_left", "slip_right",
    "vel_left_x", "vel_left_y", "vel_right_x", "vel_right_y",
    "traction_left", "traction_right",
    "score_left", "score_right",
)  # fmt: skip

EVENT_COLUMNS: tuple[str, ...] = (
    "leg", "start_stamp_ns", "end_stamp_ns", "start_s", "end_s", "duration_s", "peak_slip_n",
    "distance_m", "peak_speed_mps", "direction_deg", "phase",
)  # fmt: skip

STEP_COLUMNS: tuple[str, ...] = (
    "leg", "step", "start_stamp_ns", "end_stamp_ns", "start_s", "end_s", "mean_fz_n",
    "peak_traction", "slipped", "distance_m", "peak_speed_mps", "peak_slip_n", "mu_kinetic",
)  # fmt: skip


def write(job: OutputJob) -> list[Path]:
    """The csv format: the three tables, named after the log's stem in the output directory."""
    slip = job.path(SLIP_SUFFIX)
    events = job.path(EVENTS_SUFFIX)
    steps = job.path(STEPS_SUFFIX)
    write_slip_csv(slip, job.analysis.estimate)
    write_events_csv(events, job.analysis)
    write_steps_csv(steps, job.analysis)
    return [slip, events, steps]


def slip_columns(est: Estimate) -> dict[str, np.ndarray]:
    """The slip table as named 1-D arrays, in SLIP_COLUMNS order (floats still float64)."""
    stamp = np.asarray(est.stamp_ns, dtype=np.int64)
    t0 = int(stamp[0]) if len(stamp) else 0
    cols: dict[str, np.ndarray] = {"stamp_ns": stamp, "time_s": (stamp - t0) / 1e9}

    def xy(prefix: str, values: np.ndarray, names: tuple[str, str] = ("x", "y")) -> None:
        values = np.asarray(values, dtype=np.float64)
        cols[f"{prefix}{names[0]}"] = values[:, 0]
        cols[f"{prefix}{names[1]}"] = values[:, 1]

    xy("com_", est.com)
    xy("com_", est.com_vel, ("vx", "vy"))
    xy("com_", est.com_acc, ("ax", "ay"))
    xy("com_offset_", est.com_offset)
    xy("ext_force_", est.ext_force)
    xy("zmp_", est.zmp)
    cols["alpha"] = np.asarray(est.alpha, dtype=np.float64)
    contact = np.asarray(est.contact, dtype=bool)
    cols["contact_left"] = contact[:, 0].astype(np.int8)
    cols["contact_right"] = contact[:, 1].astype(np.int8)
    for kind in LegForces._fields:
        for leg in LEGS:
            xy(f"{kind}_{leg}_", est.leg(leg)._asdict()[kind])
    slipping = np.asarray(est.slipping, dtype=bool)
    cols["slip_left"] = slipping[:, 0].astype(np.int8)
    cols["slip_right"] = slipping[:, 1].astype(np.int8)
    n = len(stamp)
    for leg in ("left", "right"):
        vel = getattr(est, f"vel_{leg}")
        xy(f"vel_{leg}_", np.full((n, 2), np.nan) if vel is None else vel)
    for name in ("traction", "score"):
        values = getattr(est, name)
        values = np.full((n, 2), np.nan) if values is None else np.asarray(values, dtype=np.float64)
        cols[f"{name}_left"], cols[f"{name}_right"] = values[:, 0], values[:, 1]
    assert tuple(cols) == SLIP_COLUMNS, "slip_columns out of step with SLIP_COLUMNS"
    return cols


def write_slip_csv(path: Path, est: Estimate) -> Path:
    cols = slip_columns(est)
    with atomic_write(path, "wb", sync_early=True) as f:  # the big one: synced as it is written
        f.write((",".join(SLIP_COLUMNS) + "\n").encode())
        for part in format_rows(_fixed_point(cols)):
            f.write(part)
    return path


def _fixed_point(cols: dict[str, np.ndarray]) -> list[tuple[np.ndarray, int]]:
    """The slip table as (values, decimals) for csv_format, in SLIP_COLUMNS order."""
    stamp = cols["stamp_ns"]
    ns = stamp - stamp[0] if len(stamp) else stamp
    digits = _time_decimals(ns)
    out = []
    for name, values in cols.items():
        if name == "time_s":
            out.append((ns // 10 ** (9 - digits), digits))  # exact: every row is a whole number of units
        elif values.dtype.kind == "f":
            out.append((values, _decimals(name)))
        else:
            out.append((values, 0))
    return out


def _decimals(name: str) -> int:
    """1 µm (m, m/s, m/s², alpha) or 0.1 mN (forces): the same resolution anywhere on the walk."""
    if name.startswith(("com_", "zmp_", "vel_", "traction_", "score_")) or name == "alpha":
        return 6
    if name.startswith(("ext_force_", "est_", "meas_", "slip_")):
        return 4
    raise AssertionError(f"no precision for slip column {name!r}")


def _time_decimals(ns: np.ndarray) -> int:
    """The fewest decimals (at least 3) that write every time_s exactly: 3 on a 1 ms grid."""
    for digits in range(3, 9):
        if not np.any(ns % 10 ** (9 - digits)):
            return digits
    return 9


def write_events_csv(path: Path, analysis: Analysis) -> Path:
    stamps = analysis.estimate.stamp_ns
    t0 = int(stamps[0]) if len(stamps) else 0
    with atomic_write(path) as f:
        write_events(f, analysis.events, t0)
    return path


def write_events(f: IO[str], events: tuple[SlipEvent, ...], t0_ns: int) -> None:
    """Events in time order (then left before right), times relative to t0_ns (the first row)."""
    writer = csv.writer(f, lineterminator="\n")
    writer.writerow(EVENT_COLUMNS)
    writer.writerows(event_rows(events, t0_ns))  # csv writes a float as repr(): shortest, exact


EventRow = tuple[str, int, int, float, float, float, float, float, float, float, str]


def event_rows(events: tuple[SlipEvent, ...], t0_ns: int) -> list[EventRow]:
    """The rows of `<stem>.events.csv` (EVENT_COLUMNS) as values, rounded as the file holds them: the
    one source of the file and of the API's events table."""
    return [
        (
            ev.leg,
            int(ev.start_ns),
            int(ev.end_ns),
            (int(ev.start_ns) - t0_ns) / 1e9,
            (int(ev.end_ns) - t0_ns) / 1e9,
            (int(ev.end_ns) - int(ev.start_ns)) / 1e9,
            round(float(ev.peak_n), 6),
            round(float(ev.distance_m), 6),
            round(float(ev.peak_speed_mps), 6),
            round(float(ev.direction_deg), 2),
            ev.phase,
        )
        for ev in sorted(events, key=lambda e: (e.start_ns, e.leg))
    ]


def write_steps_csv(path: Path, analysis: Analysis) -> Path:
    """One row per stance (core/friction.py), in time order; NaN where the log cannot tell."""
    stamps = analysis.estimate.stamp_ns
    t0 = int(stamps[0]) if len(stamps) else 0
    with atomic_write(path) as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(STEP_COLUMNS)
        for s in analysis.steps:
            writer.writerow(
                [s.leg, s.step, s.start_ns, s.end_ns, _seconds(s.start_ns - t0), _seconds(s.end_ns - t0),
                 _value(s.mean_fz_n, 4), _value(s.peak_traction), int(s.slipped), _value(s.distance_m),
                 _value(s.peak_speed_mps), _value(s.peak_slip_n, 4), _value(s.mu_kinetic)]
            )  # fmt: skip
    return path


def _value(x: float, decimals: int = 6) -> str:
    """A float rounded to `decimals`; NaN as nan, as in the slip table."""
    return repr(round(float(x), decimals))


def _seconds(ns: int) -> str:
    return repr(int(ns) / 1e9)
