"""The imperfect sensors of the physics bench (sim/physics/sensors.py): each model on its own, then
wired into the log's channels on a synthetic recording (no MuJoCo), and the imperfect_* scenarios as
sensor-only copies of their parents (the same walk; -m slow runs both walks to compare them)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vsfs_cli.sim.physics import sensors
from vsfs_cli.sim.physics.channels import Grid, LogSpec, build_channels
from vsfs_cli.sim.physics.model import JOINTS, PREFIX
from vsfs_cli.sim.physics.run import Record
from vsfs_cli.sim.physics.scenarios import load_scenarios
from vsfs_cli.sim.physics.spec import SENSOR_FIELDS, Scenario

NAMES = tuple(f"{p}{j}" for p in PREFIX.values() for j in JOINTS)


def test_quantization_steps_by_two_pi_over_two_to_the_bits() -> None:
    angle = np.random.default_rng(0).uniform(-2.0, 2.0, 5000)
    step = 2 * math.pi / 2**14
    q = sensors.quantize(angle, 14)
    assert np.allclose(q / step, np.round(q / step), atol=1e-9)  # on the steps
    assert np.abs(q - angle).max() <= step / 2 + 1e-12  # the nearest one
    assert np.abs(q - angle).max() > 0.45 * step  # and not finer
    assert np.array_equal(sensors.quantize(angle, 0), angle)


def test_backlash_holds_within_its_dead_band_and_follows_beyond_it() -> None:
    width = math.radians(0.2)
    t = np.linspace(0.0, 2.0, 2001)
    angle = 0.01 * np.sin(2 * np.pi * t)  # turns back at t = 0.25, 0.75, ...
    out = sensors.backlash(angle, width)
    gap = out - angle
    assert np.abs(gap).max() <= width / 2 + 1e-15  # never more than half the play apart
    # while the input rises (t in 0.75..1.25) the output trails it by exactly half the play...
    rising = (t > 0.95) & (t < 1.2)  # from t ≈ 0.89 the input has crossed the band it turned in
    assert np.allclose(gap[rising], -width / 2, atol=1e-12)
    # ...and after the turn at t = 1.25 it holds until the input has come back across the whole band
    turn = int(np.argmax(angle[1000:1500])) + 1000
    after = slice(turn, 1700)
    back = angle[turn] - angle[after]
    held = out[after] == out[turn]
    assert held[back <= width - 1e-12].all()
    assert not held[back > width + 1e-12].any()
    assert np.array_equal(sensors.backlash(angle, 0.0), angle)


def _spec(**kw: object) -> LogSpec:
    base = LogSpec(mass=60.0, com_height=0.7, imu_noise=0.0, gyro_noise=0.0, force_noise=0.0,
                   imu_bias=(0.0, 0.0, 0.0), heading_deg=0.0, seed=3, publish_zmp=True)  # fmt: skip
    return dataclasses.replace(base, **kw)  # type: ignore[arg-type]


def test_tf_clock_keeps_its_rate_and_order_with_the_jitter_asked_for() -> None:
    spec = _spec()
    grid = Grid(spec.start_ns + np.arange(60_000, dtype=np.int64) * 1_000_000)  # 60 s
    for rate, jitter_ms in ((100.0, 2.0), (200.0, 2.0)):
        rng = np.random.default_rng(1)
        header, log, instant = sensors.tf_clock(spec, grid, rate, round(jitter_ms * 1e6), 8_000_000, rng)
        period = 1e9 / rate
        assert np.all(np.diff(instant) > 0)  # the clip keeps the messages in order
        assert np.all(log >= instant)
        assert np.array_equal(instant - header, np.full(len(header), 8_000_000))  # 8 ms behind
        dev = (instant - instant[0]) - np.arange(len(instant)) * period  # one message a period
        dev -= dev.mean()
        assert abs(np.mean(np.diff(instant)) - period) < 0.001 * period
        cap = sensors.JITTER_CAP * period
        assert np.abs(dev).max() <= cap + 1e5
        # a normal of std 2 ms clipped at the cap: 1.96 ms at 100 Hz (4.5 ms cap), 1.54 ms at 200 Hz
        assert dev.std() == pytest.approx(_clipped_std(jitter_ms * 1e6, cap), rel=0.04), rate


def _clipped_std(sigma: float, cap: float) -> float:
    a = cap / sigma
    pdf = math.exp(-a * a / 2) / math.sqrt(2 * math.pi)
    tail = 0.5 * math.erfc(a / math.sqrt(2))
    return sigma * math.sqrt(math.erf(a / math.sqrt(2)) - 2 * a * pdf + 2 * a * a * tail)


def test_ft_drift_grows_at_its_rate() -> None:
    t = np.linspace(0.0, 120.0, 1201)
    d = sensors.drift(t, 5.0, np.random.default_rng(2))
    assert np.allclose(d[0], 0.0)
    slope = np.polyfit(t / 60.0, np.linalg.norm(d, axis=1), 1)[0]
    assert slope == pytest.approx(5.0, rel=1e-9)  # N per minute
    assert np.allclose(np.cross(d[10], d[-1]), 0.0, atol=1e-9)  # one direction
    assert not sensors.drift(t, 0.0, np.random.default_rng(2)).any()


def _record(n: int = 4000) -> Record:
    """A robot standing still, its knees bent (the feet then hang below the hips), 60 kg on two feet."""
    joints = np.zeros((n, 12))
    for j, name in enumerate(NAMES):
        joints[:, j] = {"hip_pitch": -0.3, "knee": 0.6, "ankle_pitch": -0.3}.get(name[2:], 0.0)
    joints += 0.02 * np.sin(np.linspace(0, 6 * np.pi, n))[:, None]  # swinging through the backlash
    pos, quat = sensors.foot_sites(joints, NAMES)
    unit = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    z3 = np.zeros((n, 3))
    force = np.zeros((2, n, 3))
    force[:, :, 2] = 294.0
    up = np.array([0.0, 0.0, 1.0])
    return Record(acc=z3 + 9.81 * up, gyro=z3.copy(), quat=unit, force=force, torque=np.zeros((2, n, 3)),
                  joints=joints, joint_vel=np.zeros((n, 12)), joint_effort=np.zeros((n, 12)), fk_pos=pos,
                  fk_quat=quat, base_pos=z3 + 0.69 * up, base_quat=unit.copy(), com=z3.copy(),
                  com_vel=z3.copy(), contact=np.ones((n, 2)), grf=force.copy(), cop=np.zeros((2, n, 3)),
                  point_vel=np.zeros((2, n, 3)), sole=np.zeros((2, n, 3)), push=z3.copy(), joint_names=NAMES,
                  com_height=0.7, mass=60.0)  # fmt: skip


def test_the_channels_carry_each_imperfection() -> None:
    rec = _record()
    clean, _, _ = build_channels(rec, _spec())
    spec = _spec(imu_rate=200.0, gyro_bias=(0.01, -0.01, 0.02), force_drift=60.0, tf_rate=100.0,
                 tf_offset_ns=8_000_000, encoder_bits=14, backlash_deg=0.2)  # fmt: skip
    bad, _, _ = build_channels(rec, spec)
    imu = bad["imu"]
    assert np.mean(np.diff(imu.header_ns)) == pytest.approx(5e6, abs=1e4)  # 200 Hz
    gyro = np.column_stack([imu.fields[k] for k in ("gx", "gy", "gz")])
    assert np.allclose(gyro.mean(axis=0), [0.01, -0.01, 0.02], atol=1e-4)
    ft = bad["left"]
    t = (ft.header_ns - ft.header_ns[0]) / 60e9
    f = np.column_stack([ft.fields[k] for k in ("fx", "fy", "fz")])
    f0 = np.column_stack([clean["left"].fields[k] for k in ("fx", "fy", "fz")])
    n = min(len(f), len(f0))
    assert np.polyfit(t[:n], np.linalg.norm(f[:n] - f0[:n], axis=1), 1)[0] == pytest.approx(60.0, rel=0.02)
    tf = bad["tf"]
    assert np.mean(np.diff(tf.header_ns)) == pytest.approx(1e7, abs=1e4)  # 100 Hz
    # the joint states are the encoders' readings: on 2π / 2^14 steps, and the feet's TF follows them
    js = bad["joint_states"]
    pos = np.column_stack([js.fields[f"position:{name}"] for name in NAMES])
    step = 2 * math.pi / 2**14
    assert np.allclose(pos / step, np.round(pos / step), atol=1e-9)
    assert not np.allclose(
        pos, np.column_stack([clean["joint_states"].fields[f"position:{nm}"] for nm in NAMES])
    )
    assert np.all(np.diff(tf.header_ns) > 0)


def _parent(name: str) -> str:
    return "patch_one" if name.endswith("_slip") else "clean"


IMPERFECT = [n for n in load_scenarios() if n.startswith("imperfect_")]


def test_every_imperfect_scenario_is_its_parents_walk_with_other_sensors() -> None:
    scenarios = load_scenarios()
    assert len(IMPERFECT) == 14
    for name in IMPERFECT:
        scn, parent = scenarios[name], scenarios[_parent(name)]
        assert scn.physics == parent.physics, name
        changed = {
            f.name for f in dataclasses.fields(Scenario) if getattr(scn, f.name) != getattr(parent, f.name)
        }
        assert changed - {"name", "description", "expect_slip"} <= SENSOR_FIELDS, name
        assert changed & SENSOR_FIELDS, name
        assert scn.expect_slip == parent.expect_slip


@pytest.mark.slow
def test_the_imperfect_scenarios_walk_exactly_their_parents_walk() -> None:
    """Both MuJoCo runs, uncached: the sensor keys do not reach the physics."""
    pytest.importorskip("mujoco")
    from vsfs_cli.sim.physics.run import simulate_walk

    scenarios = load_scenarios()
    for name in ("imperfect_all_slip", "imperfect_all_clean"):
        a, _ = simulate_walk(scenarios[name])
        b, _ = simulate_walk(scenarios[_parent(name)])
        for field in ("base_pos", "joints", "grf", "point_vel", "acc"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), (name, field)
