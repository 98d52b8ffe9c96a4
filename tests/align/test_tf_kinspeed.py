"""The TF lookups, rotations and contact-point rates of branch kinspeed against main's code before it
(tests/align/tftree_kinspeed_oracle.py): the same bits, not only close, on a hand-made tree with odd
stamps, a gap, repeated and out-of-order samples, flipped quaternions and static edges between moving
ones; looked up in any order (a chain reused and extended), in blocks of any size."""

from __future__ import annotations

import numpy as np
import pytest
from tftree_kinspeed_oracle import OracleTree
from tftree_kinspeed_oracle import _material_point as oracle_material_point
from tftree_kinspeed_oracle import quat_mul as oracle_quat_mul
from tftree_kinspeed_oracle import rotate as oracle_rotate

from vsfs_cli.align import kinematics, tftree
from vsfs_cli.align.tftree import TfTree
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.rotation import apply_matrices, matrices, quat_mul, rotate, rotate_in_place
from vsfs_cli.model.signals import Transforms

MS = 1_000_000
T0 = 7 * 10**17


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _same_bits(got: np.ndarray, want: np.ndarray, what: str = "") -> None:
    assert got.shape == want.shape, what
    assert np.array_equal(_bits(got), _bits(want)), what


def _turning(rng: np.random.Generator, n: int) -> np.ndarray:
    """Unit quaternions turning by a random walk; a fifth of them sign-flipped, some not unit."""
    axis = rng.normal(size=3)
    angle = np.cumsum(rng.normal(0, 0.2, n)) + rng.normal()
    q = np.column_stack([np.cos(angle / 2), np.outer(np.sin(angle / 2), axis / np.linalg.norm(axis))])
    q[rng.random(n) < 0.2] *= -1.0
    q[rng.random(n) < 0.1] *= 1.5
    return q


def _robot_table(seed: int) -> Transforms:
    """odom -> base and a leg (hip static, thigh, shank, foot moving, sole static) on one clock at odd
    intervals (1-3 ms, a 40 ms gap), the foot's last joint also on a second, slower clock of its own;
    a message logged twice, one sample late and out of order, an IMU mount and its F/T frame static."""
    rng = np.random.default_rng(seed)
    rows: list[tuple[str, str, int, np.ndarray, np.ndarray, bool]] = []
    for parent, child in (("base", "hip"), ("foot", "sole"), ("base", "imu"), ("foot", "ft")):
        rows.append((parent, child, 0, rng.normal(0, 0.2, 3), _turning(rng, 1)[0], True))
    steps = rng.integers(1 * MS, 3 * MS, 300)
    steps[120] = 40 * MS  # a gap
    t = T0 + np.cumsum(steps)
    moving = {c: (_turning(rng, len(t)), rng.normal(0, 0.3, (len(t), 3))) for c in ("base", "thigh", "shank")}
    parents = {"base": "odom", "thigh": "hip", "shank": "thigh"}
    for k, stamp in enumerate(t):
        for child, (q, p) in moving.items():
            rows.append(
                (parents[child], child, int(stamp), p[k] * (50.0 if child == "base" else 1.0), q[k], False)
            )
    slow = T0 + 1_700_000 + np.arange(90) * 7 * MS
    for k, (stamp, q) in enumerate(zip(slow, _turning(rng, len(slow)), strict=True)):
        rows.append(("shank", "foot", int(stamp), rng.normal(0, 0.3, 3), q, False))
        if k == 40:
            rows.append(rows[-1])  # logged twice
    rows.append(("thigh", "shank", int(t[33] + 1), rng.normal(0, 0.3, 3), _turning(rng, 1)[0], False))  # late
    parent, child, stamp, xyz, q, static = zip(*rows, strict=True)
    stamps = np.array(stamp, dtype=np.int64)
    return Transforms.from_names(parent, child, stamps, stamps + 3 * MS, np.array(xyz), np.array(q),
                                 np.array(static))  # fmt: skip


