"""TfTree's lookups against the per-row composition they replace (tests/align/tftree_reference.py):
the same poses, to rounding (the rotations are written out as matrices, in blocks of rows), on odd
tables (several clocks, edges out of order, repeated stamps, flipped and unnormalized quaternions, a
reparented frame, many children), and the table's rows used in place."""

from __future__ import annotations

import numpy as np
import pytest
from tftree_reference import ReferenceTree

from vsfs_cli.align.tftree import TfTree
from vsfs_cli.model.signals import Transforms

MS = 1_000_000
T0 = 10**18


def _random_quats(rng: np.random.Generator, n: int, wobble: float, unit: bool = False) -> np.ndarray:
    """Slowly turning quaternions; unless unit, some rows sign-flipped and scaled (the same rotation)."""
    axis = rng.normal(size=3)
    angle = np.cumsum(rng.normal(0, wobble, n)) + rng.normal()
    q = np.column_stack([np.cos(angle / 2), np.outer(np.sin(angle / 2), axis / np.linalg.norm(axis))])
    if unit:
        return q
    q[rng.random(n) < 0.2] *= -1.0
    return q * rng.uniform(0.5, 2.0, (n, 1))


def _odd_table(seed: int = 0, odd: bool = True) -> Transforms:
    """Messages of a 'robot': odom -> base, a leg and an arm on one clock (500 Hz, one message each)
    after the static mounts; not odd: unit quaternions, continuous. odd: their signs flipped and norms
    off, and also a foot on its own offset clock, an arm missing from some
    messages, one message repeated, one late, one frame that changes parent."""
    rng = np.random.default_rng(seed)
    rows: list[tuple[str, str, int, tuple[float, ...], tuple[float, ...], bool]] = []

    def edge(parent: str, child: str, t: int, q: np.ndarray, static: bool = False, far: float = 0.3) -> None:
        rows.append((parent, child, t, tuple(rng.normal(0, far, 3)), tuple(q), static))

    for parent, child in (("base", "hip_l"), ("knee_l", "ankle_l"), ("foot_l", "sole_l"), ("base", "imu")):
        edge(parent, child, 0, _random_quats(rng, 1, 0.0)[0], static=True)
    joint = {c: _random_quats(rng, 400, 0.05, unit=not odd) for c in ("base", "knee_l", "elbow")}
    foot = _random_quats(rng, 250, 0.08)
    k_foot = 0
    for k in range(400):
        t = T0 + k * 2 * MS
        edge("odom", "base", t, joint["base"][k], far=100.0)  # an estimator far from the origin
        edge("hip_l", "knee_l", t, joint["knee_l"][k])
        if not odd or k % 7 != 3:  # the arm drops out of some messages: its rows unevenly spaced
            edge("base", "elbow", t, joint["elbow"][k])
        if not odd:
            continue
        if k == 100:
            edge("base", "cam", t, joint["elbow"][k])
        if k == 200:
            edge("elbow", "cam", t, joint["elbow"][k])  # reparented: the last parent is used
        while k_foot < len(foot) and T0 + k_foot * 3_200_000 + 300_000 <= t:
            edge("ankle_l", "foot_l", T0 + k_foot * 3_200_000 + 300_000, foot[k_foot])
            k_foot += 1
    if odd:
        rows.insert(50, rows[49])  # a message logged twice
        rows.append(("hip_l", "knee_l", T0 + 33 * 2 * MS + MS, tuple(rng.normal(0, 0.3, 3)),
                     tuple(_random_quats(rng, 1, 0.0)[0]), False))  # late, between two samples  # fmt: skip
    parent, child, t, xyz, q, static = zip(*rows, strict=True)
    stamps = np.array(t, dtype=np.int64)
    return Transforms.from_names(parent, child, stamps, stamps + 5 * MS, np.array(xyz), np.array(q),
                                 np.array(static))  # fmt: skip


QUERIES = [("odom", "sole_l"), ("base", "sole_l"), ("knee_l", "sole_l"), ("base", "imu"), ("odom", "imu"),
           ("odom", "cam"), ("imu", "sole_l"), ("sole_l", "elbow"), ("hip_l", "hip_l")]  # fmt: skip


