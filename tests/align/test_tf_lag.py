"""The TF's lag behind the IMU, estimated from their motion (align/lag.py): a base that sways over a
foot that holds still, the foot's TF stamped a known lag early, and the estimate finds it."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.align.kinematics import Kinematics
from vsfs_cli.align.lag import APPLY_ABOVE_S, estimate_lag, shift_in_place, shifted, undo_lag

T = 0.001
G = np.array([0.0, 0.0, 9.81])


def _walk(lag_s: float, seconds: float = 12.0, seed: int = 0) -> tuple[np.ndarray, ...]:
    """(stamps, specific force (N, 3), quaternion (N, 4), kinematics, load) of a base swaying over its
    left foot in single support, the TF's rows `lag_s` ahead of the IMU's (stamped that much early)."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(seconds / T)) * T
    # the gait's sway plus quicker weight shifts (m), as smooth functions with known derivatives
    parts = [(0.04, 0.55), (0.01, 1.7), (0.002, 4.5), (0.0008, 9.0)]
    phase = rng.uniform(0, 2 * np.pi, (len(parts), 2))

    def base(tt: np.ndarray, order: int) -> np.ndarray:
        out = np.zeros((len(tt), 3))
        for (amp, hz), ph in zip(parts, phase, strict=True):
            w = 2 * np.pi * hz
            for axis in (0, 1):
                out[:, axis] += amp * w**order * np.sin(w * tt + ph[axis] + order * np.pi / 2)
        return out

    acc = base(t, 2) + G + rng.normal(0, 0.1, (len(t), 3)) + [0.05, -0.03, 0.0]  # noise and a bias
    foot = np.array([0.0, 0.1, -0.7])
    ahead = t + lag_s
    r = foot - base(ahead, 0)  # the foot in the (unturned) IMU frame, as the lagging TF has it
    rate = -base(ahead, 1) + rng.normal(0, 0.003, (len(t), 3))
    kin = Kinematics(
        r, r + np.array([0, -0.2, 0]), rate, rate * 0.0 + rng.normal(0, 0.003, rate.shape), "b", 5_000_000
    )
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    load = (np.full(len(t), 600.0), np.zeros(len(t)))  # the left foot carries the robot
    stamps = (np.arange(len(t)) * 1_000_000).astype(np.int64)
    return stamps, acc, quat, kin, load


@pytest.mark.parametrize("lag_ms", [8.0, -5.0, 3.0])
def test_the_lag_injected_is_found_within_a_ms(lag_ms: float) -> None:
    stamps, acc, quat, kin, load = _walk(lag_ms / 1e3)
    lag = estimate_lag(stamps, (), acc, quat, None, kin, load)
    assert lag.lag_s * 1e3 == pytest.approx(lag_ms, abs=1.0)
    assert lag.applied
    assert lag.correlation > 0.9
    side = "behind" if lag_ms > 0 else "ahead of"
    assert f"{abs(lag.lag_s) * 1e3:.1f} ms {side} the IMU" in (lag.note() or "")


def test_no_lag_is_found_as_none_and_changes_nothing() -> None:
    stamps, acc, quat, kin, load = _walk(0.0)
    lag = estimate_lag(stamps, (), acc, quat, None, kin, load)
    assert abs(lag.lag_s) < APPLY_ABOVE_S
    assert not lag.applied
    assert lag.note() is None
    assert undo_lag(kin, lag, T) is kin


def test_undoing_the_lag_puts_the_kinematics_on_the_imus_clock() -> None:
    stamps, acc, quat, kin, load = _walk(0.008)
    truth = _walk(0.0)[3]
    lag = estimate_lag(stamps, (), acc, quat, None, kin, load)
    fixed = undo_lag(kin, lag, T)
    inner = slice(100, -100)
    before = np.abs(kin.left[inner] - truth.left[inner]).max()
    after = np.abs(fixed.left[inner] - truth.left[inner]).max()
    assert after < 0.15 * before


