"""IMU frame to world, heading, heading-frame lateral offset."""

from __future__ import annotations

import numpy as np
import pytest
from core_gait import quat_zyx, rot_zyx

from vsfs_cli.core import frames
from vsfs_cli.model.rotation import rotate
from vsfs_cli.model.signals import GRAVITY


def test_known_rotation_gives_the_world_acceleration_back() -> None:
    yaw, pitch, roll = np.radians(30), np.radians(-3), np.radians(5)
    R = rot_zyx(yaw, pitch, roll)
    a_world = np.array([[0.3, -0.2, 0.1], [-1.0, 0.5, 0.0]])
    f_imu = (a_world + np.array([0.0, 0.0, GRAVITY])) @ R  # Rᵀ (a + g e_z)
    q = np.tile(quat_zyx(yaw, pitch, roll), (2, 1))
    q[1] *= -2.0  # not unit, and the other sign: the same rotation
    a, warnings = frames.world_acceleration(f_imu, q)
    np.testing.assert_allclose(a, a_world, atol=1e-12)
    assert warnings == ()
    # e.g. the first row by hand: without the tilt the horizontal part would be wrong by ~g·sin 5°
    a_flat, _ = frames.world_acceleration(f_imu, np.tile(quat_zyx(yaw), (2, 1)))
    assert np.abs(a_flat[0, 1] - a_world[0, 1]) > 0.5


def test_rotate_matches_the_rotation_matrix() -> None:
    rng = np.random.default_rng(0)
    angles = rng.uniform(-3, 3, (20, 3))
    q = np.array([quat_zyx(*a) for a in angles])
    v = rng.normal(size=(20, 3))
    expect = np.array([rot_zyx(*a) @ x for a, x in zip(angles, v, strict=True)])
    np.testing.assert_allclose(rotate(q, v), expect, atol=1e-12)


def test_missing_or_invalid_orientation_is_world_aligned_with_a_warning() -> None:
    f = np.array([[0.1, 0.2, GRAVITY + 0.3]] * 3)
    a, w = frames.world_acceleration(f, None)
    np.testing.assert_allclose(a, [[0.1, 0.2, 0.3]] * 3)
    assert w == (frames.NO_ORIENTATION,)
    q = np.array([quat_zyx(np.pi / 2), [0, 0, 0, 0], [np.nan, 0, 0, 1]])
    a, w = frames.world_acceleration(f, q)
    np.testing.assert_allclose(a[0], [-0.2, 0.1, 0.3], atol=1e-12)  # rotated by yaw 90°
    np.testing.assert_allclose(a[1:], [[0.1, 0.2, 0.3]] * 2)  # identity on the bad rows
    assert len(w) == 1
    assert "2 of 3 rows" in w[0]
    _, w = frames.world_acceleration(f, np.zeros((3, 4)))
    assert frames.NO_ORIENTATION in w[0]


def test_heading_yaw_unwraps_ignores_tilt_and_fills_bad_rows() -> None:
    yaw = np.linspace(2.5, 4.5, 9)  # crosses +π
    q = quat_zyx(yaw, 0.1, -0.2)
    np.testing.assert_allclose(frames.heading_yaw(q, 9), yaw, atol=1e-12)
    q[4] = np.nan
    np.testing.assert_allclose(frames.heading_yaw(q, 9), yaw, atol=1e-12)  # linear: interpolation exact
    np.testing.assert_array_equal(frames.heading_yaw(None, 5), np.zeros(5))


def test_moving_average_is_centred_and_shrinks_at_the_ends() -> None:
    x = np.arange(6, dtype=float)
    np.testing.assert_allclose(frames.moving_average(x, 3), [0.5, 1, 2, 3, 4, 4.5])
    np.testing.assert_allclose(
        frames.moving_average(np.column_stack([x, -x]), 3)[:, 1], -frames.moving_average(x, 3)
    )


def test_lateral_offset_in_the_heading_frame() -> None:
    t = np.arange(4000) * 1e-3
    psi = np.radians(30)
    forward, left = 0.3 * t, 0.04 * np.sin(2 * np.pi * t)  # 1 s sway, walking straight along ψ
    com = np.column_stack(
        [np.cos(psi) * forward - np.sin(psi) * left, np.sin(psi) * forward + np.cos(psi) * left]
    )
    c_lat = frames.lateral_offset(com, np.full(len(t), psi), 2001)  # two sway periods
    mid = slice(1000, 3000)
    np.testing.assert_allclose(c_lat[mid], left[mid], atol=1e-4)
    fh = frames.to_heading_frame(com, np.full(len(t), psi))
    np.testing.assert_allclose(fh, np.column_stack([forward, left]), atol=1e-12)


