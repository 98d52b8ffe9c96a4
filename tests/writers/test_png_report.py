"""Issue 21, item 14: the PNG report shows what decided the events, on axes scaled to what matters.

Asserted on the figure's axes and artists, not on pixels: which panels exist and in what order, their
y limits, the clipping markers, the bounding boxes of the labels."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg", force=True)
import matplotlib.pyplot as plt
import numpy as np
import pytest

from vsfs_cli.model.params import DetectParams
from vsfs_cli.model.signals import Analysis, Friction, Signals, SlipEvent
from vsfs_cli.writers import png_writer
from vsfs_cli.writers.base import OutputJob

SPIKE_N = 700.0  # a touchdown spike of |F_slip|, as physics logs have
THRESHOLD = 15.0


def _fused(gait: tuple[Analysis, Signals], events: int = 2) -> tuple[Analysis, Signals]:
    """make_gait as the fused detector reports it: contact-point speeds, scores, traction of 0-0.15,
    μ estimates, `events` events close together, and one |F_slip| spike outside them."""
    analysis, sig = gait
    e = analysis.estimate
    n = len(e.stamp_ns)
    rng = np.random.default_rng(3)
    vel = [rng.normal(0, 0.003, (n, 2)), rng.normal(0, 0.003, (n, 2))]
    score = np.where(e.contact, 0.02, 0.0)
    slipping = np.zeros((n, 2), dtype=bool)
    evs = []
    in_left = np.flatnonzero(e.contact[:, 0] & ~e.contact[:, 1])
    for k in range(events):
        a = int(in_left[400 + 25 * k])
        b = a + 20
        vel[0][a:b, 0] = 0.2
        score[a:b, 0] = 0.9
        slipping[a:b, 0] = True
        evs.append(SlipEvent("left", int(e.stamp_ns[a]), int(e.stamp_ns[b - 1]), 30.0 + k, 0.004 + 0.001 * k,
                             0.2, 5.0, "left"))  # fmt: skip
    slip_left = e.slip_left.copy()
    spike = int(np.flatnonzero(e.contact[:, 0])[-50])
    slip_left[spike] = [SPIKE_N, 0.0]
    traction = np.where(e.contact, rng.uniform(0.0, 0.15, (n, 2)), np.nan)
    estimate = dataclasses.replace(e, vel_left=vel[0], vel_right=vel[1], score=score, traction=traction,
                                   slipping=slipping, slip_left=slip_left)  # fmt: skip
    friction = {"left": Friction(0.1, 0.01, 40, 0.12, 0.01), "right": Friction(np.nan, np.nan, 0, 0.14, 0.01)}
    fused = dataclasses.replace(analysis, estimate=estimate, events=tuple(evs), detector="fused",
                                evidence=("kinematic", "friction", "vsfs"), friction=friction)  # fmt: skip
    return fused, sig


def _figure(analysis: Analysis, sig: Signals | None) -> Any:
    job = OutputJob(
        analysis, Path("unused"), "walk", signals=sig, detect=DetectParams(slip_threshold=THRESHOLD)
    )
    fig = png_writer.figure(job, plt)
    fig.draw_without_rendering()
    return fig


def _axes(fig: Any, title_start: str) -> Any:
    [ax] = [ax for ax in fig.axes if ax.get_title(loc="left").startswith(title_start)]
    return ax


def _hlines(ax: Any) -> list[float]:
    """The y of every horizontal line drawn across the axes (axhline)."""
    out = []
    for line in ax.get_lines():
        y = np.asarray(line.get_ydata(), dtype=float)
        x = np.asarray(line.get_xdata(), dtype=float)
        if len(y) == 2 and y[0] == y[1] and list(x) == [0.0, 1.0]:
            out.append(float(y[0]))
    return out


@pytest.fixture(scope="module")
def fused(gait: tuple[Analysis, Signals]) -> tuple[Analysis, Signals]:
    return _fused(gait)


@pytest.fixture(scope="module")
def fused_fig(fused: tuple[Analysis, Signals]) -> Any:
    fig = _figure(*fused)
    yield fig
    plt.close(fig)


def test_fused_report_leads_with_the_score_and_the_contact_point_speed(fused_fig: Any) -> None:
    titles = [ax.get_title(loc="left") for ax in fused_fig.axes]
    assert titles[0].startswith("slip score")
    assert titles[1].startswith("contact-point speed")
    assert titles[2].startswith("|F_slip|")
    assert "supporting evidence" in titles[2]
    from vsfs_cli.model.params import SCORE_ON

    score = fused_fig.axes[0]
    assert SCORE_ON in _hlines(score)
    assert score.get_ylim()[0] == 0.0
    assert "events from the slip score" in fused_fig.get_suptitle()


def test_fused_slip_force_is_clipped_with_the_clipping_marked_and_no_threshold(fused_fig: Any) -> None:
    ax = _axes(fused_fig, "|F_slip|")
    top = ax.get_ylim()[1]
    assert top < SPIKE_N / 4  # the spike does not set the scale
    markers = [line for line in ax.get_lines() if line.get_gid() == png_writer.CLIPPED_GID]
    assert len(markers) == 1
    assert np.all(np.asarray(markers[0].get_ydata()) == top)
    assert "clipped" in ax.get_title(loc="left")
    assert f"{SPIKE_N:.0f} N" in ax.get_title(loc="left")
    assert THRESHOLD not in _hlines(ax)  # the paper's threshold does not decide the fused events


def test_friction_axis_scales_to_the_data_with_the_mu_estimates(fused_fig: Any) -> None:
    ax = _axes(fused_fig, "friction used")
    bottom, top = ax.get_ylim()
    assert bottom == 0.0
    assert 0.15 <= top < 0.3  # traction of 0-0.15, μ up to 0.14: not squashed into 0-1
    lines = _hlines(ax)
    assert {0.1, 0.12, 0.14} <= set(lines)


def test_contact_bars_are_named_outside_them(fused_fig: Any) -> None:
    ax = fused_fig.axes[-1]
    assert ax.get_ylabel() == "contact"
    assert [t.get_text() for t in ax.get_yticklabels()] == ["left", "right"]
    assert len(ax.texts) == 0  # nothing drawn over the bars
    box = ax.get_window_extent()
    for label in ax.get_yticklabels():
        assert label.get_window_extent().x1 <= box.x0


def _overlap(a: Any, b: Any) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.parametrize("events", [2, 12, 40])
def test_event_labels_never_overlap_and_stay_in_their_axes(
    events: int, gait: tuple[Analysis, Signals]
) -> None:
    fig = _figure(*_fused(gait, events))
    try:
        ax = fig.axes[0]
        labels = [t for t in ax.texts if t.get_gid() == png_writer.LABEL_GID]
        boxes = [t.get_window_extent() for t in labels]
        assert labels
        for a, b in itertools.combinations(boxes, 2):
            assert not _overlap(a, b)
        frame = ax.get_window_extent()
        for box in boxes:
            assert frame.x0 <= box.x0
            assert box.x1 <= frame.x1 + 0.5
            assert frame.y0 <= box.y0
            assert box.y1 <= frame.y1 + 0.5
        # the labels sit above the data (score <= 1) and name what fused found
        assert all(t.get_position()[1] > 0 for t in labels)
        assert ax.get_ylim()[1] > 1.0
        assert "mm" in labels[0].get_text()
        assert "m/s" in labels[0].get_text()
        shown = len(labels)
        title = ax.get_title(loc="left")
        more = int(title.split("; ")[-1].split()[0]) if "more event" in title else 0
        assert shown + more == events
    finally:
        plt.close(fig)


def test_paper_report_has_no_empty_panels(gait_analysis: Analysis, gait_signals: Signals) -> None:
    fig = _figure(gait_analysis, gait_signals)  # the paper detector: no kinematics, no traction
    try:
        titles = [ax.get_title(loc="left") for ax in fig.axes]
        assert titles[0].startswith("slip force per leg")
        assert not any("speed" in t for t in titles)
        assert not any("friction" in t for t in titles)
        for ax in fig.axes:
            assert ax.get_lines() or ax.collections, ax.get_title(loc="left")
        assert THRESHOLD in _hlines(fig.axes[0])  # the paper's events come from the threshold
    finally:
        plt.close(fig)


def test_paper_labels_give_the_peak_force(gait_analysis: Analysis, gait_signals: Signals) -> None:
    fig = _figure(gait_analysis, gait_signals)
    try:
        texts = sorted(t.get_text() for t in fig.axes[0].texts if t.get_gid() == png_writer.LABEL_GID)
        assert texts == sorted(f"{ev.leg[0].upper()} {ev.peak_n:.1f} N" for ev in gait_analysis.events)
    finally:
        plt.close(fig)


@pytest.mark.parametrize("rows", [0, 1, 5])
def test_a_log_of_a_few_rows_draws_without_warnings(rows: int, build_analysis, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        [path] = png_writer.write(OutputJob(build_analysis(rows), tmp_path, "short"))
    assert path.stat().st_size > 0