def test_a_log_whose_feet_never_stand_alone_gives_no_estimate() -> None:
    stamps, acc, quat, kin, load = _walk(0.008)
    both = (load[0] / 2, load[0] / 2)  # double support throughout: which foot holds is unknown
    lag = estimate_lag(stamps, (), acc, quat, None, kin, both)
    assert np.isnan(lag.lag_s)
    assert not lag.applied


def test_shifted_delays_by_fractional_rows() -> None:
    x = np.arange(10.0)[:, None]
    assert shifted(x, 2.5)[5, 0] == pytest.approx(2.5)
    assert shifted(x, -1.0)[3, 0] == pytest.approx(4.0)
    assert shifted(x, 3.0)[0, 0] == 0.0  # the ends held


@pytest.mark.parametrize("rows", [8.3, -5.7, 0.4, -0.4, 3.0, 250.5, -250.5])
@pytest.mark.parametrize("block", [1, 7, 65536])
def test_the_shift_in_place_is_the_shifted_copy_s_bits(rows: float, block: int) -> None:
    """Blocks from the end for a delay, from the start for an advance: no row is read after it was
    overwritten, whatever the block's size against the shift (one row, less or more than it)."""
    x = np.random.default_rng(0).normal(size=(200, 3))
    want = shifted(x, rows)
    shift_in_place(x, rows, block)
    assert np.array_equal(x.view(np.int64), want.view(np.int64))


def test_undo_lag_in_place_shifts_the_kinematics_own_arrays() -> None:
    stamps, acc, quat, kin, load = _walk(0.008)
    lag = estimate_lag(stamps, (), acc, quat, None, kin, load)
    copied = undo_lag(kin, lag, T)
    left = kin.left
    fixed = undo_lag(kin, lag, T, in_place=True)
    assert fixed.left is left
    for name in ("left", "right", "left_rate", "right_rate"):
        np.testing.assert_array_equal(getattr(fixed, name), getattr(copied, name))


def test_to_grids_hook_shifts_the_kinematics_and_reports_the_lag() -> None:
    from vsfs_cli.align.feet import Foot
    from vsfs_cli.align.grid import _without_tf_lag

    stamps, acc, quat, kin, load = _walk(0.008)
    feet = {leg: Foot(force=np.column_stack([0 * f, 0 * f, f]), torque=None, frame_id="", position=None)
            for leg, f in zip(("left", "right"), load, strict=True)}  # fmt: skip
    extra = {"left_in_imu": kin.left, "right_in_imu": kin.right, "left_rate_in_imu": kin.left_rate,
             "right_rate_in_imu": kin.right_rate, "kinematics": kin.frames, "kin": kin}  # fmt: skip
    before = kin.left.copy()
    out, warnings = _without_tf_lag(extra, stamps, (), acc, quat, feet)
    assert out["left_in_imu"] is kin.left  # align's own arrays, shifted in place (no copies held beside)
    assert "kin" not in out
    assert out["kinematics"] == "b"
    report = out["tf_lag"]
    assert report["applied"]
    assert report["estimate_ms"] == pytest.approx(8.0, abs=1.0)
    truth = _walk(0.0)[3]
    inner = slice(100, -100)
    assert (
        np.abs(out["left_in_imu"][inner] - truth.left[inner]).max()
        < 0.15 * np.abs(before - truth.left)[inner].max()
    )
    assert len(warnings) == 1
    assert "behind the IMU" in warnings[0]
    # no IMU orientation: nothing to estimate with, the kinematics as they were
    out, warnings = _without_tf_lag(extra, stamps, (), acc, None, feet)
    assert out["left_in_imu"] is kin.left
    assert "tf_lag" not in out
    assert warnings == []


def test_the_summarys_tf_lag_is_the_lag_found_or_none() -> None:
    stamps, acc, quat, kin, load = _walk(0.008)
    lag = estimate_lag(stamps, (), acc, quat, None, kin, load)
    assert lag.report() == {"estimate_ms": lag.lag_s * 1e3, "correlation": lag.correlation, "applied": True}
    assert estimate_lag(stamps[:10], (), acc[:10], quat[:10], None, kin, load).report() is None


