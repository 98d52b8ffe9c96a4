"""The fused stage's arrays on an hour's grid are 29-170 MB each, so what it holds matters: the world
acceleration is handed over to `fuse` (no copy, no reference left in the pipeline) and freed once the
contact-point velocities are made; the velocities' rows in no segment are NaN (they are allocated
untouched and written segment by segment); and the results are those of the same signals with one
segment less split."""

from __future__ import annotations

import dataclasses
import weakref

import numpy as np
import pytest
from kin_gait import MASS, Slide, kin_log, kin_signals

from vsfs_cli.core import frames, fused, pipeline
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams

ROBOT = RobotParams(MASS, 0.9)


def test_the_world_acceleration_is_freed_inside_the_fused_stage(monkeypatch: pytest.MonkeyPatch) -> None:
    made: list[weakref.ref[np.ndarray]] = []
    alive_after_velocities: list[bool] = []
    real_world, real_floors = frames.world_acceleration, fused.measure_floors

    def world(*args, **kwargs):  # type: ignore[no-untyped-def]
        acc_w, warnings = real_world(*args, **kwargs)
        made.append(weakref.ref(acc_w))
        return acc_w, warnings

    def floors(*args, **kwargs):  # type: ignore[no-untyped-def]  # fuse's next step after the velocities
        alive_after_velocities.append(made[0]() is not None)
        return real_floors(*args, **kwargs)

    monkeypatch.setattr(pipeline.frames, "world_acceleration", world)
    monkeypatch.setattr(fused, "measure_floors", floors)
    an = analyze_signals(kin_signals(kin_log()), ROBOT, FilterParams(), DetectParams(detector="fused"))
    assert an.detector == "fused"
    assert alive_after_velocities == [False]


def test_row_noise_holds_neither_the_acceleration_nor_the_base_velocity(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """By the last segment's `row_noise` (branch hourmem: the hour's core peak), the world acceleration
    the smoother integrated and the smoother's base velocity (in the contact points' now) are freed."""
    made: dict[str, weakref.ref[np.ndarray]] = {}
    alive: list[tuple[bool, bool]] = []
    real_world, real_motion, real_noise = frames.world_acceleration, fused.estimate_motion, fused.row_noise

    def world(*args, **kwargs):  # type: ignore[no-untyped-def]
        acc_w, warnings = real_world(*args, **kwargs)
        made["acc"] = weakref.ref(acc_w)
        return acc_w, warnings

    def motion(*args, **kwargs):  # type: ignore[no-untyped-def]
        m = real_motion(*args, **kwargs)
        made["base_vel"] = weakref.ref(m.base_vel)
        return m

    def noise(*args, **kwargs):  # type: ignore[no-untyped-def]
        alive.append((made["acc"]() is not None, made["base_vel"]() is not None))
        return real_noise(*args, **kwargs)

    monkeypatch.setattr(pipeline.frames, "world_acceleration", world)
    monkeypatch.setattr(fused, "estimate_motion", motion)
    monkeypatch.setattr(fused, "row_noise", noise)
    # the hour's path: past BESIDE_ROWS the velocities are made serially, row_noise after each smoother
    # (beside the paper's filter, on a shorter grid, it runs on the pipeline's thread meanwhile)
    monkeypatch.setattr(pipeline, "BESIDE_ROWS", 0)
    sig = kin_signals(kin_log())
    n = len(sig)
    two = dataclasses.replace(sig, segments=((0, n // 2 - 50), (n // 2 + 50, n)))
    analyze_signals(two, ROBOT, FilterParams(), DetectParams(detector="fused"))
    assert alive == [(True, False), (False, False)]  # the first segment's still needs the acceleration


def test_rows_in_no_segment_have_no_velocity_and_the_segments_theirs() -> None:
    sig = kin_signals(kin_log(slides=(Slide(0, 3.0, 3.3, (0.2, 0.05)),)))
    n = len(sig)
    cut = dataclasses.replace(sig, segments=((0, n // 2 - 50), (n // 2 + 50, n)))  # 100 rows left out
    an = analyze_signals(cut, ROBOT, FilterParams(), DetectParams(detector="fused"))
    vel = np.stack([an.estimate.vel_left, an.estimate.vel_right], axis=1)
    assert np.isnan(vel[n // 2 - 50 : n // 2 + 50]).all()
    assert np.isfinite(vel[: n // 2 - 50][an.estimate.contact[: n // 2 - 50]]).all()
    assert np.isfinite(vel[n // 2 + 50 :][an.estimate.contact[n // 2 + 50 :]]).all()


@pytest.mark.parametrize(
    ("segments", "n", "want"),
    [
        (((0, 10),), 10, []),
        (((0, 4), (6, 10)), 10, [slice(4, 6)]),
        (((2, 4), (6, 8)), 10, [slice(0, 2), slice(4, 6), slice(8, 10)]),
    ],
)
def test_outside_lists_the_rows_between_and_around_segments(
    segments: tuple[tuple[int, int], ...], n: int, want: list[slice]
) -> None:
    assert fused._outside(segments, n) == want


def test_the_evidence_in_blocks_of_rows_gives_the_same_scores_and_events(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The slip evidence is each row's own: made in blocks of rows (for its temporaries on an hour's
    grid) it gives the bits of one pass, the score and so the events."""
    sig = kin_signals(kin_log(slides=(Slide(0, 3.0, 3.3, (0.2, 0.05)),)))
    whole = analyze_signals(sig, ROBOT, FilterParams(), DetectParams(detector="fused"))
    monkeypatch.setattr(fused, "_ODDS_ROWS", 7)
    blocks = analyze_signals(sig, ROBOT, FilterParams(), DetectParams(detector="fused"))
    assert whole.estimate.score is not None
    assert blocks.estimate.score is not None
    assert np.array_equal(blocks.estimate.score.view(np.uint8), whole.estimate.score.view(np.uint8))
    assert blocks.events == whole.events
    assert len(whole.events) >= 1
