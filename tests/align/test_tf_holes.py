"""Holes in the TF (kinematics.find_holes): a gap of a base -> foot edge longer than HOLE_PERIODS of its
median interval gives its grid rows no contact point (NaN) instead of interpolated, invented ones; a
gap within the TF's own spread interpolates as before, bit for bit."""

from __future__ import annotations

import numpy as np

from vsfs_cli.align.kinematics import HOLE_PERIODS, RATE_ROWS, Wrench, foot_kinematics
from vsfs_cli.align.tftree import TfTree
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import Transforms

N = 3000  # a 3 s grid at 1 kHz
T0 = 10**18
GRID = T0 + np.arange(N, dtype=np.int64) * 1_000_000
TF_STEP = 2_000_000  # TF at 500 Hz, as the robot logs have it
TF = T0 + np.arange(0, N * 1_000_000, TF_STEP, dtype=np.int64)


def _tree(tf_stamps: np.ndarray) -> TfTree:
    """base_link -> l_foot, r_foot, each foot swinging forward at 0.2 m/s, sampled at tf_stamps."""
    par, chi, stamp, tr = [], [], [], []
    for t in tf_stamps.tolist():
        x = 0.2 * (t - T0) / 1e9
        for child, y in (("l_foot", 0.1), ("r_foot", -0.1)):
            par.append("base_link"), chi.append(child), stamp.append(t), tr.append((x, y, -0.8))
    n = len(stamp)
    rot = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    stamps = np.array(stamp)
    tf = Transforms.from_names(par, chi, stamps, stamps, np.array(tr), rot, np.zeros(n, bool))
    return TfTree(tf)


def _kin(tf_stamps: np.ndarray):  # type: ignore[no-untyped-def]
    f = np.tile([0.0, 0.0, 300.0], (N, 1))
    wrenches = {leg: Wrench(f, None, f"{leg[0]}_foot") for leg in ("left", "right")}
    kin, warnings = foot_kinematics(_tree(tf_stamps), GRID, ChannelParams(), "", wrenches, None, 0.04)
    assert kin is not None
    return kin, warnings


def _without(lo_s: float, hi_s: float) -> np.ndarray:
    t = (TF - T0) / 1e9
    return TF[(t < lo_s) | (t >= hi_s)]


def test_a_hole_gives_its_rows_no_contact_point_and_the_rest_as_before() -> None:
    whole, _ = _kin(TF)
    kin, _ = _kin(_without(1.0, 1.5))  # 0.5 s of /tf dropped
    assert kin.holes is not None
    assert len(kin.holes.spans) == 1
    a, b = kin.holes.spans[0]
    # the rows strictly between the last sample before the hole (0.998 s) and the first after (1.5 s)
    assert (a - T0, b - T0) == (999_000_000, 1_499_000_000)
    inside = (GRID > T0 + 998_000_000) & (GRID < T0 + 1_500_000_000)
    assert kin.holes.rows == int(inside.sum()) == 501
    assert kin.holes.limit_ns == HOLE_PERIODS * TF_STEP
    for r, rate in ((kin.left, kin.left_rate), (kin.right, kin.right_rate)):
        assert np.isnan(r[inside]).all()
        assert np.isfinite(r[~inside]).all()
        # a rate is a difference over ±RATE_ROWS rows: none where it reaches into the hole
        idx = np.flatnonzero(inside)
        near = np.zeros(N, dtype=bool)
        near[idx[0] - RATE_ROWS : idx[-1] + RATE_ROWS + 1] = True
        assert np.isnan(rate[near]).all()
        assert np.isfinite(rate[~near]).all()
    # away from the hole the kinematics are what they were (interpolation between the same samples)
    far = np.ones(N, dtype=bool)
    far[np.flatnonzero(inside)[0] - 2 * RATE_ROWS : np.flatnonzero(inside)[-1] + 2 * RATE_ROWS] = False
    np.testing.assert_array_equal(kin.left[far], whole.left[far])
    np.testing.assert_array_equal(kin.right_rate[far], whole.right_rate[far])


def test_a_gap_within_the_spread_interpolates_as_before() -> None:
    whole, _ = _kin(TF)
    # a 14 ms gap at 500 Hz: seven periods, within HOLE_PERIODS
    kin, _warnings = _kin(_without(1.0, 1.0 + (HOLE_PERIODS - 2) * TF_STEP / 1e9))
    assert kin.holes is None
    assert np.isfinite(kin.left).all()
    assert np.isfinite(kin.left_rate).all()
    np.testing.assert_allclose(kin.left, whole.left, atol=1e-12)  # a straight line: the same line
    assert whole.holes is None


def test_holes_at_the_start_and_the_end_and_no_stale_warning_for_them() -> None:
    kin, warnings = _kin(_without(-1.0, 0.4)[(_without(-1.0, 0.4) - T0) < 2_500_000_000])
    assert kin.holes is not None
    assert len(kin.holes.spans) == 2
    t = GRID - T0
    unseen = (t < 400_000_000) | (t > 2_498_000_000)
    assert np.isnan(kin.left[unseen]).all()
    assert np.isfinite(kin.left[~unseen]).all()
    assert kin.holes.rows == int(unseen.sum())
    assert not any("held, stale" in w for w in warnings)  # they have no kinematics, not held ones


def test_the_limit_follows_the_tfs_own_period() -> None:
    slow = T0 + np.arange(0, N * 1_000_000, 20_000_000, dtype=np.int64)  # TF at 50 Hz
    keep = (slow - T0 < 1_000_000_000) | (slow - T0 >= 1_100_000_000)  # a 120 ms gap: 6 periods
    kin, _ = _kin(slow[keep])
    assert kin.holes is None  # at 500 Hz a gap that long is a hole; at 50 Hz it is the TF's own spread
    keep = (slow - T0 < 1_000_000_000) | (slow - T0 >= 1_200_000_000)  # 220 ms: 11 periods
    kin, _ = _kin(slow[keep])
    assert kin.holes is not None
    assert kin.holes.limit_ns == HOLE_PERIODS * 20_000_000
