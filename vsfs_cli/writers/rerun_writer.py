"""`<stem>.rrd`: a Rerun recording of the analysis with a default blueprint.

The only module that imports rerun (lazily, inside functions: `vsfs --help` stays fast). Everything
per-step goes in with `send_columns`, one call per entity, on a timeline named after the input's time
base (`OutputJob.timeline`), never Rerun's own `log_time`.

Entities:
  top/com, top/zmp, top/feet/{left,right}, top/force/{left,right}, top/slip/{left,right}, top/path/com
  forces/{left,right}/{estimated,measured,slip,threshold,events}
  lateral/{com_y,zmp_y}, contact/{left,right}, phase, events (text log)
The footprints are estimated: the ZMP averaged over each single support of that foot, held until the
foot's next single support (the log carries no foot poses).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.model.signals import DOUBLE, F64, FLIGHT, LEFT, PHASE_NAMES, RIGHT, Analysis, Estimate
from vsfs_cli.writers.base import OutputJob, atomic_target

APP_ID = "vsfs"
LEG_COLORS = {"left": (31, 119, 180), "right": (255, 127, 14)}
SLIP_COLOR = (214, 39, 40)
COM_COLOR = (40, 40, 40)
ZMP_COLOR = (44, 160, 44)
SWING_COLOR = (170, 170, 170)
ARROW_M_PER_N = 0.004  # top-down arrows: 100 N draws 0.4 m
FOOT_HALF_SIZE = (0.11, 0.05, 0.005)
ABSOLUTE_AFTER_NS = 10**17  # stamps beyond ~1973: an epoch time base, shown as dates
PATH_POINTS = 20_000  # decimated static CoM path in the top view
# Per-step entities go in blocks of rows, each flushed to the file before the next is built: Rerun
# encodes a whole send at once, so an hour's grid sent whole per entity held ~2.5 GB more than the
# analysis itself; blocks of this size keep the writer's own memory flat whatever the log's length.
SEND_ROWS = 1 << 16


def footprints(e: Estimate) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Estimated foot positions (N, 2) each, from the ZMP during that foot's single supports."""
    out = []
    for code in (LEFT, RIGHT):
        mask = e.phase == code
        pos = np.full((len(mask), 2), np.nan)
        edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            pos[a] = np.median(e.zmp[a:b], axis=0)
        filled = _ffill(pos)
        if np.isnan(filled).all():  # never in single support: put the foot under the ZMP
            filled = e.zmp.copy()
        out.append(_bfill_first(filled))
    return out[0], out[1]


def _ffill(a: NDArray[np.float64]) -> NDArray[np.float64]:
    idx = np.where(~np.isnan(a[:, 0]), np.arange(len(a)), 0)
    np.maximum.accumulate(idx, out=idx)
    return a[idx]


def _bfill_first(a: NDArray[np.float64]) -> NDArray[np.float64]:
    good = np.flatnonzero(~np.isnan(a[:, 0]))
    if len(good):
        a[: good[0]] = a[good[0]]
    return a


def _time_column(rr: Any, timeline: str, stamp_ns: NDArray[np.int64]) -> Any:
    if len(stamp_ns) and int(stamp_ns[0]) > ABSOLUTE_AFTER_NS:
        return rr.TimeColumn(timeline, timestamp=stamp_ns.astype("datetime64[ns]"))
    return rr.TimeColumn(timeline, duration=stamp_ns.astype("timedelta64[ns]"))


def _xyz(xy: NDArray[np.float64], z: float = 0.0) -> NDArray[np.float32]:
    out = np.empty((len(xy), 3), dtype=np.float32)
    out[:, :2] = xy
    out[:, 2] = z
    return out


def _range(*arrays: NDArray[np.float64], floor: float = 1.0) -> tuple[float, float]:
    """A symmetric y range that holds every finite value, with a margin."""
    peak = max([floor, *(float(np.nanmax(np.abs(a))) for a in arrays if a.size)])
    return (-1.1 * peak, 1.1 * peak)


