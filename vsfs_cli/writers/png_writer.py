"""`<stem>.png`: a static report for CI artifacts and issue threads (matplotlib, Agg, imported lazily).

Three panels sharing the time axis: lateral CoM and ZMP with single supports shaded; |slip force| per
leg with the threshold and the events shaded; vertical foot forces with contact shaded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vsfs_cli.model.signals import LEFT, RIGHT, Analysis
from vsfs_cli.writers.base import OutputJob, atomic_target

LEG_COLORS = {"left": "#1f77b4", "right": "#ff7f0e"}
COM_COLOR, ZMP_COLOR, THRESHOLD_COLOR = "#222222", "#2ca02c", "#d62728"
MAX_POINTS = 40_000  # per line; more than the pixels, keeps huge logs quick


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


def figure(job: OutputJob, plt: Any) -> Any:
    analysis = job.analysis
    e = analysis.estimate
    t = (e.stamp_ns - e.stamp_ns[0]) / 1e9 if len(e.stamp_ns) else np.zeros(0)
    thr = job.threshold()
    fig, (ax1, ax2, ax_speed, ax_mu, ax3) = plt.subplots(
        5, 1, figsize=(13, 13), sharex=True, gridspec_kw={"height_ratios": [1, 1.3, 1.1, 1, 1]},
        layout="constrained",
    )  # fmt: skip
    title = job.stem or "vsfs"
    peak = max((ev.peak_n for ev in analysis.events), default=0.0)
    counts = {leg: sum(ev.leg == leg for ev in analysis.events) for leg in ("left", "right")}
    fig.suptitle(
        f"{title} — detector {analysis.detector} ({', '.join(analysis.evidence)}): "
        f"{len(analysis.events)} slip events (left {counts['left']}, right {counts['right']})"
        + (f", peak {peak:.1f} N" if analysis.events else "")
        + f"; threshold {thr:g} N; {t[-1] if len(t) else 0:.1f} s",
        fontsize=12,
        x=0.01,
        ha="left",
    )

    # 1: lateral CoM and ZMP, single supports shaded by foot
    for code, leg in ((LEFT, "left"), (RIGHT, "right")):
        _shade(ax1, t, e.phase == code, 0.0, 1.0, color=LEG_COLORS[leg], alpha=0.08)
    tt, zy, cy = _decimate(t, e.zmp[:, 1], e.com[:, 1])
    ax1.plot(tt, zy, color=ZMP_COLOR, lw=0.9, label="ZMP y (measured)")
    ax1.plot(tt, cy, color=COM_COLOR, lw=1.6, label="CoM y (ĉ)")
    ax1.set_ylabel("lateral position (m)")
    ax1.set_title(
        "CoM and ZMP, lateral — shading: single support (blue left, orange right)", loc="left", fontsize=10
    )
    ax1.legend(loc="upper right", fontsize=8, ncols=2)

    # 2: |slip force| per leg, threshold, events shaded
    for ev in analysis.events:
        a, b = (ev.start_ns - e.stamp_ns[0]) / 1e9, (ev.end_ns - e.stamp_ns[0]) / 1e9
        ax2.axvspan(a, max(b, a + 1e-3), color=LEG_COLORS[ev.leg], alpha=0.25, lw=0)
        ax2.annotate(
            f"{ev.leg} {ev.peak_n:.1f} N",
            (max(b, a + 1e-3), ev.peak_n),
            xytext=(3, -3),
            textcoords="offset points",
            fontsize=8,
            color=LEG_COLORS[ev.leg],
            va="top",
        )
    for leg in ("left", "right"):
        slip = e.leg(leg).slip
        tt, mag = _decimate(t, np.hypot(slip[:, 0], slip[:, 1]))
        ax2.plot(tt, mag, color=LEG_COLORS[leg], lw=0.9, label=f"|F_slip| {leg}")
    ax2.axhline(thr, color=THRESHOLD_COLOR, ls="--", lw=1.2, label=f"threshold {thr:g} N")
    ax2.set_ylim(bottom=0, top=max(1.6 * thr, 1.15 * peak, ax2.get_ylim()[1]))
    ax2.set_ylabel("slip force (N)")
    ax2.set_title("slip force per leg — shading: detected slip events", loc="left", fontsize=10)
    ax2.legend(loc="upper right", fontsize=8, ncols=3)

    _speed_panel(ax_speed, analysis, t)
    _friction_panel(ax_mu, analysis, t)

    # 3: vertical forces with contact
    sig = job.signals
    have_fz = sig is not None and len(sig) == len(t)
    for i, leg in enumerate(("left", "right")):
        if have_fz:
            assert sig is not None
            fz = sig.force(leg)[:, 2]
            tt, fzd = _decimate(t, fz)
            ax3.plot(tt, fzd, color=LEG_COLORS[leg], lw=1.0, label=f"F_z {leg}")
            top = float(np.nanmax(fz)) if len(fz) else 1.0
        else:
            top = 1.0
        lo, hi = (-0.10, -0.04) if leg == "left" else (-0.17, -0.11)
        ax3.set_ylim(bottom=min(ax3.get_ylim()[0], -0.2 * top))
        tt, mask = _decimate(t, e.contact[:, i].astype(np.float64))
        ax3.fill_between(tt, lo * top, hi * top, where=mask > 0.5, color=LEG_COLORS[leg], lw=0, step="post")
        ax3.text(
            0.003,
            (lo + hi) / 2 * top,
            f"{leg} contact",
            transform=ax3.get_yaxis_transform(),
            fontsize=7,
            va="center",
            color="black",
            bbox={"facecolor": "white", "edgecolor": "none", "pad": 1, "alpha": 0.8},
        )
    ax3.set_ylabel("vertical force (N)" if have_fz else "contact")
    ax3.set_title("vertical foot forces — bars: contact per foot", loc="left", fontsize=10)
    if have_fz:
        ax3.legend(loc="upper right", fontsize=8, ncols=2)
    ax3.set_xlabel(f"time since start (s) — {job.timeline}")
    for ax in (ax1, ax2, ax_speed, ax_mu, ax3):
        ax.grid(True, alpha=0.3)
        ax.margins(x=0)
    return fig


def _speed_panel(ax: Any, analysis: Analysis, t: np.ndarray) -> None:
    """Contact-point speed per leg (the kinematic evidence) beside the slip force panel above it."""
    e = analysis.estimate
    drawn = False
    for leg in ("left", "right"):
        vel = getattr(e, f"vel_{leg}")
        if vel is None or not np.isfinite(vel).any():
            continue
        j = 0 if leg == "left" else 1
        tt, sp = _decimate(t, np.where(e.contact[:, j], np.hypot(vel[:, 0], vel[:, 1]), np.nan))
        ax.plot(tt, sp, color=LEG_COLORS[leg], lw=0.9, label=f"contact-point speed {leg} (in contact)")
        drawn = True
    for ev in analysis.events:
        a, b = (ev.start_ns - e.stamp_ns[0]) / 1e9, (ev.end_ns - e.stamp_ns[0]) / 1e9
        ax.axvspan(a, max(b, a + 1e-3), color=LEG_COLORS[ev.leg], alpha=0.2, lw=0)
    if drawn:
        ax.set_ylim(bottom=0)
        ax.legend(loc="upper right", fontsize=8, ncols=2)
        ax.set_title(
            "slip speed: the contact point's world velocity (kinematics + IMU)", loc="left", fontsize=10
        )
    else:
        ax.text(0.5, 0.5, "no kinematics in this log (/tf base -> foot): slip speed unknown",
                transform=ax.transAxes, ha="center", va="center", fontsize=9)  # fmt: skip
        ax.set_title("slip speed", loc="left", fontsize=10)
    ax.set_ylabel("speed (m/s)")


def _friction_panel(ax: Any, analysis: Analysis, t: np.ndarray) -> None:
    """Friction used, |F_t|/F_n in contact, against the μ estimates of each foot."""
    e = analysis.estimate
    if e.traction is None:
        return
    for j, leg in enumerate(("left", "right")):
        tt, u = _decimate(t, e.traction[:, j])
        ax.plot(tt, u, color=LEG_COLORS[leg], lw=0.8, label=f"|F_t|/F_n {leg}")
        f = analysis.friction.get(leg)
        if f is not None and np.isfinite(f.mu_kinetic):
            ax.axhline(f.mu_kinetic, color=LEG_COLORS[leg], ls="--", lw=1.0,
                       label=f"μ kinetic {leg} {f.mu_kinetic:.3f} ± {f.mu_kinetic_sd:.3f}")  # fmt: skip
        if f is not None and np.isfinite(f.mu_static_min):
            ax.axhline(f.mu_static_min, color=LEG_COLORS[leg], ls=":", lw=1.0,
                       label=f"μ static ≥ {f.mu_static_min:.2f} {leg}")  # fmt: skip
    ax.set_ylim(0, 1.0)
    ax.set_ylabel("|F_t| / F_n")
    ax.set_title("friction used against the μ estimates", loc="left", fontsize=10)
    ax.legend(loc="upper right", fontsize=7, ncols=3)
