"""analyze_signals end to end on a LIPM gait: no slip where there is none, slips on the right leg and
axis, heading invariance of α, segments, warnings and refusals."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from core_gait import MASS, ZC, gait, with_slip

from vsfs_cli.core.pipeline import analyze_signals
from vsfs_cli.errors import ConfigError, InputError
from vsfs_cli.model.params import DetectParams, FilterParams, RobotParams
from vsfs_cli.model.signals import DOUBLE, LEFT, RIGHT

ROBOT = RobotParams(MASS, ZC)


@pytest.fixture(scope="module")
def walk():
    return gait(duration=8.0, stand=1.0, acc_noise=0.01)


def test_clean_gait_has_no_slip(walk) -> None:
    an = analyze_signals(walk.sig, ROBOT, FilterParams(), DetectParams())
    e = an.estimate
    assert an.events == ()
    assert len(e.stamp_ns) == len(walk.sig)
    assert e.com.shape == (len(walk.sig), 2)
    assert np.max(np.abs(e.com - walk.com)[walk.t > 3]) < 0.005  # ĉ tracks the true CoM
    assert np.max(np.abs(e.slip_left)) < 15
    assert np.max(np.abs(e.slip_right)) < 15
    assert np.median(np.hypot(*e.slip_left[e.contact[:, 0]].T)) < 0.5
    # detected contact differs from the truth only at touch-down, while F_z is still below contact_on
    assert np.mean(e.contact != walk.contact) < 0.02
    assert {DOUBLE, LEFT, RIGHT} <= set(np.unique(e.phase))


@pytest.mark.parametrize(
    ("leg", "force", "axis"), [("left", (40.0, 0.0), 0), ("left", (0.0, -35.0), 1), ("right", (30.0, 0.0), 0)]
)
def test_injected_slip_found_on_its_leg_and_axis(walk, leg, force, axis) -> None:
    # t = 4.2–4.4 s: single support on the left (step 6) — pick a right step for the right leg
    t0 = 4.2 if leg == "left" else 4.7
    g = with_slip(walk, leg, t0, t0 + 0.2, force)
    an = analyze_signals(g.sig, ROBOT, FilterParams(), DetectParams())
    assert [e.leg for e in an.events] == [leg]
    ev = an.events[0]
    assert abs((ev.start_ns - g.sig.stamp_ns[0]) / 1e9 - t0) < 0.01
    assert abs(ev.duration_s - 0.2) < 0.01
    assert abs(ev.peak_n - np.hypot(*force)) < 3
    e = an.estimate
    slip = e.slip_left if leg == "left" else e.slip_right
    other = e.slip_right if leg == "left" else e.slip_left
    sel = (g.t > t0 + 0.02) & (g.t < t0 + 0.18)
    # measured less than applied ⇒ positive slip along that axis, of the injected size; not on the other axis
    np.testing.assert_allclose(slip[sel, axis].mean(), force[axis], atol=2.0)
    assert np.max(np.abs(slip[sel, 1 - axis])) < 3
    assert np.max(np.abs(other[sel])) < 3  # nothing on the other leg
    assert e.slipping[sel, 0 if leg == "left" else 1].all()


def test_alpha_split_is_heading_invariant() -> None:
    params = DetectParams(split="alpha")
    a0 = analyze_signals(gait(duration=6.0).sig, ROBOT, FilterParams(), params)
    g30 = gait(duration=6.0, yaw=np.radians(30))
    a30 = analyze_signals(g30.sig, ROBOT, FilterParams(), params)
    np.testing.assert_allclose(a30.estimate.alpha, a0.estimate.alpha, atol=1e-6)
    assert a30.c_ymax == pytest.approx(a0.c_ymax, rel=1e-6)
    # and α means something: positive (left) in left single support, negative in right
    e = a0.estimate
    assert np.mean(e.alpha[e.phase == LEFT] > 0) > 0.9
    assert np.mean(e.alpha[e.phase == RIGHT] < 0) > 0.9
    # given c_ymax is used as is
    given = analyze_signals(gait(duration=6.0).sig, replace(ROBOT, c_ymax=0.5), FilterParams(), params)
    assert given.c_ymax == 0.5
    assert np.max(np.abs(given.estimate.alpha)) < 0.2


def test_segments_restart_the_filter() -> None:
    g = gait(duration=4.0)
    sig = replace(g.sig, segments=((0, 2000), (2000, 4000)))
    an = analyze_signals(sig, ROBOT, FilterParams(bias_lock=False), DetectParams())
    whole = analyze_signals(g.sig, ROBOT, FilterParams(bias_lock=False), DetectParams())
    np.testing.assert_array_equal(an.estimate.com_vel[2000], 0.0)  # x0: at rest, again
    assert np.any(whole.estimate.com_vel[2000] != 0.0)
    np.testing.assert_allclose(an.estimate.com_vel[:2000], whole.estimate.com_vel[:2000])


def test_missing_orientation_warns(walk) -> None:
    an = analyze_signals(replace(walk.sig, imu_quat=None), ROBOT, FilterParams(), DetectParams())
    assert "no orientation: IMU frame taken as world-aligned" in an.warnings
    assert an.events == ()  # yaw 0, no tilt: the same inputs


def test_refuses_bad_input_and_parameters(walk) -> None:
    acc = walk.sig.imu_acc.copy()
    acc[5, 1] = np.nan
    with pytest.raises(InputError, match="imu_acc"):
        analyze_signals(replace(walk.sig, imu_acc=acc), ROBOT, FilterParams(), DetectParams())
    with pytest.raises(InputError, match="shape"):
        analyze_signals(replace(walk.sig, zmp=walk.sig.zmp[:-1]), ROBOT, FilterParams(), DetectParams())
    # the parameters are checked before the core (which trusts them): by config/rules.py and Options
    from vsfs_cli.config.options import Options
    from vsfs_cli.config.rules import check_filter

    with pytest.raises(ConfigError):
        check_filter(FilterParams(tau1=0.01, tau2=0.05), "vsfs.toml")
    with pytest.raises(ConfigError):
        Options(mass=0.0)


def test_tiny_segments_and_a_single_row() -> None:
    g = gait(duration=0.5)
    sig = replace(g.sig, segments=((0, 1), (1, 3), (3, 500)))
    an = analyze_signals(sig, ROBOT, FilterParams(), DetectParams())
    assert an.estimate.com.shape == (500, 2)
    assert np.isfinite(an.estimate.com).all()
    assert np.isfinite(an.estimate.slip_left).all()
    assert any("bias lock skipped" in w for w in an.warnings)  # the first segment is one row long
    one = replace(
        g.sig,
        **{
            k: getattr(g.sig, k)[:1]
            for k in ("stamp_ns", "imu_acc", "imu_quat", "left_force", "right_force", "zmp")
        },
    )
    assert len(analyze_signals(one, ROBOT, FilterParams(), DetectParams(split="alpha")).estimate.alpha) == 1