def _grid(tf: Transforms, step_ns: int = MS) -> np.ndarray:
    """A grid from before the TF to after it: the poses held at both ends."""
    t = tf.stamp_ns[tf.stamp_ns > 0]
    return np.arange(int(t.min()) - 20 * MS, int(t.max()) + 20 * MS, step_ns, dtype=np.int64)


# the lookups the analysis makes (kinematics, then the world poses of the feet), and others
ORDERS = [
    [("below", "base", "imu"), ("below", "base", "ft"), ("below", "base", "sole"), ("pose", "odom", "ft"),
     ("pose", "odom", "sole")],
    [("pose", "odom", "sole"), ("below", "base", "sole"), ("below", "thigh", "sole"), ("pose", "imu", "ft"),
     ("pose", "ft", "imu"), ("below", "base", "base"), ("pose", "odom", "sole")],
]  # fmt: skip


@pytest.mark.parametrize("rows", [32768, 7, 1000])
@pytest.mark.parametrize("order", ORDERS)
def test_lookups_are_main_s_bits(monkeypatch: pytest.MonkeyPatch, rows: int, order: list) -> None:
    monkeypatch.setattr(tftree, "_ROWS", rows)
    tf = _robot_table(seed=rows)
    tree, oracle = TfTree(tf), OracleTree(tf)
    assert tree.reparented == oracle.reparented
    stamps = _grid(tf)
    for how, target, frame in order:
        got = tree.pose_below(target, frame, stamps) if how == "below" else tree.pose(target, frame, stamps)
        want = (oracle.pose_below if how == "below" else oracle.pose)(target, frame, stamps)
        for g, w, part in zip(got, want, "pq", strict=True):
            _same_bits(g, w, f"{how} {frame} in {target}: {part}")


def test_log_time_and_uneven_stamps_too() -> None:
    tf = _robot_table(seed=3)
    tree, oracle = TfTree(tf, use_log_time=True), OracleTree(tf, use_log_time=True)
    stamps = np.sort(np.random.default_rng(1).integers(T0 - 5 * MS, T0 + 800 * MS, 5000))
    stamps[100:110] = stamps[100]  # repeated stamps
    for _ in range(2):  # the second time from the kept chain
        for got, want in zip(
            tree.pose("odom", "sole", stamps), oracle.pose("odom", "sole", stamps), strict=True
        ):
            _same_bits(got, want)


def test_a_kept_chain_is_reused_only_at_the_same_stamps_and_cannot_be_changed() -> None:
    tf = _robot_table(seed=4)
    tree, oracle = TfTree(tf), OracleTree(tf)
    stamps = _grid(tf)
    p, _ = tree.pose_below("base", "sole", stamps)
    assert tree.pose_below("base", "sole", stamps)[0] is p  # the same stamps: composed once
    with pytest.raises(ValueError, match="read-only"):
        p[0, 0] = 1.0  # read-only: a caller cannot change what the next lookup gets
    other = stamps[::3].copy()
    _same_bits(tree.pose("odom", "sole", other)[0], oracle.pose("odom", "sole", other)[0])
    _same_bits(tree.pose("odom", "sole", stamps)[1], oracle.pose("odom", "sole", stamps)[1])


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@pytest.mark.parametrize("n", [1, 5, 8192, 20000])
def test_rotations_are_main_s_bits(n: int) -> None:
    rng = np.random.default_rng(n)
    q, q2, v = _unit(rng, n), _unit(rng, n), rng.normal(0, 3, (n, 3))
    for a, b in ((q, v), (q[:1], v), (q, v[:1])):
        _same_bits(rotate(a, b), oracle_rotate(a, b))
        _same_bits(apply_matrices(matrices(a), b), oracle_rotate(a, b))
    _same_bits(quat_mul(q, q2), oracle_quat_mul(q, q2))
    _same_bits(quat_mul(q[:1], q2), oracle_quat_mul(q[:1], q2))
    inplace = v.copy()
    rotate(q, inplace, out=inplace)  # `out` may be the vectors themselves
    _same_bits(inplace, oracle_rotate(q, v))
    for turn in (q, q[:1]):
        force, torque = v.copy(), v[::-1].copy()
        rotate_in_place(turn, force, torque)
        _same_bits(force, oracle_rotate(turn, v))
        _same_bits(torque, oracle_rotate(turn, v[::-1]))


