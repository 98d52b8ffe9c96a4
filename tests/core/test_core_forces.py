"""Force splits, α, c_ymax recording, slip force (eq. 15)."""

from __future__ import annotations

import numpy as np

from vsfs_cli.core.forces import alpha, applied_forces, recorded_c_ymax, shares_alpha, shares_fz, slip_force

BOTH, LEFT_ONLY, RIGHT_ONLY, NONE = (True, True), (True, False), (False, True), (False, False)


def test_fz_split_known_values_and_contact() -> None:
    contact = np.array([BOTH, BOTH, LEFT_ONLY, RIGHT_ONLY, NONE])
    fz_l = np.array([300.0, 100.0, 500.0, 40.0, 0.0])
    fz_r = np.array([100.0, 300.0, 30.0, 500.0, 0.0])  # row 2: right barely loaded but out of contact
    share = shares_fz(contact, fz_l, fz_r)
    np.testing.assert_allclose(share, [[0.75, 0.25], [0.25, 0.75], [1, 0], [0, 1], [0, 0]])


def test_alpha_known_values_sign_and_clip() -> None:
    c_lat = np.array([0.0, 0.02, -0.01, 0.08, -0.5])
    a = alpha(c_lat, 0.04)
    np.testing.assert_allclose(a, [0.0, 0.5, -0.25, 1.0, -1.0])
    share = shares_alpha(np.array([BOTH] * 5), a)
    np.testing.assert_allclose(share[:, 0], 0.5 * (1 + a))  # F̂_L = ½(1 + α) m c̈
    np.testing.assert_allclose(share[:, 1], 0.5 * (1 - a))
    assert share[1, 0] > share[1, 1]  # α > 0 (CoM to the left, +y) ⇒ F_L > F_R
    # out of contact: nothing; the other leg takes all, whatever α says
    share = shares_alpha(np.array([LEFT_ONLY, RIGHT_ONLY, NONE]), np.array([-0.9, 0.9, 0.3]))
    np.testing.assert_allclose(share, [[1, 0], [0, 1], [0, 0]])


def test_c_ymax_recorded_at_single_support_starts() -> None:
    c_lat = np.array([0.01, 0.02, -0.03, 0.0, 0.05, 0.0])
    starts = np.array([2, 4])
    np.testing.assert_allclose(recorded_c_ymax(c_lat, starts), [0.03, 0.03, 0.03, 0.03, 0.05, 0.05])
    assert recorded_c_ymax(c_lat, np.array([], dtype=np.intp)) is None


def test_applied_and_slip_force_signs_and_axes() -> None:
    share = np.array([[0.75, 0.25], [1.0, 0.0]])
    acc = np.array([[1.0, -2.0], [0.5, 0.0]])
    est_l, est_r = applied_forces(share, 60.0, acc)
    np.testing.assert_allclose(est_l, [[45.0, -90.0], [30.0, 0.0]])
    np.testing.assert_allclose(est_r, [[15.0, -30.0], [0.0, 0.0]])
    # the ground gives 10 N less along +x than the motion needs: positive slip along x, none along y
    meas_l = np.column_stack([est_l[:, 0] - 10.0, est_l[:, 1], [400.0, 500.0]])
    slip = slip_force(est_l, meas_l, np.array([True, True]))
    np.testing.assert_allclose(slip, [[10.0, 0.0], [10.0, 0.0]], atol=1e-12)
    # the same along y
    meas_y = np.column_stack([est_l[:, 0], est_l[:, 1] - 7.0, [400.0, 500.0]])
    np.testing.assert_allclose(
        slip_force(est_l, meas_y, np.array([True, True])), [[0, 7.0], [0, 7.0]], atol=1e-12
    )
    # out of contact: zero; inertial force adds (eq. 15)
    np.testing.assert_array_equal(slip_force(est_l, meas_l, np.array([False, False])), 0.0)
    inertial = np.array([[1.0, 2.0], [0.0, 0.0]])
    np.testing.assert_allclose(
        slip_force(est_l, meas_l, np.array([True, True]), inertial), [[11.0, 2.0], [10.0, 0.0]], atol=1e-12
    )


def test_shares_fz_equals_the_two_column_form() -> None:
    """shares_fz works leg by leg; the (N, 2) form it replaced must give bit-identical shares,
    including flight, one leg, both legs, negative F_z and the even split."""
    rng = np.random.default_rng(21)
    n = 5000
    left, right = rng.normal(300, 400, n), rng.normal(300, 400, n)
    left[:50] = right[:50] = -1.0  # both in contact with F_z <= 0: the even split
    contact = rng.random((n, 2)) < 0.7
    contact[:50] = True
    fz = np.column_stack([left, right]).clip(min=0.0) * contact
    total = fz.sum(axis=1, keepdims=True)
    want = np.divide(fz, total, out=np.zeros_like(fz), where=total > 0)
    want[contact.all(axis=1) & (total[:, 0] <= 0)] = 0.5
    got = shares_fz(contact, left, right)
    np.testing.assert_array_equal(got, want)
    assert np.any(got == 0.5)
    assert np.any((got > 0) & (got < 1) & (got != 0.5))