def _rocking_walk(lag_s: float, seed: int = 0) -> tuple[np.ndarray, ...]:
    """(stamps, specific force, quaternion, gyro, kinematics, load) of an IMU 0.85 m above a foot that
    holds still, swaying and rocking (roll and pitch, quicker at touch-downs) as a biped's base does,
    the TF's rows `lag_s` ahead of the IMU's. The rocking puts much of the foot's motion relative to the
    IMU into ω × r: leg odometry's −R(ω × r + ṙ) takes that share on the gyro's clock, not the TF's."""
    rng = np.random.default_rng(seed)
    t = np.arange(12_000) * T
    sway = [(0.04, 0.55), (0.01, 1.7), (0.002, 4.5), (0.0008, 9.0)]  # (m or rad, Hz)
    rock = [(0.05, 0.55), (0.02, 1.7), (0.01, 4.5), (0.004, 9.0)]
    phase = rng.uniform(0, 2 * np.pi, (len(sway) + len(rock), 2))

    def wave(tt: np.ndarray, parts: list[tuple[float, float]], ph: np.ndarray, order: int) -> np.ndarray:
        out = np.zeros((len(tt), 2))
        for (amp, hz), p in zip(parts, ph, strict=True):
            w = 2 * np.pi * hz
            out += amp * w**order * np.sin(w * tt[:, None] + p + order * np.pi / 2)
        return out

    def turn(tt: np.ndarray) -> np.ndarray:  # R = Ry(pitch) Rx(roll): the IMU's axes in the world
        roll, pitch = wave(tt, rock, phase[len(sway) :], 0).T
        cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
        return np.stack([np.stack([cp, sp * sr, sp * cr], -1), np.stack([0 * cr, cr, -sr], -1),
                         np.stack([-sp, cp * sr, cp * cr], -1)], -2)  # fmt: skip

    def foot_in_imu(tt: np.ndarray) -> np.ndarray:
        base = np.column_stack([wave(tt, sway, phase[: len(sway)], 0), np.full(len(tt), 0.85)])
        return np.einsum("nji,nj->ni", turn(tt), np.array([0.0, 0.1, 0.0]) - base)

    d = 1e-5  # s: the derivatives by central differences of the exact motion
    R = turn(t)
    spin = np.einsum("nji,njk->nik", R, (turn(t + d) - turn(t - d)) / (2 * d))  # Rᵀ Ṙ = [ω]×
    gyro = np.column_stack([spin[:, 2, 1], spin[:, 0, 2], spin[:, 1, 0]])
    world = np.column_stack([wave(t, sway, phase[: len(sway)], 2), np.zeros(len(t))]) + G
    acc = np.einsum("nji,nj->ni", R, world) + rng.normal(0, 0.02, (len(t), 3))
    w = np.sqrt(1 + R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]) / 2
    quat = np.column_stack([w, (R[:, 2, 1] - R[:, 1, 2]) / (4 * w), (R[:, 0, 2] - R[:, 2, 0]) / (4 * w),
                            (R[:, 1, 0] - R[:, 0, 1]) / (4 * w)])  # fmt: skip
    ahead = t + lag_s
    r = foot_in_imu(ahead)
    rate = (foot_in_imu(ahead + d) - foot_in_imu(ahead - d)) / (2 * d)
    kin = Kinematics(r, r + np.array([0, -0.2, 0]), rate, rate.copy(), "b", 5_000_000)
    load = (np.full(len(t), 600.0), np.zeros(len(t)))
    stamps = (np.arange(len(t)) * 1_000_000).astype(np.int64)
    return stamps, acc, quat, gyro, kin, load


