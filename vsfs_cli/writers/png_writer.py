"""`<stem>.png`: a static report for CI artifacts and issue threads (matplotlib, Agg, imported lazily).

Panels share the time axis and lead with what decided the events:
- fused detector (with kinematics): the slip score per leg with its event levels, then the contact
  point's speed, then |F_slip| as supporting evidence;
- paper detector: |F_slip| per leg with its threshold (the contact-point speed only if the log has it);
then the friction used against the μ estimates, the lateral CoM and ZMP, the vertical foot forces and
the contact bars. A panel without data is left out. Axes scale to what matters (a high percentile, not
a touchdown spike); what lies above is drawn clipped at the top, with a marker per excursion. Event
labels sit in rows above the data, laid out so that no two overlap.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.model.params import SCORE_OFF, SCORE_ON, DetectParams
from vsfs_cli.model.signals import LEFT, LEGS, RIGHT, Analysis, Estimate, SlipEvent
from vsfs_cli.writers.base import OutputJob, atomic_target

LEG_COLORS = {"left": "#1f77b4", "right": "#ff7f0e"}
COM_COLOR, ZMP_COLOR, THRESHOLD_COLOR = "#222222", "#2ca02c", "#d62728"
MAX_POINTS = 40_000  # per line; more than the pixels, keeps huge logs quick
LABEL_SIZE = 7.5  # pt, event labels
LABEL_ROWS = 6  # at most; events whose label fits in none are counted in the panel's title
LABEL_GAP_PT = 4.0  # between two labels of a row
CLIPPED_GID = "clipped"  # the markers of values above an axis (tests find them by it)
LABEL_GID = "event-label"


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """[start, stop) row ranges where mask is true."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _shade(ax: Any, t: NDArray[np.float64], mask: NDArray[np.bool_], y0: float, y1: float, **kw: Any) -> None:
    """Shade the spans where mask holds, as one artist (thousands of axvspans are slow)."""
    tt, m = _decimate(t, mask.astype(np.float64))
    ax.fill_between(tt, y0, y1, where=m > 0.5, transform=ax.get_xaxis_transform(), lw=0, step="post", **kw)