@pytest.mark.parametrize(("n", "h", "block"), [(1, 5, 32768), (4, 5, 32768), (3000, 5, 256), (3000, 40, 1000),
                                               (700, 5, 7)])  # fmt: skip
def test_contact_point_rates_are_main_s_bits(
    monkeypatch: pytest.MonkeyPatch, n: int, h: int, block: int
) -> None:
    monkeypatch.setattr(kinematics, "_RATE_BLOCK", block)
    rng = np.random.default_rng(n + h)
    p, q = np.cumsum(rng.normal(0, 1e-3, (n, 3)), axis=0), _unit(rng, n)
    c = np.column_stack([rng.normal(0, 0.05, (n, 2)), np.full(n, -0.04)])
    got = kinematics._material_point(p, q, c, h, 1e-3)
    want = oracle_material_point(p, q, c, h, 1e-3)
    for g, w in zip(got, want, strict=True):
        _same_bits(g, w)


@pytest.mark.parametrize(("n", "block"), [(1, 32768), (3000, 256), (3000, 7), (3000, 32768)])
def test_contact_points_turned_block_by_block_are_the_whole_turn_s_bits(
    monkeypatch: pytest.MonkeyPatch, n: int, block: int
) -> None:
    """A fixed IMU's pose turns each block of contact points and rates as it is made (`_material_rows`'
    turn): the bits of turning the whole grid's afterwards, as main did (rotate)."""
    monkeypatch.setattr(kinematics, "_RATE_BLOCK", block)
    rng = np.random.default_rng(n + block)
    p, q = np.cumsum(rng.normal(0, 1e-3, (n, 3)), axis=0), _unit(rng, n)
    c = np.column_stack([rng.normal(0, 0.05, (n, 2)), np.full(n, -0.04)])
    p0, inv = rng.normal(0, 0.2, (1, 3)), _unit(rng, 1) * np.array([1.0, -1.0, -1.0, -1.0])
    r, rate = np.empty((n, 3)), np.empty((n, 3))
    kinematics._material_rows(p, q, c, 5, 1e-3, n, 0, slice(0, n), r, rate, (p0, matrices(inv)))
    want_r, want_rate = kinematics._material_point(p, q, c, 5, 1e-3)
    _same_bits(r, rotate(inv, want_r - p0))
    _same_bits(rate, rotate(inv, want_rate))


def test_median_step_is_each_edge_s_own() -> None:
    tree = TfTree(_robot_table(seed=5))
    for child, edge in tree.edges.items():
        want = int(np.median(np.diff(edge.t))) if len(edge.t) > 1 else 0
        assert tree.median_step(child) == want, child
    assert tree.median_step("foot") != tree.median_step("shank")  # two clocks: each its own


def test_kept_chains_stay_within_their_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    """An extended chain is dropped (its one reuse); past _KEEP_BYTES nothing is kept: the same bits."""
    tf = _robot_table(seed=6)
    oracle, stamps = OracleTree(tf), _grid(tf)
    tree = TfTree(tf)
    tree.pose_below("base", "sole", stamps)
    tree.pose("odom", "sole", stamps)
    assert list(tree._composed) == [("sole", "foot", "shank", "thigh", "hip", "base")]
    monkeypatch.setattr(tftree, "_KEEP_BYTES", 0)
    tree = TfTree(tf)
    for _ in range(2):
        got = tree.pose_below("base", "sole", stamps), tree.pose("odom", "sole", stamps)
        assert not tree._composed
    want = oracle.pose_below("base", "sole", stamps), oracle.pose("odom", "sole", stamps)
    for g, w in zip(got, want, strict=True):
        _same_bits(g[0], w[0])
        _same_bits(g[1], w[1])