@pytest.mark.parametrize("lag_ms", [8.0, -5.0, 0.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_a_rocking_base_does_not_pull_the_lag_towards_the_gyros_clock(lag_ms: float, seed: int) -> None:
    """The ω × r share of the foot's motion is compared on the IMU's side, with the IMU's clock: the
    lag is the TF's alone (leg odometry's mixed clocks read 8 ms as 23-25 ms here)."""
    stamps, acc, quat, gyro, kin, load = _rocking_walk(lag_ms / 1e3, seed)
    lag = estimate_lag(stamps, (), acc, quat, gyro, kin, load)
    assert lag.lag_s * 1e3 == pytest.approx(lag_ms, abs=0.5)
    assert lag.applied == (lag_ms != 0.0)
    assert lag.correlation > 0.95


@pytest.mark.parametrize("lag_ms", [8.0, 0.0])
def test_a_stance_foot_that_slides_does_not_move_the_lag(lag_ms: float) -> None:
    """Once a chunk the standing foot skids forward (0.8 m/s at its peak, 0.3 s): leg odometry there
    is not the IMU's motion, those rows are left out and the lag is the still foot's."""
    stamps, acc, quat, kin, load = _walk(lag_ms / 1e3)
    ahead = np.arange(len(stamps)) * T + lag_ms / 1e3  # the slide on the TF's rows, as the rest
    phase = np.mod(ahead - 0.7, 2.0)
    speed = np.zeros((len(stamps), 3))
    speed[:, 0] = np.where(phase < 0.3, 0.8 * np.sin(np.pi * phase / 0.3) ** 2, 0.0)
    slid = Kinematics(kin.left + np.cumsum(speed, axis=0) * T, kin.right, kin.left_rate + speed,
                      kin.right_rate, kin.frames, kin.tf_period_ns)  # fmt: skip
    lag = estimate_lag(stamps, (), acc, quat, None, slid, load)
    assert lag.lag_s * 1e3 == pytest.approx(lag_ms, abs=0.5)
    assert lag.applied == (lag_ms != 0.0)


@pytest.mark.parametrize("lag_ms", [8.0, 0.0])
def test_a_stance_foot_dragged_slowly_by_the_base_does_not_move_the_lag(lag_ms: float) -> None:
    """Once a chunk, for 0.3 s, the standing foot is dragged along by half the base's quick motion
    20 ms late (7 cm/s at most, under SLIDE_SPEED): those rows part from the log's own level by far
    more than its sensors do, are left out, and the lag is the still foot's (with only SLIDE_SPEED as
    the limit: 9.5 ms for 8, 1.5 ms for none)."""
    stamps, acc, quat, kin, load = _walk(lag_ms / 1e3)
    n, late = len(stamps), 20
    base = -kin.left_rate  # the base's velocity on the TF's rows, its quick part: smoothed, high-passed

    def mean(x: np.ndarray, rows: int) -> np.ndarray:
        return np.column_stack([np.convolve(c, np.ones(rows) / rows, "same") for c in x.T])

    quick = mean(base, 21)
    quick -= mean(quick, 301)
    drag = np.zeros((n, 3))
    drag[late:, :2] = 0.5 * quick[:-late, :2]
    phase = np.mod(np.arange(n) * T + lag_ms / 1e3 - 0.7, 2.0)
    speed = np.where((phase < 0.3)[:, None], drag, 0.0)
    assert 0.03 < np.abs(speed).max() < 0.1
    slid = Kinematics(kin.left + np.cumsum(speed, axis=0) * T, kin.right, kin.left_rate + speed,
                      kin.right_rate, kin.frames, kin.tf_period_ns)  # fmt: skip
    lag = estimate_lag(stamps, (), acc, quat, None, slid, load)
    assert lag.lag_s * 1e3 == pytest.approx(lag_ms, abs=0.2)
    assert lag.applied == (lag_ms != 0.0)


@pytest.mark.parametrize("rows", [2.5, -1.0, 0.3, -40.7, 0.0])
def test_the_shift_column_by_column_is_the_rows_blend_s_bits(rows: float) -> None:
    """shifted blends each column on its own: the bits of the (N, d) rows' x[i0] (1 − f) + x[i1] f."""
    x = np.random.default_rng(9).normal(size=(3000, 3))
    src = np.clip(np.arange(len(x)) - rows, 0, len(x) - 1)
    i0 = np.floor(src).astype(np.int64)
    i1 = np.minimum(i0 + 1, len(x) - 1)
    f = (src - i0)[:, None]
    want = x[i0] * (1 - f) + x[i1] * f
    assert np.array_equal(shifted(x, rows).view(np.uint64), want.view(np.uint64))