def optional_entities(job: OutputJob) -> frozenset[str]:
    """The entities written only when the analysis has their data (the rest always are): the writer
    logs exactly these and the blueprint shows only what is written, so a log without kinematics gets
    no empty speed plot and a foot without a kinetic μ no μ line."""
    analysis, e = job.analysis, job.analysis.estimate
    if not len(e.stamp_ns):
        return frozenset()
    out = set()
    sig = job.signals
    for leg in ("left", "right"):
        if sig is not None and len(sig) == len(e.stamp_ns):
            out.add(f"forces/{leg}/vertical")
        vel = e.vel_left if leg == "left" else e.vel_right
        if vel is not None and np.isfinite(vel).any():
            out.add(f"motion/{leg}/speed")
        if e.score is not None:
            out.add(f"motion/{leg}/score")
        if any(ev.leg == leg and np.isfinite(ev.peak_speed_mps) for ev in analysis.events):
            out.add(f"motion/{leg}/events")
        if e.traction is not None and np.isfinite(e.traction[:, 0 if leg == "left" else 1]).any():
            out.add(f"friction/{leg}/traction")
        f = analysis.friction.get(leg)
        for name in ("mu_kinetic", "mu_static_min"):
            if f is not None and np.isfinite(getattr(f, name)):
                out.add(f"friction/{leg}/{name}")
    if analysis.events:
        out.add("events")
    if analysis.steps:
        out.add("steps")
    return frozenset(out)


def _friction_range(job: OutputJob) -> tuple[float, float]:
    """The friction plots' y range: the traction used (its 99th percentile, so that the touch-down
    spikes of a nearly unloaded foot do not set it; while sliding, its 95th) and every μ estimate,
    with a margin."""
    e = job.analysis.estimate
    finite = e.traction[np.isfinite(e.traction)] if e.traction is not None else np.zeros(0)
    values = [float(np.percentile(finite, 99))] if finite.size else []
    if e.traction is not None:  # the traction while sliding is the evidence of μ kinetic: keep it in view
        sliding = e.traction[e.slipping & np.isfinite(e.traction)]
        values += [float(np.percentile(sliding, 95))] if sliding.size else []
    for f in job.analysis.friction.values():
        values += [
            v for v in (f.mu_kinetic + np.nan_to_num(f.mu_kinetic_sd), f.mu_static_min) if np.isfinite(v)
        ]
    top = 1.15 * max(values, default=0.0)
    return (0.0, top if top > 0 else 1.0)


def _speed_top(e: Estimate, leg: str) -> float:
    """The top of a foot's contact-point speed in contact (its 99.9th percentile), with a margin."""
    speed = _speed_in_contact(e, leg)
    finite = speed[np.isfinite(speed)] if speed is not None else np.zeros(0)
    return 1.15 * float(np.percentile(finite, 99.9)) if finite.size else 0.0


def _speed_in_contact(e: Estimate, leg: str) -> NDArray[np.float64] | None:
    """A foot's contact-point speed while in contact (NaN in swing, where its speed says nothing
    about slipping), or None without kinematics."""
    vel = e.vel_left if leg == "left" else e.vel_right
    if vel is None:
        return None
    in_contact = e.contact[:, 0 if leg == "left" else 1]
    out: NDArray[np.float64] = np.where(in_contact, np.hypot(vel[:, 0], vel[:, 1]), np.nan)
    return out


def _slip_top(analysis: Analysis, i: int, threshold: float) -> float:
    """The |slip force| plot's top: the threshold with a margin, the bulk of |F_slip| in contact (its
    99.9th percentile, not a touch-down spike) and, where |F_slip| made the events, their peaks."""
    e, leg = analysis.estimate, ("left", "right")[i]
    slip = e.leg(leg).slip
    in_contact = np.hypot(slip[:, 0], slip[:, 1])[e.contact[:, i]]
    in_contact = in_contact[np.isfinite(in_contact)]
    bulk = float(np.percentile(in_contact, 99.9)) if in_contact.size else 0.0
    peaks = [] if analysis.from_score else [ev.peak_n for ev in analysis.events if ev.leg == leg]
    return max(1.6 * threshold, 1.15 * bulk, 1.15 * max(peaks, default=0.0))


