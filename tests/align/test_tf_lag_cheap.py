"""The second pass's cheap path (grid._kinematics_on given the first pass's foot poses): the feet's
base -> foot poses on the grid read lag earlier between its rows (kinematics.poses_delayed), against
the exact path that composes each foot's chain again at the shifted stamps. Synthetic: each leg a chain
of three swinging joints (hip, knee, ankle; 0.4 m links) in TF at 500 Hz, its samples 0.37 ms off the
1 kHz grid's rows, looked up 7.3 ms earlier (a lag of fractional rows, as real ones are).

The bound: the TF is blended linearly per edge between its samples, so within one grid row the exact
pose differs from the blend of its two rows (a) where a TF sample falls inside the row, by at most a
quarter row times the velocity's change over a TF period, T / 4 · a · T_tf, and (b) by the chain's
curvature, T² / 8 · a; a: the contact point's largest acceleration (here from its second differences).
A rate is a difference over ±h rows (h = RATE_ROWS here): its error at most twice the points' over
2 h T."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.align.feet import Foot
from vsfs_cli.align.kinematics import RATE_ROWS, Kinematics, Wrench, foot_kinematics, poses_delayed
from vsfs_cli.align.lag import shifted
from vsfs_cli.align.tftree import TfTree
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import Transforms

T, N = 0.001, 4000
STAMPS = 10**18 + np.arange(N, dtype=np.int64) * 1_000_000
TF_PERIOD_NS, TF_OFFSET_NS, LAG_NS = 2_000_000, 370_000, 7_300_000
D = 0.05
LINK = 0.4
JOINTS = {  # leg: [(joint frame, parent, (amplitude rad, Hz, phase))], hip first
    "left": [("l_hip", "base_link", (0.5, 1.1, 0.0)), ("l_knee", "l_hip", (0.7, 2.3, 0.4)),
             ("l_foot", "l_knee", (0.4, 3.7, 1.1))],
    "right": [("r_hip", "base_link", (0.5, 1.1, np.pi)), ("r_knee", "r_hip", (0.7, 2.3, 2.0)),
              ("r_foot", "r_knee", (0.4, 3.7, 2.5))],
}  # fmt: skip


def _tree() -> TfTree:
    """The legs' joints pitching about y, each a LINK below its parent, sampled at 500 Hz."""
    t_ns = STAMPS[0] - 20_000_000 + TF_OFFSET_NS + np.arange(0, N * 1_000_000 + 40_000_000, TF_PERIOD_NS)
    t = (t_ns - STAMPS[0]) / 1e9
    parents, children, stamps, p, q = [], [], [], [], []
    for leg in JOINTS.values():
        for child, parent, (amp, hz, phase) in leg:
            angle = amp * np.sin(2 * np.pi * hz * t + phase)
            parents += [parent] * len(t)
            children += [child] * len(t)
            stamps.append(t_ns)
            p.append(np.tile([0.0, 0.1 if child[0] == "l" else -0.1, -LINK], (len(t), 1)))
            q.append(np.column_stack([np.cos(angle / 2), 0 * angle, np.sin(angle / 2), 0 * angle]))
    at = np.concatenate(stamps)
    tf = Transforms.from_names(parents, children, at, at, np.concatenate(p), np.concatenate(q),
                               np.zeros(len(at), dtype=bool))  # fmt: skip
    return TfTree(tf)


def _wrenches() -> dict[str, Wrench]:
    f = np.tile([0.0, 0.0, 600.0], (N, 1))
    return {"left": Wrench(f, None, "l_foot"), "right": Wrench(f, None, "r_foot")}


QUAT = np.tile([1.0, 0.0, 0.0, 0.0], (N, 1))