def test_all_valid_shortcut_equals_the_masked_path() -> None:
    """With every quaternion valid, frames skips the masked copies: the valid rows of a log with one
    bad row appended must come out bit-identical."""
    rng = np.random.default_rng(11)
    n = 2000
    q = rng.normal(size=(n, 4)) * rng.uniform(0.5, 2.0, size=(n, 1))
    acc = rng.normal(0, 3.0, size=(n, 3))
    q_bad = np.vstack([q, [np.nan, 0.0, 0.0, 0.0]])
    acc_bad = np.vstack([acc, [1.0, 2.0, 3.0]])
    a, w = frames.world_acceleration(acc, q)
    a_bad, w_bad = frames.world_acceleration(acc_bad, q_bad)
    assert w == ()
    assert len(w_bad) == 1
    np.testing.assert_array_equal(a, a_bad[:n])
    np.testing.assert_array_equal(frames.heading_yaw(q, n), frames.heading_yaw(q_bad, n + 1)[:n])


def test_world_acceleration_in_blocks_equals_one_pass() -> None:
    """world_acceleration works in blocks of rows; the result must be bit-identical to rotating
    all rows at once (blocks plus a one-row tail, some invalid rows)."""
    rng = np.random.default_rng(12)
    n = 3 * frames._BLOCK + 1
    q = rng.normal(size=(n, 4))
    q[[5, frames._BLOCK + 3, n - 1]] = [0.0, 0.0, 0.0, 0.0]
    acc = rng.normal(0, 3.0, size=(n, 3))
    a, _ = frames.world_acceleration(acc, q)
    ok = frames.valid_quaternions(q)
    qn = np.zeros_like(q)
    qn[:, 0] = 1.0
    qn[ok] = q[ok] / np.linalg.norm(q[ok], axis=1, keepdims=True)
    want = rotate(qn, acc)
    want[:, 2] -= GRAVITY
    np.testing.assert_array_equal(a, want)


def test_heading_yaw_and_lateral_offset_equal_their_one_pass_definitions() -> None:
    """heading_yaw evaluates atan2 in blocks and lateral_offset computes only the left component:
    both bit-identical to the whole-array formulas."""
    rng = np.random.default_rng(13)
    n = 2 * frames._BLOCK + 5
    q = rng.normal(size=(n, 4))
    w, x, y, z = q.T
    want = np.unwrap(np.arctan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z))
    np.testing.assert_array_equal(frames.heading_yaw(q, n), want)
    com = np.cumsum(rng.normal(0, 0.01, size=(n, 2)), axis=0)
    window = 301
    off = com - frames.moving_average(com, window)
    left = frames.to_heading_frame(off, frames.moving_average(want, window))[:, 1]
    np.testing.assert_array_equal(frames.lateral_offset(com, want, window), left)


@pytest.mark.parametrize("shape", [(1,), (5,), (40,), (1001,), (1001, 2), (7, 3)])
@pytest.mark.parametrize("window", [2, 3, 4, 9, 40, 41, 5000])
def test_moving_average_equals_the_gathered_sums(shape: tuple[int, ...], window: int) -> None:
    """moving_average slices the cumulative sum; the plain gather of cs[hi] - cs[lo] must agree bit
    for bit, for windows shorter and longer than the data, odd and even."""
    x = np.random.default_rng(window).normal(size=shape)
    n, half = len(x), window // 2
    cs = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
    idx = np.arange(n)
    lo, hi = np.maximum(idx - half, 0), np.minimum(idx + half + 1, n)
    want = (cs[hi] - cs[lo]) / (hi - lo).reshape(-1, *([1] * (x.ndim - 1)))
    np.testing.assert_array_equal(frames.moving_average(x, window), want)


@pytest.mark.parametrize("case", ["straight", "negative_zeros", "crossing", "short"])
def test_unwrap_shortcut_equals_numpy(case: str) -> None:
    """heading_yaw's unwrap skips the modulo pass when no step reaches π; bit-identical to np.unwrap
    either way (signed zeros included)."""
    rng = np.random.default_rng(len(case))
    angle = np.cumsum(rng.normal(0, 0.01, 5000)) + 0.3
    if case == "negative_zeros":
        angle[::7] = -0.0
        angle[1::7] = 0.0
    elif case == "crossing":  # a heading turning past ±π wraps: the full np.unwrap
        angle = np.angle(np.exp(1j * np.linspace(0, 6 * np.pi, 5000)))
    elif case == "short":
        angle = angle[:1]
    got, want = frames._unwrap(angle), np.unwrap(angle)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(np.signbit(got), np.signbit(want))
    if case == "crossing":
        assert np.ptp(got) > 6 * np.pi - 0.1