def _decimate(t: NDArray[np.float64], *ys: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Min/max per bucket, so spikes (slips) survive decimation."""
    n = len(t)
    if n <= MAX_POINTS:
        return (t, *ys)
    b = n // (MAX_POINTS // 2)
    m = (n // b) * b
    tt = np.repeat(t[:m:b], 2)
    out = []
    for y in ys:
        blocks = y[:m].reshape(-1, b)
        out.append(np.column_stack([blocks.min(axis=1), blocks.max(axis=1)]).ravel())
    return (tt, *out)


@dataclass(frozen=True)
class _Report:
    """What every panel reads: the job, its estimate and the time axis (s from the first row)."""

    job: OutputJob
    t: NDArray[np.float64]

    @property
    def analysis(self) -> Analysis:
        return self.job.analysis

    @property
    def e(self) -> Estimate:
        return self.job.analysis.estimate

    @property
    def detect(self) -> DetectParams:
        return self.job.detect or DetectParams()

    def span(self, ev: SlipEvent) -> tuple[float, float]:
        t0 = int(self.e.stamp_ns[0])
        a, b = (ev.start_ns - t0) / 1e9, (ev.end_ns - t0) / 1e9
        return a, max(b, a + 1e-3)

    def speed(self, leg: str) -> NDArray[np.float64] | None:
        """The contact point's horizontal speed while in contact (NaN elsewhere), or None if unknown."""
        vel = self.e.vel_left if leg == "left" else self.e.vel_right
        if vel is None or not np.isfinite(vel).any():
            return None
        in_contact = self.e.contact[:, LEGS.index(leg)]
        out: NDArray[np.float64] = np.where(in_contact, np.hypot(vel[:, 0], vel[:, 1]), np.nan)
        return out

    def slip_magnitude(self, leg: str) -> NDArray[np.float64]:
        slip = self.e.leg(leg).slip
        out: NDArray[np.float64] = np.hypot(slip[:, 0], slip[:, 1])
        return out


def fused_view(analysis: Analysis) -> bool:
    """True when the events came from the slip score with kinematic evidence (else from |F_slip|)."""
    return analysis.from_score and analysis.estimate.score is not None


SUFFIX = ".png"
OUTPUTS = (SUFFIX,)


def write(job: OutputJob) -> list[Path]:
    """`<stem>.png` in the output directory, written atomically."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    path = job.path(SUFFIX)
    fig = figure(job, plt)
    with atomic_target(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return [path]


Panel = Callable[[Any, _Report], "Labels | None"]


@dataclass(frozen=True)
class Labels:
    """Event labels a panel wants above its data: (x in s, text, colour) each, and the data's top."""

    items: list[tuple[float, str, str]]
    data_top: float


def panels(report: _Report) -> list[tuple[Panel, float]]:
    """The panels this analysis has data for, with their height ratios, top to bottom."""
    fused = fused_view(report.analysis)
    has_speed = any(report.speed(leg) is not None for leg in LEGS)
    chosen: list[tuple[Panel, float]] = []
    if fused:
        chosen += [(_score_panel, 1.1), (_speed_panel, 1.0), (_slip_force_panel, 1.0)]
    else:
        chosen.append((_slip_force_panel, 1.3))
        if has_speed:
            chosen.append((_speed_panel, 1.0))
    if report.e.traction is not None and np.isfinite(report.e.traction).any():
        chosen.append((_friction_panel, 0.9))
    chosen.append((_lateral_panel, 0.9))
    sig = report.job.signals
    if sig is not None and len(sig) == len(report.t):
        chosen.append((_vertical_panel, 0.9))
    chosen.append((_contact_panel, 0.3))
    return chosen


def figure(job: OutputJob, plt: Any) -> Any:
    e = job.analysis.estimate
    t = (e.stamp_ns - e.stamp_ns[0]) / 1e9 if len(e.stamp_ns) else np.zeros(0)
    report = _Report(job, t)
    chosen = panels(report)
    ratios = [r for _, r in chosen]
    fig, axes = plt.subplots(
        len(chosen), 1, figsize=(13, 1.0 + 2.3 * sum(ratios)), sharex=True,
        gridspec_kw={"height_ratios": ratios}, layout="constrained", squeeze=False,
    )  # fmt: skip
    axes = axes[:, 0]
    fig.suptitle(_title(report), fontsize=12, x=0.01, ha="left")
    wanted = []
    for ax, (draw, _) in zip(axes, chosen, strict=True):
        wanted.append((ax, draw(ax, report)))
        ax.grid(True, alpha=0.3)
        ax.margins(x=0)
    if len(t) > 1:
        axes[0].set_xlim(t[0], t[-1])
    axes[-1].set_xlabel(f"time since start (s) — {job.timeline}")
    if any(labels and labels.items for _, labels in wanted):
        fig.draw_without_rendering()  # the layout fixes each axes' width, which the label rows need
        for ax, labels in wanted:
            if labels is not None:
                _place_labels(fig, ax, labels)
    return fig


def _title(report: _Report) -> str:
    analysis = report.analysis
    counts = {leg: sum(ev.leg == leg for ev in analysis.events) for leg in LEGS}
    head = (
        f"{report.job.stem or 'vsfs'} — detector {analysis.detector} ({', '.join(analysis.evidence)}): "
        f"{len(analysis.events)} slip events (left {counts['left']}, right {counts['right']})"
    )
    duration = f"; {report.t[-1] if len(report.t) else 0:.1f} s"
    if fused_view(analysis):
        far = max((ev.distance_m for ev in analysis.events if np.isfinite(ev.distance_m)), default=None)
        fast = max(
            (ev.peak_speed_mps for ev in analysis.events if np.isfinite(ev.peak_speed_mps)), default=None
        )
        found = (f", longest {far * 1e3:.0f} mm" if far is not None else "") + (
            f", fastest {fast:.2f} m/s" if fast is not None else ""
        )
        return f"{head}{found}; events from the slip score{duration}"
    peak = max((ev.peak_n for ev in analysis.events), default=0.0)
    found = f", peak {peak:.1f} N" if analysis.events else ""
    return f"{head}{found}; threshold {report.job.threshold():g} N{duration}"


def _legend(ax: Any) -> None:
    """Beside the axes, never over the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), borderaxespad=0, fontsize=8, frameon=False)


def _shade_events(ax: Any, report: _Report, alpha: float = 0.2) -> None:
    for ev in report.analysis.events:
        a, b = report.span(ev)
        ax.axvspan(a, b, color=LEG_COLORS[ev.leg], alpha=alpha, lw=0)


def _robust_top(values: list[NDArray[np.float64]], keep: list[float], quantile: float = 99.9) -> float:
    """An axis top that holds the bulk of the data (its `quantile` percentile) and every value of
    `keep` (threshold lines, μ estimates), with a margin; spikes above are drawn clipped."""
    finite = [v[np.isfinite(v)] for v in values]
    data = np.concatenate(finite) if finite else np.zeros(0)
    bulk = float(np.percentile(data, quantile)) if data.size else 0.0
    top = 1.15 * max([bulk, *(k for k in keep if np.isfinite(k))])
    return top if top > 0 else 1.0


def _clipped_line(ax: Any, t: NDArray[np.float64], y: NDArray[np.float64], top: float, **kw: Any) -> int:
    """Plot y, clipped at `top`; one ▲ marker at the top edge per run above it. Returns the runs."""
    tt, yd = _decimate(t, y)
    ax.plot(tt, np.minimum(yd, top), **kw)
    above = np.nan_to_num(y, nan=-np.inf) > top
    peaks = [a + int(np.argmax(y[a:b])) for a, b in _runs(above)]
    if peaks:
        ax.plot(t[peaks], np.full(len(peaks), top), ls="none", marker="^", ms=6, color=kw.get("color"),
                markeredgecolor="black", markeredgewidth=0.6, clip_on=False, gid=CLIPPED_GID)  # fmt: skip
    return len(peaks)


def _peak(values: NDArray[np.float64]) -> float:
    """The largest finite value (0 if there is none)."""
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else 0.0


def _clip_note(top: float, runs: int, peak: float, unit: str, fmt: str = ".0f") -> str:
    """The title's note on what `_clipped_line` cut off."""
    if not runs:
        return ""
    u = f" {unit}" if unit else ""
    excursions = f"{runs} excursion{'s' if runs > 1 else ''}"
    return f" — clipped at {top:{fmt}}{u} (▲: {excursions} above, up to {peak:{fmt}}{u})"


def _score_panel(ax: Any, report: _Report) -> Labels:
    """The fused detector's decision: the slip score per leg against the levels that make an event."""
    e = report.e
    assert e.score is not None
    _shade_events(ax, report)
    for j, leg in enumerate(LEGS):
        tt, s = _decimate(report.t, e.score[:, j])
        ax.plot(tt, s, color=LEG_COLORS[leg], lw=0.9, label=f"score {leg}")
    event = f"event: ≥ {SCORE_ON:g}, long and far enough"
    ax.axhline(SCORE_ON, color=THRESHOLD_COLOR, ls="--", lw=1.2, label=event)
    ax.axhline(SCORE_OFF, color=THRESHOLD_COLOR, ls=":", lw=1.0, label=f"extends down to {SCORE_OFF:.2f}")
    ax.set_ylim(0, 1.0)
    ax.set_yticks([0, SCORE_ON, 1])
    ax.set_ylabel("slip score")
    ax.set_title("slip score per leg (kinematics, friction, VSFS) — what decides; shading: slip events",
                 loc="left", fontsize=10)  # fmt: skip
    _legend(ax)
    items = []
    for ev in report.analysis.events:
        parts = [ev.leg[0].upper()]
        if np.isfinite(ev.distance_m):
            parts.append(f"{ev.distance_m * 1e3:.0f} mm")
        if np.isfinite(ev.peak_speed_mps):
            parts.append(f"{ev.peak_speed_mps:.2f} m/s")
        items.append((report.span(ev)[0], " ".join(parts), LEG_COLORS[ev.leg]))
    return Labels(items, 1.0)


def _speed_panel(ax: Any, report: _Report) -> None:
    """The contact point's world speed per leg, in contact: the kinematic evidence."""
    speeds = {leg: s for leg in LEGS if (s := report.speed(leg)) is not None}
    d = report.detect
    keep = [d.slip_speed, *(ev.peak_speed_mps for ev in report.analysis.events)]
    top = _robust_top(list(speeds.values()), keep)
    _shade_events(ax, report)
    clipped, peak = 0, 0.0
    for leg, s in speeds.items():
        clipped += _clipped_line(
            ax, report.t, s, top, color=LEG_COLORS[leg], lw=0.9, label=f"{leg} (in contact)"
        )
        peak = max(peak, _peak(s))
    if fused_view(report.analysis):
        ax.axhline(d.slip_speed, color=THRESHOLD_COLOR, ls="--", lw=1.0,
                   label=f"score ½ from speed alone: {d.slip_speed:g} m/s")  # fmt: skip
    ax.set_ylim(0, top)
    ax.set_ylabel("speed (m/s)")
    ax.set_title("contact-point speed: its world velocity from kinematics + IMU"
                 + _clip_note(top, clipped, peak, "m/s", ".2f"), loc="left", fontsize=10)  # fmt: skip
    _legend(ax)


def _slip_force_panel(ax: Any, report: _Report) -> Labels | None:
    """|F_slip| per leg: the paper's decision (with its threshold), or the fused detector's support."""
    fused = fused_view(report.analysis)
    thr = report.job.threshold()
    mags = {leg: report.slip_magnitude(leg) for leg in LEGS}
    in_contact = [np.where(report.e.contact[:, j], mags[leg], np.nan) for j, leg in enumerate(LEGS)]
    keep = [] if fused else [1.6 * thr / 1.15, *(ev.peak_n for ev in report.analysis.events)]
    top = _robust_top(in_contact, keep)
    _shade_events(ax, report, alpha=0.15 if fused else 0.25)
    clipped, peak = 0, 0.0
    for leg, mag in mags.items():
        clipped += _clipped_line(
            ax, report.t, mag, top, color=LEG_COLORS[leg], lw=0.9, label=f"|F_slip| {leg}"
        )
        peak = max(peak, _peak(mag))
    note = _clip_note(top, clipped, peak, "N")
    ax.set_ylabel("slip force (N)")
    ax.set_ylim(0, top)
    if fused:
        ax.set_title("|F_slip|, the paper's residual — supporting evidence only (blind to a slide in "
                     "single support)" + note, loc="left", fontsize=10)  # fmt: skip
        _legend(ax)
        return None
    ax.axhline(thr, color=THRESHOLD_COLOR, ls="--", lw=1.2, label=f"threshold {thr:g} N")
    ax.set_title("slip force per leg — shading: detected slip events" + note, loc="left", fontsize=10)
    _legend(ax)
    items = [(report.span(ev)[0], f"{ev.leg[0].upper()} {ev.peak_n:.1f} N", LEG_COLORS[ev.leg])
             for ev in report.analysis.events]  # fmt: skip
    return Labels(items, top)


def _friction_panel(ax: Any, report: _Report) -> None:
    """Friction used, |F_t|/F_n in contact, against the μ estimates of each foot, scaled to both."""
    e = report.e
    assert e.traction is not None
    keep = []
    for leg in LEGS:
        f = report.analysis.friction.get(leg)
        if f is not None:
            keep += [f.mu_kinetic + np.nan_to_num(f.mu_kinetic_sd), f.mu_static_min]
    sliding = e.traction[e.slipping & np.isfinite(e.traction)]
    if sliding.size:  # the traction while sliding is the evidence of μ kinetic: keep it in view
        keep.append(float(np.percentile(sliding, 95)))
    top = _robust_top([e.traction[:, 0], e.traction[:, 1]], keep, quantile=99.0)
    clipped, peak = 0, _peak(e.traction)
    for j, leg in enumerate(LEGS):
        clipped += _clipped_line(ax, report.t, e.traction[:, j], top, color=LEG_COLORS[leg], lw=0.8,
                                 label=f"|F_t|/F_n {leg}")  # fmt: skip
        f = report.analysis.friction.get(leg)
        if f is not None and np.isfinite(f.mu_kinetic):
            ax.axhline(f.mu_kinetic, color=LEG_COLORS[leg], ls="--", lw=1.2,
                       label=f"μ kinetic {leg} {f.mu_kinetic:.3f} ± {f.mu_kinetic_sd:.3f}")  # fmt: skip
        if f is not None and np.isfinite(f.mu_static_min):
            ax.axhline(f.mu_static_min, color=LEG_COLORS[leg], ls=":", lw=1.2,
                       label=f"μ static {leg} ≥ {f.mu_static_min:.2f}")  # fmt: skip
    ax.set_ylim(0, top)
    ax.set_ylabel("|F_t| / F_n")
    ax.set_title("friction used against the μ estimates" + _clip_note(top, clipped, peak, "", ".2f"),
                 loc="left", fontsize=10)  # fmt: skip
    _legend(ax)


def _lateral_panel(ax: Any, report: _Report) -> None:
    """Lateral CoM and ZMP, single supports shaded by foot."""
    e = report.e
    for code, leg in ((LEFT, "left"), (RIGHT, "right")):
        _shade(ax, report.t, e.phase == code, 0.0, 1.0, color=LEG_COLORS[leg], alpha=0.08)
    tt, zy, cy = _decimate(report.t, e.zmp[:, 1], e.com[:, 1])
    ax.plot(tt, zy, color=ZMP_COLOR, lw=0.9, label="ZMP y (measured)")
    ax.plot(tt, cy, color=COM_COLOR, lw=1.6, label="CoM y (ĉ)")
    ax.set_ylabel("lateral (m)")
    ax.set_title("CoM and ZMP, lateral — shading: single support (blue left, orange right)",
                 loc="left", fontsize=10)  # fmt: skip
    _legend(ax)


def _vertical_panel(ax: Any, report: _Report) -> None:
    sig = report.job.signals
    assert sig is not None
    fz = {leg: sig.force(leg)[:, 2] for leg in LEGS}
    top = _robust_top(list(fz.values()), [])
    clipped, peak = 0, max(_peak(v) for v in fz.values())
    for leg, v in fz.items():
        clipped += _clipped_line(ax, report.t, v, top, color=LEG_COLORS[leg], lw=1.0, label=f"F_z {leg}")
    bottom = min(0.0, *(float(np.nanmin(v)) for v in fz.values() if np.isfinite(v).any()))
    ax.set_ylim(bottom - 0.03 * (top - bottom), top)
    ax.set_ylabel("F_z (N)")
    ax.set_title("vertical foot forces" + _clip_note(top, clipped, peak, "N"), loc="left", fontsize=10)
    _legend(ax)


def _contact_panel(ax: Any, report: _Report) -> None:
    """One bar per foot where it is in contact; the feet are named by the y ticks, outside the bars."""
    for j, leg in enumerate(LEGS):
        y = 1 - j
        tt, mask = _decimate(report.t, report.e.contact[:, j].astype(np.float64))
        ax.fill_between(tt, y - 0.35, y + 0.35, where=mask > 0.5, color=LEG_COLORS[leg], lw=0, step="post")
    ax.set_ylim(-0.6, 1.6)
    ax.set_yticks([1, 0], ["left", "right"])
    ax.set_ylabel("contact")
    ax.grid(False)


def _place_labels(fig: Any, ax: Any, labels: Labels) -> None:
    """Event labels in rows above the data: each at its event's start (moved left if it would leave
    the axes), in the first row where it keeps LABEL_GAP_PT from the label before it; the y range
    grows so the rows sit above `labels.data_top`. Labels that fit in no row are counted in the title."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import text_to_path

    if not labels.items:
        return
    prop = FontProperties(size=LABEL_SIZE)
    pos = ax.get_position()
    width_pt, height_pt = pos.width * fig.get_figwidth() * 72, pos.height * fig.get_figheight() * 72
    x0, x1 = ax.get_xlim()
    per_pt = (x1 - x0) / width_pt
    row_ends: list[float] = []
    placed: list[tuple[float, int, str, str]] = []
    dropped = 0
    for x, text, color in sorted(labels.items):
        w = (text_to_path.get_text_width_height_descent(text, prop, ismath=False)[0] + 2) * per_pt
        x = min(max(x, x0), x1 - w)
        row = next((r for r, end in enumerate(row_ends) if x >= end + LABEL_GAP_PT * per_pt), None)
        if row is None and len(row_ends) < LABEL_ROWS:
            row_ends.append(-np.inf)
            row = len(row_ends) - 1
        if row is None:
            dropped += 1
            continue
        row_ends[row] = x + w
        placed.append((x, row, text, color))
    row_h = (LABEL_SIZE * 1.45) / height_pt  # axes fraction per row
    strip = len(row_ends) * row_h + 0.02
    bottom = ax.get_ylim()[0]
    ax.set_ylim(bottom, bottom + (labels.data_top - bottom) / (1 - strip))
    ax.axhline(labels.data_top, color="#999999", lw=0.6)  # the strip's floor: data lie below it
    for x, row, text, color in placed:
        y = 1 - 0.01 - (row + 0.5) * row_h
        ax.text(x, y, text, transform=ax.get_xaxis_transform(), fontsize=LABEL_SIZE, color=color, ha="left",
                va="center", gid=LABEL_GID, clip_on=True)  # fmt: skip
    if dropped:
        more = f"; {dropped} more event{'s' if dropped > 1 else ''} in the events table"
        ax.set_title(ax.get_title(loc="left") + more, loc="left", fontsize=10)