@pytest.mark.parametrize("rows", [7, 300, 100000])  # blocks of _ROWS: less than one, one, several
def test_a_chain_composed_with_its_root_chain_gives_both_lookups_bits(
    monkeypatch: pytest.MonkeyPatch, rows: int
) -> None:
    """pose_below(keep_root=True), the kinematics' lookup of a foot whose frame world_feet turns next:
    the base chain and (kept, then found by `pose`) the root one in one pass, each of the oracle's bits;
    only the root chain is kept. A chain of static edges only, or an ancestor that is the root: as if
    keep_root were not given."""
    monkeypatch.setattr(tftree, "_ROWS", rows)
    tf = _robot_table(seed=7)
    oracle, stamps = OracleTree(tf), _grid(tf)
    tree = TfTree(tf)
    got = tree.pose_below("base", "sole", stamps, keep_root=True)
    assert list(tree._composed) == [("sole", "foot", "shank", "thigh", "hip", "base")]
    world = tree.pose("odom", "sole", stamps)
    assert world[0] is tree._composed[("sole", "foot", "shank", "thigh", "hip", "base")][1]  # not again
    for g, w in zip((*got, *world), (*oracle.pose_below("base", "sole", stamps),
                                     *oracle.pose("odom", "sole", stamps)), strict=True):  # fmt: skip
        _same_bits(g, w)
    for ancestor, frame in (("foot", "sole"), ("odom", "sole"), ("thigh", "foot")):
        tree = TfTree(tf)
        for g, w in zip(tree.pose_below(ancestor, frame, stamps, keep_root=True),
                        oracle.pose_below(ancestor, frame, stamps), strict=True):  # fmt: skip
            _same_bits(g, w, f"{frame} in {ancestor}")


@pytest.mark.parametrize("imu", ["imu", "thigh"])  # fixed to the base; on a moving link
@pytest.mark.parametrize("rows", [7, 1000])
def test_foot_kinematics_in_blocks_are_one_pass_s_bits(
    monkeypatch: pytest.MonkeyPatch, imu: str, rows: int
) -> None:
    """Each foot's kinematics in blocks of rows (branch hourmem: align's peak memory on the hour) give
    the bits of one pass over the grid: the wrench brought from its sensor frame through TF, the rates'
    differences reaching across the blocks' edges, an IMU fixed or moving."""
    tf = _robot_table(seed=rows)
    stamps = _grid(tf)
    rng = np.random.default_rng(rows)
    n = len(stamps)
    wrenches = {
        leg: kinematics.Wrench(rng.normal([0, 0, 300], 20, (n, 3)), rng.normal(0, 5, (n, 3)), "ft")
        for leg in ("left", "right")
    }
    channels = ChannelParams(base_frame="base", left_frame="sole", right_frame="foot", imu_frame=imu)
    whole, _ = kinematics.foot_kinematics(TfTree(tf), stamps, channels, "", wrenches, None, 0.04)
    monkeypatch.setattr(kinematics, "_LEG_ROWS", rows)
    blocks, _ = kinematics.foot_kinematics(TfTree(tf), stamps, channels, "", wrenches, None, 0.04)
    assert whole is not None
    assert blocks is not None
    for name in ("left", "right", "left_rate", "right_rate"):
        _same_bits(getattr(blocks, name), getattr(whole, name), name)
    # the foot moves: the rates are not trivially equal (nanmax: the 40 ms gap is a hole, NaN rows)
    assert np.nanmax(np.abs(whole.left_rate)) > 0