def blueprint(job: OutputJob, threshold: float, written: frozenset[str] | None = None) -> Any:
    """The default layout, of the entities written (`optional_entities` besides those always there).
    Plot y ranges are set explicitly so the threshold is always in view."""
    import rerun.blueprint as rrb

    have = optional_entities(job) if written is None else written
    legs = []
    e = job.analysis.estimate
    for i, leg in enumerate(("left", "right")):
        force_axis = slip_axis = None
        if len(e.stamp_ns):
            force_axis = rrb.ScalarAxis(range=_range(e.leg(leg).est, e.leg(leg).meas))
            slip_axis = rrb.ScalarAxis(range=(0.0, _slip_top(job.analysis, i, threshold)))
        legs.append(
            rrb.TimeSeriesView(
                name=f"{leg} foot: estimated vs measured force (N)",
                origin=f"forces/{leg}",
                contents=[f"forces/{leg}/estimated", f"forces/{leg}/measured"],
                axis_y=force_axis,
            )
        )
        legs.append(
            rrb.TimeSeriesView(
                name=f"{leg} foot: |slip force| (N), threshold {threshold:g} N",
                origin=f"forces/{leg}",
                contents=[f"forces/{leg}/slip", f"forces/{leg}/threshold", f"forces/{leg}/events"],
                axis_y=slip_axis,
            )
        )
    physical = []  # the fused detector's evidence: slip speed beside |F_slip|, friction used vs μ
    for leg in ("left", "right"):
        motion = [p for p in (f"motion/{leg}/{k}" for k in ("speed", "score", "events")) if p in have]
        if motion:
            named = (("contact-point speed (m/s)", "speed"), ("slip score", "score"))
            what = " and ".join(k for k, p in named if f"motion/{leg}/{p}" in have) or "slips"
            axis = rrb.ScalarAxis(range=(0.0, max(1.05, _speed_top(e, leg))))  # the score's 0-1 and speeds
            physical.append(
                rrb.TimeSeriesView(
                    name=f"{leg} foot: {what}", origin=f"motion/{leg}", contents=motion, axis_y=axis
                )
            )
        friction = [p for p in (f"friction/{leg}/{k}" for k in ("traction", "mu_kinetic", "mu_static_min"))
                    if p in have]  # fmt: skip
        if f"friction/{leg}/traction" in have:
            physical.append(
                rrb.TimeSeriesView(
                    name=f"{leg} foot: friction used |F_t|/F_n vs the μ estimates",
                    origin=f"friction/{leg}",
                    contents=friction,
                    axis_y=rrb.ScalarAxis(range=_friction_range(job)),
                )
            )
    (cx, cy), height = _frame_on_feet(e)
    top = rrb.Spatial3DView(
        name="top-down: CoM, ZMP, feet, forces",
        origin="top",
        eye_controls=rrb.EyeControls3D(
            position=(cx, cy, height), look_target=(cx, cy, 0.0), eye_up=(0.0, 1.0, 0.0)
        ),
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.1),
    )
    # the events as a table (one static document: readable at any time cursor); the time-stamped
    # WARN log entries of each event are on `events` too
    events = rrb.TextDocumentView(name="slip events", origin="events_table")
    overview = [
        top,
        rrb.TimeSeriesView(
            name="lateral CoM and ZMP (m)",
            origin="lateral",
            axis_y=rrb.ScalarAxis(range=_range(e.com[:, 1], e.zmp[:, 1], floor=0.01))
            if len(e.stamp_ns)
            else None,
        ),
        rrb.StateTimelineView(name="contact and support phase", contents=["contact/**", "phase"]),
        events,
    ]
    shares = [2.2, 1.1, 1.3, 1.2]
    if "steps" in have:
        overview.append(rrb.TextLogView(name="steps", origin="steps"))
        shares.append(0.9)
    columns = [rrb.Vertical(*overview, row_shares=shares), rrb.Vertical(*legs)]
    if physical:
        columns.append(rrb.Vertical(*physical))
    return rrb.Blueprint(
        rrb.Horizontal(*columns, column_shares=[1.15, 1.3, 1.3][: len(columns)]),
        rrb.TimePanel(timeline=job.timeline, state="collapsed"),
        collapse_panels=True,
    )