def _same(got: np.ndarray, want: np.ndarray, what: str = "") -> None:
    assert got.shape == want.shape, what
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13, err_msg=what)


def _stamps() -> np.ndarray:
    """A 1 ms grid reaching past both ends of every edge (the held poses), and a few odd stamps."""
    grid = np.arange(T0 - 20 * MS, T0 + 820 * MS, MS // 50, dtype=np.int64)  # more rows than a block
    return np.sort(np.concatenate([grid, [T0 + 66 * MS + 1, T0 + 3_200_000 * 7 + 300_000]]))


@pytest.mark.parametrize("use_log_time", [False, True])
def test_lookups_are_the_per_row_compositions(use_log_time: bool) -> None:
    tf = _odd_table()
    tree, ref = TfTree(tf, use_log_time), ReferenceTree(tf, use_log_time)
    assert tree.reparented == ref.reparented == ["cam"]
    assert list(tree.edges) == list(ref.edges)
    stamps = _stamps()
    for target, frame in QUERIES:
        for got, want in zip(tree.pose(target, frame, stamps), ref.pose(target, frame, stamps), strict=True):
            _same(got, want, f"{target} <- {frame}")
    for ancestor, frame in (("base", "sole_l"), ("hip_l", "sole_l"), ("base", "imu"), ("odom", "cam")):
        got, want = tree.pose_below(ancestor, frame, stamps), ref.pose_below(ancestor, frame, stamps)
        for g, w in zip(got, want, strict=True):
            _same(g, w, f"{ancestor} <- {frame}")


def test_evenly_spaced_edges_are_read_in_place_and_clocks_shared() -> None:
    regular = _odd_table(odd=False)  # every message holds the same edges at the same places
    tree = TfTree(regular)
    for c in ("base", "knee_l", "elbow"):
        assert np.shares_memory(tree.edges[c].p, regular.translation)
        assert np.shares_memory(tree.edges[c].q, regular.rotation)  # unit and continuous: as logged
    assert tree.edges["base"].clock == tree.edges["knee_l"].clock == tree.edges["elbow"].clock
    stamps = _stamps()
    want = ReferenceTree(regular).pose("odom", "ankle_l", stamps)
    for got, wanted in zip(tree.pose("odom", "ankle_l", stamps), want, strict=True):
        _same(got, wanted)
    odd = _odd_table()
    tree = TfTree(odd)
    assert not np.shares_memory(tree.edges["knee_l"].p, odd.translation)  # the late sample: sorted, copied
    assert not np.shares_memory(tree.edges["elbow"].p, odd.translation)  # missing from some messages
    assert not np.shares_memory(tree.edges["base"].q, odd.rotation)  # normalized, signs made continuous
    clocks = {c: tree.edges[c].clock for c in ("base", "knee_l", "elbow", "foot_l")}
    assert len(set(clocks.values())) == 4, clocks  # an extra sample, missing ones, its own rate


def test_many_children_take_the_sorting_path() -> None:
    """A chain of 80 frames (more than one pass per child is worth), in two interleaved messages."""
    rng = np.random.default_rng(3)
    names = [f"link{i}" for i in range(81)]
    parent, child, stamp, xyz, quat = [], [], [], [], []
    for k in range(30):
        for i in (*range(0, 80, 2), *range(1, 80, 2)):
            parent.append(names[i]), child.append(names[i + 1]), stamp.append(T0 + k * 10 * MS + i * 1000)
            xyz.append(rng.normal(size=3)), quat.append(_random_quats(rng, 1, 0.0)[0])
    stamps = np.array(stamp, dtype=np.int64)
    tf = Transforms.from_names(parent, child, stamps, stamps, np.array(xyz), np.array(quat),
                               np.zeros(len(stamps), dtype=bool))  # fmt: skip
    tree, ref = TfTree(tf), ReferenceTree(tf)
    assert list(tree.edges) == list(ref.edges)
    grid = np.arange(T0 - 5 * MS, T0 + 300 * MS, MS, dtype=np.int64)
    for got, want in zip(tree.pose("link0", "link80", grid), ref.pose("link0", "link80", grid), strict=True):
        _same(got, want)
