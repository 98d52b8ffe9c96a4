"""End to end against the simulator's ground truth: simulate → write → read → align → estimate.

These are the accuracy claims of the README: every slip component within 3 N RMSE, every injected slip
found on the right leg within 50 ms of its start, and no false events on clean gaits.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vsfs_cli.align.grid import to_grid
from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.model.params import ChannelParams, DetectParams, FilterParams, RobotParams
from vsfs_cli.readers import read_log
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

RMSE_LIMIT_N = 3.0
START_TOLERANCE_S = 0.05

SLIPS = (
    InjectedSlip(leg="left", start_s=3.0, duration_s=0.2, force_n=40.0, direction_deg=0.0),
    InjectedSlip(leg="right", start_s=6.2, duration_s=0.25, force_n=35.0, direction_deg=90.0),
    InjectedSlip(leg="left", start_s=8.3, duration_s=0.15, force_n=50.0, direction_deg=180.0),
)


def analyze_file(path: Path, spec: GaitSpec, split: str = "fz"):
    raw = read_log(path, ChannelParams())
    sig = to_grid(raw, "header")
    robot = RobotParams(mass=spec.mass, com_height=spec.com_height)
    return analyze_signals(sig, robot, FilterParams(), DetectParams(split=split))  # type: ignore[arg-type]


def truth_frames(log: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    truth = pd.read_csv(log.with_name(log.stem + ".truth.csv"))
    events = pd.read_csv(log.with_name(log.stem + ".truth_events.csv"))
    return truth, events


def run(tmp_path: Path, spec: GaitSpec, suffix: str = ".mcap", split: str = "fz"):
    log = tmp_path / f"gait{suffix}"
    write_simulation(simulate(spec), log)
    analysis = analyze_file(log, spec, split)
    truth, events = truth_frames(log)
    return analysis, truth, events


def slip_errors(analysis, truth: pd.DataFrame) -> dict[str, float]:
    """RMSE (N) of each slip component over the rows present in both."""
    est = analysis.estimate
    common, i_est, i_truth = np.intersect1d(est.stamp_ns, truth["stamp_ns"].to_numpy(), return_indices=True)
    assert len(common) > 0.9 * len(truth), "estimate and truth grids should overlap almost fully"
    out = {}
    for leg in ("left", "right"):
        mine = est.leg(leg).slip[i_est]
        for j, axis in enumerate("xy"):
            theirs = truth[f"slip_{leg}_{axis}"].to_numpy()[i_truth]
            out[f"{leg}_{axis}"] = float(np.sqrt(np.mean((mine[:, j] - theirs) ** 2)))
    return out


def assert_events_match(analysis, events: pd.DataFrame) -> None:
    found = list(analysis.events)
    assert len(found) == len(events), f"expected {len(events)} events, found {found}"
    for _, want in events.iterrows():
        same_leg = [e for e in found if e.leg == want["leg"]]
        starts = np.array([e.start_ns for e in same_leg], dtype=np.int64)
        assert len(starts), f"no event on the {want['leg']} leg"
        err_s = np.min(np.abs(starts - int(want["start_stamp_ns"]))) / 1e9
        assert err_s <= START_TOLERANCE_S, (
            f"{want['leg']} slip at {want['start_s']} s found {err_s:.3f} s off"
        )


@pytest.mark.parametrize("suffix", [".mcap", ".csv"])
def test_slips_on_both_legs_are_found_and_measured(tmp_path: Path, suffix: str) -> None:
    spec = GaitSpec(slips=SLIPS, seed=1)
    analysis, truth, events = run(tmp_path, spec, suffix)
    errors = slip_errors(analysis, truth)
    assert max(errors.values()) <= RMSE_LIMIT_N, errors
    assert_events_match(analysis, events)


def test_slip_on_the_left_does_not_appear_on_the_right(tmp_path: Path) -> None:
    spec = GaitSpec(slips=(SLIPS[0],), seed=2)
    analysis, truth, _ = run(tmp_path, spec)
    assert [e.leg for e in analysis.events] == ["left"]
    est = analysis.estimate
    inside = (est.stamp_ns >= truth["stamp_ns"].iloc[0] + int(3.05e9)) & (
        est.stamp_ns <= truth["stamp_ns"].iloc[0] + int(3.15e9)
    )
    # A forward (+x) friction deficit on the left foot: positive x slip on the left, nothing on the right.
    assert np.mean(est.slip_left[inside, 0]) > 30.0
    assert abs(np.mean(est.slip_left[inside, 1])) < 5.0
    assert np.max(np.abs(est.slip_right[inside])) < 5.0


@pytest.mark.parametrize(
    "spec",
    [
        GaitSpec(seed=3),
        GaitSpec(seed=4, imu_bias=(0.08, -0.06, 0.02)),
        GaitSpec(seed=5, heading_deg=30.0),
    ],
    ids=["clean", "imu-bias", "heading-30deg"],
)
def test_clean_gaits_give_no_events(tmp_path: Path, spec: GaitSpec) -> None:
    analysis, truth, _ = run(tmp_path, spec)
    assert analysis.events == ()
    errors = slip_errors(analysis, truth)
    assert max(errors.values()) <= RMSE_LIMIT_N, errors


def test_bias_lock_is_what_keeps_a_biased_imu_accurate(tmp_path: Path) -> None:
    spec = GaitSpec(seed=4, imu_bias=(0.08, -0.06, 0.02))
    log = tmp_path / "biased.mcap"
    write_simulation(simulate(spec), log)
    truth, _ = truth_frames(log)
    sig = to_grid(read_log(log, ChannelParams()), "header")
    robot = RobotParams(mass=spec.mass, com_height=spec.com_height)
    locked = analyze_signals(sig, robot, FilterParams(), DetectParams())
    unlocked = analyze_signals(sig, robot, FilterParams(bias_lock=False), DetectParams())
    np.testing.assert_allclose(locked.bias, [0.08, -0.06], atol=0.01)
    assert max(slip_errors(locked, truth).values()) < max(slip_errors(unlocked, truth).values())


def test_walking_at_30_degrees_keeps_slip_axes(tmp_path: Path) -> None:
    spec = GaitSpec(slips=SLIPS, seed=6, heading_deg=30.0)
    analysis, truth, events = run(tmp_path, spec)
    assert max(slip_errors(analysis, truth).values()) <= RMSE_LIMIT_N
    assert_events_match(analysis, events)


@pytest.mark.parametrize("split", ["alpha", "fz"])
def test_both_splits_find_the_slips(tmp_path: Path, split: str) -> None:
    spec = replace(GaitSpec(slips=SLIPS, seed=7))
    analysis, _, events = run(tmp_path, spec, split=split)
    assert_events_match(analysis, events)