def _frame_on_feet(e: Estimate | None) -> tuple[tuple[float, float], float]:
    """Where the top-down camera looks, and from how high, so that both feet over the whole walk
    (their footprints, else the ZMP's path) fill the view with a margin: a ~60° field of view sees
    about its height across."""
    if e is None or not len(e.stamp_ns):
        return (0.0, 0.0), 2.5
    points = np.vstack([*footprints(e), e.zmp, e.com])
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):
        return (0.0, 0.0), 2.5
    low, high = points.min(axis=0), points.max(axis=0)
    center = (low + high) / 2
    extent = float(max(high[0] - low[0], 1.6 * (high[1] - low[1]))) + 2 * FOOT_MARGIN_M
    return (float(center[0]), float(center[1])), max(0.3, 0.75 * extent)


FOOT_MARGIN_M = 0.15  # around the feet in the top-down view: a foot's length

SUFFIX = ".rrd"
OUTPUTS = (SUFFIX,)


def write(job: OutputJob) -> list[Path]:
    """`<stem>.rrd` in the output directory, written atomically."""
    import rerun as rr

    if job.timeline == "log_time":
        raise ValueError("the Rerun timeline may not be named log_time (Rerun adds its own)")
    path = job.path(SUFFIX)
    threshold = job.threshold()
    with atomic_target(path) as tmp:
        rec = rr.RecordingStream(APP_ID, send_properties=True)
        have = optional_entities(job)
        rec.save(tmp, default_blueprint=blueprint(job, threshold, have))
        rec.send_recording_name(job.stem)
        _log_all(rr, rec, job, threshold, have)
        rec.flush()
        rec.disconnect()
    return [path]


def log_into(job: OutputJob, recording: Any = None) -> Any:
    """Log what `write` saves, blueprint included, into a live Rerun recording instead of a file: the
    given one, else the current one (`rr.init`), else a new "vsfs" one made current, so that
    `rr.notebook_show()` shows it. Returns the recording used. (job.out_dir is not used.)"""
    import rerun as rr

    if job.timeline == "log_time":
        raise ValueError("the Rerun timeline may not be named log_time (Rerun adds its own)")
    rec = recording if recording is not None else rr.get_data_recording()
    if rec is None:
        rr.init(APP_ID)
        rec = rr.get_global_data_recording()
    assert rec is not None
    threshold = job.threshold()
    have = optional_entities(job)
    rec.send_blueprint(blueprint(job, threshold, have))
    rec.send_recording_name(job.stem)
    _log_all(rr, rec, job, threshold, have)
    return rec


@dataclass(frozen=True)
class _Sink:
    """One recording and the timeline every column is sent on."""

    rr: Any
    rec: Any
    job: OutputJob

    def at(self, stamps: NDArray[np.int64]) -> list[Any]:
        return [_time_column(self.rr, self.job.timeline, stamps)]

    def static(self, entity: str, archetype: Any) -> None:
        self.rec.log(entity, archetype, static=True)

    def send(self, entity: str, *columns: Any, times: list[Any]) -> None:
        """A few rows at the given times (events, the ends of a constant line)."""
        self.rec.send_columns(entity, indexes=times, columns=[c for cols in columns for c in cols])

    def rows(self, entity: str, build: Callable[[slice], Any]) -> None:
        """One value per grid step: build(rows) makes the columns of a block of rows, sent in blocks
        of SEND_ROWS, each flushed (SEND_ROWS: why)."""
        stamp = self.job.analysis.estimate.stamp_ns
        for a in range(0, len(stamp), SEND_ROWS):
            part = slice(a, min(a + SEND_ROWS, len(stamp)))
            self.rec.send_columns(entity, indexes=self.at(stamp[part]), columns=build(part))
            self.rec.flush()


def _log_all(rr: Any, rec: Any, job: OutputJob, threshold: float, have: frozenset[str]) -> None:
    analysis = job.analysis
    e = analysis.estimate
    if len(e.stamp_ns) == 0:
        return
    sink = _Sink(rr, rec, job)
    _log_top(sink, e)
    feet = dict(zip(("left", "right"), footprints(e), strict=True))
    for i, leg in enumerate(("left", "right")):
        _log_foot(sink, e, leg, i, feet[leg])
        _log_forces(sink, analysis, leg, threshold, have)
        _states(rr, rec, job, e.stamp_ns, np.where(e.contact[:, i], "stance", "swing"), f"contact/{leg}")
    _log_lateral(sink, e)
    _log_events(sink, analysis)
    _log_physical(sink, analysis, have)