@pytest.fixture(scope="module")
def passes() -> tuple[Kinematics, Kinematics]:
    """(the exact second pass, the cheap one) at LAG_NS."""
    tree, wrenches, channels = _tree(), _wrenches(), ChannelParams()
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    first, _ = foot_kinematics(tree, STAMPS, channels, "base_link", wrenches, QUAT, D, poses=poses)
    assert first is not None
    assert set(poses) == {"left", "right"}
    at = STAMPS - LAG_NS
    exact, _ = foot_kinematics(tree, at, channels, "base_link", wrenches, QUAT, D, keep=False)
    given = {leg: poses_delayed(p, q, LAG_NS / 1e6) for leg, (p, q) in poses.items()}
    cheap, _ = foot_kinematics(tree, at, channels, "base_link", wrenches, QUAT, D, keep=False, given=given)
    assert exact is not None
    assert cheap is not None
    return exact, cheap


def test_the_cheap_second_pass_is_within_the_blends_bound_of_the_exact_one(
    passes: tuple[Kinematics, Kinematics],
) -> None:
    exact, cheap = passes
    inner = slice(50, -50)  # the first rows' poses are held at the grid's first row (no row before it)
    for points, rates, c_points, c_rates in (
        (exact.left, exact.left_rate, cheap.left, cheap.left_rate),
        (exact.right, exact.right_rate, cheap.right, cheap.right_rate),
    ):
        a = np.abs(np.diff(points, 2, axis=0)).max() / T**2  # m/s², the contact point's
        assert a > 20.0  # a quick motion: the bound is not met by a still foot
        bound = a * (T / 4 * TF_PERIOD_NS / 1e9 + T**2 / 8)
        off = np.abs(c_points - points)[inner].max()
        assert 0 < off <= bound  # not the exact path itself
        assert np.abs(c_rates - rates)[inner].max() <= 2 * bound / (2 * RATE_ROWS * T)
        # and far closer than the lag is large: what the two passes were made to take out
        assert off < 0.01 * np.abs(points - shifted(points, -LAG_NS / 1e6))[inner].max()


def test_poses_delayed_is_lag_shifted_with_q_normalised() -> None:
    rng = np.random.default_rng(3)
    p = rng.normal(size=(500, 3))
    q = rng.normal(size=(500, 4))
    q[:, 0] = np.abs(q[:, 0]) + 3.0  # adjacent rows on one side, as a composed chain's are
    for rows in (7.3, -2.6, 0.0, 4.0, 600.0):
        p_at, q_at = poses_delayed(p, q, rows)
        np.testing.assert_allclose(p_at, shifted(p, rows), rtol=0, atol=1e-12)
        want = shifted(q, rows)
        unit = want / np.linalg.norm(want, axis=1, keepdims=True)
        np.testing.assert_allclose(q_at, unit, rtol=0, atol=1e-12)


def test_the_hook_reads_the_first_pass_poses_only_on_an_even_grid() -> None:
    """`_kinematics_on`'s redo: with the poses, the cheap path; with a gap in the grid, the exact one."""
    from vsfs_cli.align.grid import _kinematics_on

    tree, wrenches = _tree(), _wrenches()
    feet = {leg: Foot(w.force, None, w.frame) for leg, w in wrenches.items()}
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    foot_kinematics(tree, STAMPS, ChannelParams(), "base_link", wrenches, QUAT, D, poses=poses)
    redo = _kinematics_on(tree, ChannelParams(), "base_link", STAMPS, D, feet, QUAT)
    exact, cheap = redo(LAG_NS, None), redo(LAG_NS, dict(poses))  # redo takes them out of its dict
    assert exact is not None
    assert cheap is not None
    assert 0 < np.abs(cheap.left - exact.left)[50:-50].max() < 1e-4
    gapped = STAMPS.copy()
    gapped[N // 2 :] += 50_000_000
    redo = _kinematics_on(tree, ChannelParams(), "base_link", gapped, D, feet, QUAT)
    gap_cheap, gap_exact = redo(LAG_NS, dict(poses)), redo(LAG_NS, None)
    assert gap_cheap is not None
    assert gap_exact is not None
    assert np.array_equal(gap_cheap.left, gap_exact.left, equal_nan=True)
