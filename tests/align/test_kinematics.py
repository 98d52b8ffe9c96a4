"""Foot contact points from TF (kinematics.py, through align.to_grid): frames found from the tree, the
rules for odd logs, and the LIPM simulator's kinematic log at 100 and 1000 Hz."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.align.grid import to_grid
from vsfs_cli.align.kinematics import Wrench, foot_kinematics, imu_lever
from vsfs_cli.align.tftree import TfTree
from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import Transforms
from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.lipm import simulate

N = 200
STAMPS = 10**18 + np.arange(N, dtype=np.int64) * 1_000_000
IDENTITY = (1.0, 0.0, 0.0, 0.0)


def _tree(edges: list[tuple[str, str, tuple[float, float, float], bool]], odom_jumps: bool = False) -> TfTree:
    """Edges (parent, child, translation, static), each sampled at every stamp (static: once)."""
    stamp, par, chi, tr, rot, st = [], [], [], [], [], []
    rng = np.random.default_rng(0)
    for parent, child, xyz, static in edges:
        times = STAMPS[:1] if static else STAMPS
        for t in times:
            p = np.array(xyz, dtype=float)
            if odom_jumps and child == "base_link":
                p = p + rng.normal(0, 5.0, 3)  # an estimator that is nowhere near the truth
            stamp.append(int(t)), par.append(parent), chi.append(child), tr.append(p), rot.append(IDENTITY)
            st.append(static)
    tf = Transforms.from_names(par, chi, np.array(stamp), np.array(stamp), np.array(tr), np.array(rot),
                               np.array(st))  # fmt: skip
    return TfTree(tf)


def _wrenches(frame: str = "") -> dict[str, Wrench]:
    f = np.tile([0.0, 0.0, 300.0], (N, 1))
    return {leg: Wrench(f, None, frame.replace("*", leg[0])) for leg in ("left", "right")}


ROBOT = [("odom", "base_link", (1.0, 2.0, 0.9), False), ("base_link", "l_foot", (0.0, 0.1, -0.8), False),
         ("base_link", "r_foot", (0.0, -0.1, -0.8), False)]  # fmt: skip


def test_defaults_from_the_tree_and_the_imu_missing_from_tf() -> None:
    kin, warnings = foot_kinematics(
        _tree(ROBOT), STAMPS, ChannelParams(), "imu_link", _wrenches("*_foot"), None, 0.04
    )
    assert kin is not None
    assert kin.frames == "base_link: imu base_link, left l_foot, right r_foot"
    np.testing.assert_allclose(kin.left, np.tile([0.0, 0.1, -0.84], (N, 1)))  # the sole, 4 cm below
    np.testing.assert_allclose(kin.right_rate, 0.0, atol=1e-12)
    assert any("imu_link" in w and "taken as the base frame" in w for w in warnings)
    # a frame TF lacks altogether: the warning says what a wrong guess costs and the transform to publish
    assert any("slips invented: publish base_link -> imu_link (/tf_static)" in w for w in warnings)


def test_odom_to_base_link_is_never_read() -> None:
    good, _ = foot_kinematics(_tree(ROBOT), STAMPS, ChannelParams(), "", _wrenches("*_foot"), None, 0.0)
    bad, _ = foot_kinematics(
        _tree(ROBOT, odom_jumps=True), STAMPS, ChannelParams(), "", _wrenches("*_foot"), None, 0.0
    )
    assert good is not None
    assert bad is not None
    np.testing.assert_array_equal(good.left, bad.left)
    np.testing.assert_array_equal(good.left_rate, bad.left_rate)


def test_feet_found_by_name_and_imu_frame_used_when_in_tf() -> None:
    edges = [*ROBOT, ("base_link", "imu_link", (0.1, 0.0, 0.2), True)]
    kin, warnings = foot_kinematics(
        _tree(edges), STAMPS, ChannelParams(), "imu_link", _wrenches("world"), None, 0.0
    )
    assert kin is not None
    assert kin.frames == "base_link: imu imu_link, left l_foot, right r_foot"
    np.testing.assert_allclose(kin.left[0], [-0.1, 0.1, -1.0])  # relative to the IMU
    assert not any("taken as the base frame" in w for w in warnings)


def test_feet_hanging_from_the_world_are_no_kinematics() -> None:
    edges = [("world", "l_sole", (0.0, 0.1, 0.0), False), ("world", "r_sole", (0.0, -0.1, 0.0), False)]
    kin, warnings = foot_kinematics(_tree(edges), STAMPS, ChannelParams(), "", _wrenches(), None, 0.0)
    assert kin is None
    assert warnings
    assert warnings[0].startswith("kinematic evidence not used")


def test_configured_frames_must_be_in_tf() -> None:
    with pytest.raises(InputError, match="base_frame"):
        foot_kinematics(_tree(ROBOT), STAMPS, ChannelParams(base_frame="pelvis"), "", _wrenches(), None, 0.0)
    with pytest.raises(InputError, match="left_frame"):
        foot_kinematics(_tree(ROBOT), STAMPS, ChannelParams(left_frame="lf"), "", _wrenches(), None, 0.0)


@pytest.mark.parametrize("rate", [100.0, 1000.0])
def test_lipm_kinematic_log_still_feet_at_any_tf_rate(rate: float) -> None:
    """The LIPM walk (no slips move its feet) with base -> foot TF at 100 and 1000 Hz, wrenches in the
    foot frames: every stance foot's contact point stays still, and the truth's sole is where it is."""
    spec = GaitSpec(steps=2, stand_start=0.6, stand_end=0.4, seed=3, heading_deg=30.0, publish_tf=True,
                    tf_rate=rate, tf_base=True, ft_height=0.05, wrench_frame="foot")  # fmt: skip
    sim = simulate(spec)
    sig = to_grid(sim.raw_log(), channels=ChannelParams(), ft_sensor_height=0.05, kinematics=True)
    assert sig.has_kinematics
    assert sig.kinematics.startswith("base_link:")
    assert sig.left_rate_in_imu is not None
    k = np.searchsorted(sim.truth.stamp_ns, sig.stamp_ns)
    stance = sim.truth.contact[k, 0]
    # in the IMU frame the foot moves only as the body does: its material rate is the body's motion
    assert np.abs(sig.left_in_imu[stance, 2] + spec.com_height).max() < 0.02
    from vsfs_cli.model.rotation import rotate

    q = sig.imu_quat / np.linalg.norm(sig.imu_quat, axis=1, keepdims=True)
    world_rate = rotate(q, sig.left_rate_in_imu)[:, :2]
    # v_foot = v_b + d(R r)/dt = 0 in stance; with the trunk turning slowly d(R r)/dt ≈ R ṙ
    v = sim.truth.com_vel[k] + world_rate
    assert np.median(np.abs(v[stance])) < 0.01


@pytest.mark.parametrize(
    ("imu_edge", "lever"),
    [
        (("base_link", "imu_link", (0.05, 0.0, 0.2), True), (-0.05, 0.0, -0.2)),  # fixed, offset
        (("base_link", "imu_link", (0.0, 0.0, 0.0), True), None),  # at the base's origin
        (("base_link", "imu_link", (0.05, 0.0, 0.2), False), None),  # moving (a head IMU): not fixed
    ],
)
def test_the_lever_arm_is_the_base_origin_seen_from_a_fixed_imu(
    imu_edge: tuple[str, str, tuple[float, float, float], bool], lever: tuple[float, float, float] | None
) -> None:
    kin, warnings = foot_kinematics(
        _tree([*ROBOT, imu_edge]), STAMPS, ChannelParams(), "imu_link", _wrenches("*_foot"), None, 0.04
    )
    assert kin is not None
    assert warnings == []
    # the paper's detector reads no kinematics: its lever alone, found the same way
    unnamed = {"left": "", "right": ""}  # the feet found by name, as for the kinematics
    alone = imu_lever(_tree([*ROBOT, imu_edge]), ChannelParams(), "imu_link", unnamed, STAMPS)
    if lever is None:
        assert kin.lever is None
        assert alone is None
    else:
        assert kin.lever is not None
        np.testing.assert_allclose(kin.lever, lever)
        assert alone is not None
        np.testing.assert_array_equal(alone, kin.lever)


def test_rotation_cross_is_numpys_bit_for_bit() -> None:
    from vsfs_cli.model.rotation import cross

    rng = np.random.default_rng(5)
    for sa, sb in (((1000, 3), (1000, 3)), ((3,), (1000, 3)), ((1000, 3), (3,)), ((5, 1, 3), (1, 4, 3))):
        a, b = rng.normal(size=sa) * 1e3, rng.normal(size=sb)
        assert np.array_equal(cross(a, b).view(np.uint64), np.cross(a, b).view(np.uint64))


def test_a_wrench_frame_fixed_beside_the_foot_is_one_constant_pose() -> None:
    """An F/T frame and the sole both fixed (static) to a moving foot link: the wrench is brought into
    the sole frame through their one constant relative pose, not per row through the moving joints;
    within 1e-12 of the per-row lookup (the old path, kept here as the oracle)."""
    from vsfs_cli.align.kinematics import _contact_offset, _fixed_between
    from vsfs_cli.model.rotation import conjugate, normalized, quat_mul, rotate

    rng = np.random.default_rng(7)
    turning = normalized(
        np.column_stack([np.ones(N), 0.3 * np.sin(np.arange(N) / 9.0), rng.normal(0, 0.2, (N, 2))])
    )
    rows = [("base_link", "l_link", STAMPS, rng.normal(0, 0.3, (N, 3)), turning, False),
            ("l_link", "l_sole", STAMPS[:1], np.array([[0.01, 0.0, -0.08]]), np.array([IDENTITY]), True),
            ("l_link", "l_ft", STAMPS[:1], np.array([[0.02, -0.01, -0.04]]),
             normalized(np.array([[0.9, 0.0, 0.1, 0.4]])), True)]  # fmt: skip
    tf = _edges(rows)
    tree = TfTree(tf)
    assert _fixed_between(tree, "l_sole", "l_ft") == "l_link"
    assert _fixed_between(tree, "l_sole", "base_link") is None  # a moving edge between
    force = np.column_stack([rng.normal(0, 20, N), rng.normal(0, 20, N), rng.uniform(0, 600, N)])
    torque = rng.normal(0, 5, (N, 3))
    unused = lambda: np.zeros((N, 4))  # noqa: E731  (the foot's turn: only a world wrench asks for it)
    got = _contact_offset(tree, "base_link", "l_sole", Wrench(force, torque, "l_ft"), unused, None, 0.04,
                          STAMPS)  # fmt: skip
    pf, qf = tree.pose_below("base_link", "l_sole", STAMPS)
    pw, qw = tree.pose_below("base_link", "l_ft", STAMPS)
    qfw = quat_mul(conjugate(qf), qw)
    f = rotate(qfw, force)
    t = rotate(qfw, torque) + np.cross(rotate(conjugate(qf), pw - pf), f)
    ok = f[:, 2] > 10.0
    safe = np.where(ok, f[:, 2], 1.0)
    cx = np.clip((-t[:, 1] - 0.04 * f[:, 0]) / safe, -0.3, 0.3)
    cy = np.clip((t[:, 0] - 0.04 * f[:, 1]) / safe, -0.3, 0.3)
    want = np.column_stack([np.where(ok, cx, 0.0), np.where(ok, cy, 0.0), np.full(N, -0.04)])
    assert ok.sum() > N // 2
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("wrench_frame", ["l_sole", ""])  # the foot's own frame; the world's axes
def test_a_fixed_imus_material_point_turned_once_is_the_row_by_row_turn(wrench_frame: str) -> None:
    """An IMU fixed to the base, turned and offset: the contact point and its material rate made in the
    base frame and turned once by the IMU's pose agree within 1e-12 with the foot's pose turned into
    the IMU frame row by row first (the path an IMU on a moving link takes, given here the IMU's one
    pose repeated on every row): the oracle of that shortcut."""
    from vsfs_cli.align.kinematics import _leg_points
    from vsfs_cli.model.rotation import conjugate, normalized

    rng = np.random.default_rng(11)
    turning = normalized(
        np.column_stack([np.ones(N), 0.3 * np.sin(np.arange(N) / 7.0), rng.normal(0, 0.2, (N, 2))])
    )
    sway = np.column_stack([0.1 * np.sin(np.arange(N) / 11.0), rng.normal(0, 0.01, (N, 2))])
    sole = np.array([[0.01, 0.0, -0.08]])
    rows = [("base_link", "l_link", STAMPS, sway + np.array([0.0, 0.1, -0.5]), turning, False),
            ("l_link", "l_sole", STAMPS[:1], sole, np.array([IDENTITY]), True)]  # fmt: skip
    tf = _edges(rows)
    force = np.column_stack([rng.normal(0, 20, N), rng.normal(0, 20, N), rng.uniform(0, 600, N)])
    wrench = Wrench(force, rng.normal(0, 5, (N, 3)), wrench_frame)
    imu_quat = normalized(rng.normal(0, 1, (N, 4)))
    p_imu = np.array([[0.05, -0.02, 0.12]])
    inv = conjugate(normalized(np.array([[0.8, 0.1, -0.3, 0.5]])))
    at = ("base_link", "l_sole", STAMPS)
    once = _leg_points(TfTree(tf), *at, (p_imu, inv), wrench, imu_quat, 0.04, 5, 1e-3)
    per_row = (np.repeat(p_imu, N, axis=0), np.repeat(inv, N, axis=0))
    rows_turned = _leg_points(TfTree(tf), *at, per_row, wrench, imu_quat, 0.04, 5, 1e-3)
    for got, want in zip(once, rows_turned, strict=True):
        assert np.abs(want).max() > 0.01  # something to compare
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def _edges(rows: list[tuple[str, str, np.ndarray, np.ndarray, np.ndarray, bool]]) -> Transforms:
    """A TF table from (parent, child, stamps, translations, rotations, static) per edge."""
    par = [r[0] for r in rows for _ in r[2]]
    chi = [r[1] for r in rows for _ in r[2]]
    stamp = np.concatenate([r[2] for r in rows])
    static = np.array([r[5] for r in rows for _ in r[2]])
    return Transforms.from_names(par, chi, stamp, stamp, np.concatenate([r[3] for r in rows]),
                                 np.concatenate([r[4] for r in rows]), static)  # fmt: skip