def _log_top(sink: _Sink, e: Estimate) -> None:
    """The top-down view: the CoM's path, the CoM and the ZMP."""
    rr = sink.rr
    sink.static("top", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    step = max(1, len(e.stamp_ns) // PATH_POINTS)
    sink.static(
        "top/path/com",
        rr.LineStrips3D([_xyz(e.com[::step], -0.002)], colors=[(120, 120, 120)], radii=[0.003]),
    )
    sink.static("top/com", rr.Points3D.from_fields(radii=[0.025], colors=[COM_COLOR], labels=["CoM"]))
    sink.rows("top/com", lambda r: rr.Points3D.columns(positions=_xyz(e.com[r], 0.01)))
    sink.static("top/zmp", rr.Points3D.from_fields(radii=[0.018], colors=[ZMP_COLOR], labels=["ZMP"]))
    sink.rows("top/zmp", lambda r: rr.Points3D.columns(positions=_xyz(e.zmp[r], 0.012)))


def _log_foot(sink: _Sink, e: Estimate, leg: str, i: int, foot: F64) -> None:
    """One foot from above: its box (coloured while in contact), measured force and slip arrows."""
    rr = sink.rr
    color = np.array(LEG_COLORS[leg], dtype=np.uint8)
    swing = np.array(SWING_COLOR, dtype=np.uint8)
    sink.static(
        f"top/feet/{leg}",
        rr.Boxes3D.from_fields(half_sizes=[FOOT_HALF_SIZE], labels=[leg], fill_mode="solid"),
    )
    sink.rows(f"top/feet/{leg}", lambda r: rr.Boxes3D.columns(
        centers=_xyz(foot[r]), colors=np.where(e.contact[r, i, None], color, swing)))  # fmt: skip
    forces = e.leg(leg)
    sink.static(f"top/force/{leg}", rr.Arrows3D.from_fields(colors=[LEG_COLORS[leg]], radii=[0.006]))
    sink.rows(f"top/force/{leg}", lambda r: rr.Arrows3D.columns(
        vectors=_xyz(forces.meas[r] * ARROW_M_PER_N), origins=_xyz(foot[r], 0.02)))  # fmt: skip
    sink.static(f"top/slip/{leg}", rr.Arrows3D.from_fields(colors=[SLIP_COLOR], radii=[0.008]))
    sink.rows(f"top/slip/{leg}", lambda r: rr.Arrows3D.columns(
        vectors=_xyz(forces.slip[r] * ARROW_M_PER_N), origins=_xyz(foot[r], 0.03)))  # fmt: skip


def _log_forces(sink: _Sink, analysis: Analysis, leg: str, threshold: float, have: frozenset[str]) -> None:
    """One leg's plots: estimated and measured force, |slip force| with the threshold, the vertical
    force (when the signals are there) and the slip events' peaks."""
    rr, e = sink.rr, analysis.estimate
    forces = e.leg(leg)
    color = np.array(LEG_COLORS[leg], dtype=np.uint8)
    base = f"forces/{leg}"
    sink.static(
        f"{base}/estimated",
        rr.SeriesLines(
            names=["estimated x", "estimated y"], colors=[color, _lighter(color)], widths=[2.0, 2.0]
        ),
    )
    sink.rows(f"{base}/estimated", lambda r: rr.Scalars.columns(scalars=forces.est[r]))
    sink.static(
        f"{base}/measured",
        rr.SeriesLines(
            names=["measured x", "measured y"], colors=[(150, 150, 150), (220, 220, 220)], widths=[1.0, 1.0]
        ),
    )
    sink.rows(f"{base}/measured", lambda r: rr.Scalars.columns(scalars=forces.meas[r]))
    sink.static(f"{base}/slip", rr.SeriesLines(names=["|slip force|"], colors=[SLIP_COLOR], widths=[1.5]))
    slip = forces.slip
    sink.rows(f"{base}/slip", lambda r: rr.Scalars.columns(scalars=np.hypot(slip[r, 0], slip[r, 1])))
    sink.static(f"{base}/threshold", rr.SeriesLines(names=["threshold"], colors=[(120, 120, 120)]))
    sink.send(
        f"{base}/threshold",
        rr.Scalars.columns(scalars=[threshold, threshold]),
        times=sink.at(e.stamp_ns[[0, -1]]),
    )
    sig = sink.job.signals
    if sig is not None and f"{base}/vertical" in have:
        sink.static(f"{base}/vertical", rr.SeriesLines(names=["vertical force"], colors=[(150, 150, 150)]))
        fz = sig.force(leg)
        sink.rows(f"{base}/vertical", lambda r: rr.Scalars.columns(scalars=fz[r, 2]))
    events = [ev for ev in analysis.events if ev.leg == leg]
    sink.static(
        f"{base}/events",
        rr.SeriesPoints(
            names=["slip event (peak)"], colors=[SLIP_COLOR], markers=["cross"], marker_sizes=[6.0]
        ),
    )
    if events:
        sink.send(
            f"{base}/events",
            rr.Scalars.columns(scalars=[ev.peak_n for ev in events]),
            times=sink.at(_peak_stamps(e, events)),
        )


def _log_lateral(sink: _Sink, e: Estimate) -> None:
    """Lateral CoM and ZMP, and the support phase."""
    rr = sink.rr
    sink.static("lateral/com_y", rr.SeriesLines(names=["CoM y"], colors=[COM_COLOR]))
    sink.rows("lateral/com_y", lambda r: rr.Scalars.columns(scalars=e.com[r, 1]))
    sink.static("lateral/zmp_y", rr.SeriesLines(names=["ZMP y"], colors=[ZMP_COLOR]))
    sink.rows("lateral/zmp_y", lambda r: rr.Scalars.columns(scalars=e.zmp[r, 1]))
    names = np.array([PHASE_NAMES[c] for c in (DOUBLE, LEFT, RIGHT, FLIGHT)])
    _states(rr, sink.rec, sink.job, e.stamp_ns, names[np.clip(e.phase, 0, 3)], "phase")


def _log_events(sink: _Sink, analysis: Analysis) -> None:
    """The slip events as a table (a markdown document) and as a text log, one warning at each start."""
    evs = sorted(analysis.events, key=lambda ev: ev.start_ns)
    t0 = int(analysis.estimate.stamp_ns[0]) if len(analysis.estimate.stamp_ns) else 0
    rows = [
        f"| {ev.leg} | {(ev.start_ns - t0) / 1e9:.3f} | {ev.duration_s:.3f} | {ev.peak_n:.1f} |" for ev in evs
    ]
    table = "\n".join(["| leg | start s | duration s | peak N |", "|---|---:|---:|---:|", *rows])
    sink.static(
        "events_table",
        sink.rr.TextDocument(table if evs else "no slip events", media_type=sink.rr.MediaType.MARKDOWN),
    )
    if not evs:
        return
    texts = [
        f"{ev.leg} foot slip at {(ev.start_ns - t0) / 1e9:.3f} s: {ev.duration_s * 1e3:.0f} ms,"
        f" peak {ev.peak_n:.1f} N"
        for ev in evs
    ]
    sink.send(
        "events",
        sink.rr.TextLog.columns(text=texts, level=["WARN"] * len(evs)),
        times=sink.at(np.array([ev.start_ns for ev in evs], dtype=np.int64)),
    )


def _log_physical(sink: _Sink, analysis: Analysis, have: frozenset[str]) -> None:
    """Contact-point speed and slip score, friction used against the μ estimates, the step table:
    the entities of `have` (optional_entities) only."""
    rr, rec, job, send = sink.rr, sink.rec, sink.job, sink.send
    e = analysis.estimate
    ends = [_time_column(rr, job.timeline, e.stamp_ns[[0, -1]])]
    for i, leg in enumerate(("left", "right")):
        color = np.array(LEG_COLORS[leg], dtype=np.uint8)
        if f"motion/{leg}/speed" in have:
            line = rr.SeriesLines(names=["contact-point speed (in contact)"], colors=[color])
            rec.log(f"motion/{leg}/speed", line, static=True)
            speed = _speed_in_contact(e, leg)
            assert speed is not None  # in `have`: the leg has a velocity
            sink.rows(f"motion/{leg}/speed", _scalars(rr, speed))
        if f"motion/{leg}/score" in have and e.score is not None:
            rec.log(
                f"motion/{leg}/score", rr.SeriesLines(names=["slip score"], colors=[SLIP_COLOR]), static=True
            )
            sink.rows(f"motion/{leg}/score", _scalars(rr, e.score[:, i]))
        if f"motion/{leg}/events" in have:
            events = [ev for ev in analysis.events if ev.leg == leg and np.isfinite(ev.peak_speed_mps)]
            rec.log(f"motion/{leg}/events", rr.SeriesPoints(names=["slip (peak speed)"], colors=[SLIP_COLOR],
                    markers=["cross"], marker_sizes=[6.0]), static=True)  # fmt: skip
            peaks = np.array([ev.start_ns for ev in events], dtype=np.int64)
            send(f"motion/{leg}/events", rr.Scalars.columns(scalars=[ev.peak_speed_mps for ev in events]),
                 times=[_time_column(rr, job.timeline, peaks)])  # fmt: skip
        if f"friction/{leg}/traction" in have and e.traction is not None:
            rec.log(
                f"friction/{leg}/traction", rr.SeriesLines(names=["|F_t|/F_n"], colors=[color]), static=True
            )
            sink.rows(f"friction/{leg}/traction", _scalars(rr, e.traction[:, i]))
        f = analysis.friction.get(leg)
        for name, shade in (("mu_kinetic", (200, 60, 60)), ("mu_static_min", (60, 60, 200))):
            if f"friction/{leg}/{name}" in have:
                value = getattr(f, name)
                line = rr.SeriesLines(names=[name.replace("_", " ")], colors=[shade])
                rec.log(f"friction/{leg}/{name}", line, static=True)
                send(f"friction/{leg}/{name}", rr.Scalars.columns(scalars=[value, value]), times=ends)
    if "steps" in have:
        steps = analysis.steps
        texts = [
            f"{s.leg} step {s.step}: {(s.end_ns - s.start_ns) / 1e6:.0f} ms, mean Fz {s.mean_fz_n:.0f} N, "
            f"peak traction {s.peak_traction:.2f}"
            + (f", SLIPPED {s.distance_m * 1e3:.1f} mm" if s.slipped else "")
            + (f", mu_k {s.mu_kinetic:.3f}" if np.isfinite(s.mu_kinetic) else "")
            for s in steps
        ]
        starts = np.array([s.start_ns for s in steps], dtype=np.int64)
        levels = ["WARN" if s.slipped else "INFO" for s in steps]
        send(
            "steps",
            rr.TextLog.columns(text=texts, level=levels),
            times=[_time_column(rr, job.timeline, starts)],
        )


def _scalars(rr: Any, values: F64) -> Callable[[slice], Any]:
    """The builder of a block of one per-step scalar's rows (for _Sink.rows)."""
    return lambda rows: rr.Scalars.columns(scalars=values[rows])


def _lighter(color: NDArray[np.uint8]) -> NDArray[np.uint8]:
    return (color + 0.5 * (255 - color.astype(np.float64))).astype(np.uint8)


def _peak_stamps(e: Estimate, events: list[Any]) -> NDArray[np.int64]:
    out = []
    for ev in events:
        a, b = np.searchsorted(e.stamp_ns, [ev.start_ns, ev.end_ns + 1])
        slip = e.leg(ev.leg).slip[a:b]
        out.append(e.stamp_ns[a + int(np.argmax(np.hypot(slip[:, 0], slip[:, 1])))] if b > a else ev.start_ns)
    return np.array(out, dtype=np.int64)


def _states(
    rr: Any, rec: Any, job: OutputJob, stamp: NDArray[np.int64], states: NDArray[np.str_], entity: str
) -> None:
    """Only the transitions: a state timeline needs one row per change, not per step."""
    change = np.flatnonzero(np.concatenate([[True], states[1:] != states[:-1]]))
    rec.send_columns(
        entity,
        indexes=[_time_column(rr, job.timeline, stamp[change])],
        columns=rr.StateChange.columns(state=states[change].tolist()),
    )
