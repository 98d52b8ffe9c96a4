"""The fused contact-point velocities run on a second thread beside the paper's filter (core/pipeline.py
`_estimate`), and fuse's feet's evidence, events and steps one beside the other, on a grid up to
BESIDE_ROWS: the analysis must be the one the stages give run one after the other, in either case,
with a slide the fused detector finds on the leg that slid."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

import numpy as np
import pytest
from kin_gait import MASS, Slide, kin_log, kin_signals

import vsfs_cli.core.pipeline as pipeline
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams


class _InPlace:
    """An executor that runs what it is given at once, on the caller's thread."""

    def __init__(self, max_workers: int) -> None:
        self.calls = 0

    def __enter__(self) -> _InPlace:
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future[Any]:
        self.calls += 1
        done: Future[Any] = Future()
        done.set_result(fn(*args))
        return done


def _assert_same_analysis(got: Any, want: Any) -> None:
    """Every field of two Analyses the same, the estimate's arrays bit for bit (NaN where NaN)."""
    for field in dataclasses.fields(want.estimate):
        np.testing.assert_array_equal(getattr(got.estimate, field.name), getattr(want.estimate, field.name))
    for name in ("events", "bias", "c_ymax", "warnings", "detector", "evidence", "steps", "friction",
                 "odometry_noise", "noise_floors"):  # fmt: skip
        g, w = getattr(got, name), getattr(want, name)
        if isinstance(w, np.ndarray):
            np.testing.assert_array_equal(g, w)
        else:
            assert g == w, name


@pytest.mark.parametrize("split", [False, True], ids=["one segment", "two segments, a TF hole"])
@pytest.mark.parametrize("long_grid", [False, True], ids=["in-place executor", "past BESIDE_ROWS"])
def test_the_threaded_velocities_give_the_serial_analysis(
    monkeypatch: pytest.MonkeyPatch, long_grid: bool, split: bool
) -> None:
    log = kin_log(duration=4.0, slides=(Slide(0, 2.2, 2.5, (0.15, 0.0)),))
    robot, filt, detect = RobotParams(MASS, 0.9), FilterParams(), DetectParams(detector="fused")

    def signals() -> Any:
        sig = kin_signals(log)
        if not split:
            return sig
        n = len(sig)
        left = sig.left_in_imu.copy()
        left[3000:3004] = np.nan  # a hole in the TF: rows without a contact point, nor leg odometry
        return dataclasses.replace(sig, segments=((0, n // 2 - 50), (n // 2 + 50, n)), left_in_imu=left)

    threaded = analyze_signals(signals(), robot, filt, detect)
    pools: list[_InPlace] = []

    def in_place(max_workers: int) -> _InPlace:
        pools.append(_InPlace(max_workers))
        return pools[-1]

    monkeypatch.setattr(pipeline, "ThreadPoolExecutor", in_place)
    if long_grid:  # a grid longer than BESIDE_ROWS: the velocities after the filter, on this thread
        monkeypatch.setattr(pipeline, "BESIDE_ROWS", len(log.t) - 1)
    serial = analyze_signals(signals(), robot, filt, detect)
    # beside: the relative velocities, the smoother after them, and in fuse the held feet's motion, the
    # right foot's evidence, and its events and steps
    assert [p.calls for p in pools] == [0 if long_grid else 6]
    assert {e.leg for e in threaded.events} == {"left"}
    if split:
        assert np.isnan(threaded.estimate.vel_left[3000:3004]).all()
    _assert_same_analysis(threaded, serial)
