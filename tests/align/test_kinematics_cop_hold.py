"""A lightly loaded foot's CoP (kinematics._held_from_load): the foot's own inertia is in the ankle
wrench, so at a touch-down the CoP read from it is centimetres off the heel the foot lands on. Such
rows take the CoP of the nearest well-loaded row, and the contact point's velocity is then the heel's.
Synthetic: a foot that lands on its heel, sliding at 0.3 m/s while it rotates down onto its sole."""

from __future__ import annotations

import numpy as np

from vsfs_cli.align.kinematics import Wrench, _contact_offset, _material_point, _trusted_load
from vsfs_cli.model.rotation import rotate

N, T, LAND = 200, 0.001, 60  # rows, s, the touch-down's row
STAMPS = 10**18 + np.arange(N, dtype=np.int64) * 1_000_000
D = 0.04  # the sole below the foot frame
HEEL = np.array([-0.10, 0.02, -D])  # where the foot lands, in the foot frame
FOOT_MASS, FOOT_COM = 1.2, np.array([0.03, 0.0, -0.02])  # below the sensor
GRAVITY = np.array([0.0, 0.0, -9.81])
SLIDE, PITCH_RATE = 0.3, -3.0  # m/s along x; rad/s about y (the toe coming down)
HOLD_NS = 20_000_000  # the README's 20 ms: how far a well-loaded row's CoP is carried


def _landing() -> tuple[np.ndarray, np.ndarray]:
    """The ankle wrench in the foot frame (N, 3) each: the ground's force at the heel (a braking 0.3 of
    F_z, F_z rising to 600 N over ~12 ms) plus the foot's inertia below the sensor. The foot decelerates
    hard at the impact (60 m/s² up, 30 back, decaying over 8 ms); in swing it only brakes gently."""
    k = np.arange(N)
    after = np.clip(k - LAND, 0, None)
    on = k >= LAND
    fz = np.where(on, 600.0 * (1.0 - np.exp(-after / 12.0)), 0.0)
    ground = np.column_stack([-0.3 * fz, np.zeros(N), fz])
    decay = np.where(on, np.exp(-after / 8.0), 0.0)
    acc = np.column_stack([-8.0 - 30.0 * decay, np.zeros(N), 60.0 * decay])
    inertia = FOOT_MASS * (GRAVITY - acc)  # what the foot adds to the sensor's reading
    force = ground + inertia
    torque = np.cross(HEEL, ground) + np.cross(FOOT_COM, inertia)
    return force, torque


def _level(force: np.ndarray) -> float:
    """The level kinematics trusts a CoP from, as _trusted_load gives it for a wrench in the foot frame."""
    return float(_trusted_load(None, "base_link", "l_sole", Wrench(force, None, "l_sole"), STAMPS[:1]))  # type: ignore[arg-type]


def _offsets() -> tuple[np.ndarray, np.ndarray]:
    """The CoP as kinematics places it (held) and as the raw wrench alone gives it."""
    force, torque = _landing()
    LEVEL = _level(force)  # half the stance median F_z: 0.5 * 600 N here
    assert 250 < LEVEL < 310
    # the wrench is in the foot frame itself: no tree lookup, no IMU orientation needed
    unused = lambda: np.zeros((N, 4))  # noqa: E731  (the foot's turn: only a world wrench asks for it)
    held = _contact_offset(None, "base_link", "l_sole", Wrench(force, torque, "l_sole"), unused,  # type: ignore[arg-type]
                           None, D, STAMPS, trusted_n=LEVEL)  # fmt: skip
    ok = force[:, 2] > 10.0
    safe = np.where(ok, force[:, 2], 1.0)
    raw = np.column_stack([np.where(ok, (-torque[:, 1] - D * force[:, 0]) / safe, 0.0),
                           np.where(ok, (torque[:, 0] - D * force[:, 1]) / safe, 0.0)])  # fmt: skip
    return held, raw


def test_a_landing_foot_has_its_cop_on_the_heel_from_its_first_loaded_row() -> None:
    held, raw = _offsets()
    force, _ = _landing()
    loaded = force[:, 2] > 10.0
    landing = loaded & (np.arange(N) >= LAND) & (np.arange(N) < LAND + 40)
    off_raw = np.hypot(*(raw[landing] - HEEL[:2]).T)
    off_held = np.hypot(*(held[landing, :2] - HEEL[:2]).T)
    assert off_raw.max() > 0.1  # the wrench alone: a foot's length off at the first loaded rows
    # held from the first row at half the stance load, itself off by the inertia over that load
    assert off_held.max() < 0.016
    np.testing.assert_allclose(held[:, 2], -D)


def test_a_swing_far_from_any_load_keeps_the_point_below_the_frame() -> None:
    held, _ = _offsets()
    far = STAMPS[LAND] - HOLD_NS - 5_000_000 > STAMPS  # more than the hold before the landing
    np.testing.assert_allclose(held[far], np.tile([0.0, 0.0, -D], (int(far.sum()), 1)))


def test_the_contact_point_velocity_at_the_touch_down_is_the_heel_slide() -> None:
    """The foot slides on its heel at SLIDE and pitches about it: the heel's material velocity is the
    slide; a point off the heel adds the pitch rate times that lever: 4.5 cm/s at the held CoP's
    15 mm, 0.1-1.2 m/s at the raw CoP's first loaded rows."""
    held, raw = _offsets()
    t = np.arange(N) * T
    theta = 0.3 + PITCH_RATE * t
    q = np.column_stack([np.cos(theta / 2), np.zeros(N), np.sin(theta / 2), np.zeros(N)])
    heel_world = np.column_stack([SLIDE * t, np.zeros(N), np.zeros(N)])
    p = heel_world - rotate(q, np.tile(HEEL, (N, 1)))  # the foot frame turning about its heel
    rows = slice(LAND, LAND + 15)  # the touch-down: where a landing slides fastest
    _, v_held = _material_point(p, q, held, 5, T)
    raw3 = np.column_stack([raw, np.full(N, -D)])
    _, v_raw = _material_point(p, q, raw3, 5, T)
    err_held = np.hypot(v_held[rows, 0] - SLIDE, v_held[rows, 2])
    err_raw = np.hypot(v_raw[rows, 0] - SLIDE, v_raw[rows, 2])
    assert err_held.max() < 0.05
    assert err_raw.max() > 0.5
    assert (err_raw[:7] > 1.5 * err_held[:7]).all()  # the touch-down's first rows
