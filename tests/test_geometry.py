"""Arc coordinates (3.8)-(3.12), the bounded b1 and b2*a of Lemma 3.2, frame changes (4.2)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nonholo_ctrl import geometry as geo

coord = st.floats(-5, 5, allow_nan=False)
angle = st.floats(-10, 10, allow_nan=False)


def test_sgn_convention_3_9():
    assert geo.sgn(1.0, 0.0) == 1 and geo.sgn(-1.0, 0.0) == -1
    assert geo.sgn(0.0, -1.0) == 1 and geo.sgn(0.0, 1.0) == -1 and geo.sgn(0.0, 0.0) == -1


def test_theta_d_on_axes_and_origin():
    assert geo.theta_d(0.0, 0.0) == 0.0
    assert geo.theta_d(0.0, 1.0) == -np.pi and geo.theta_d(0.0, -1.0) == -np.pi
    assert geo.theta_d(1.0, 1.0) == pytest.approx(np.pi / 2)
    assert geo.theta_d(-1.0, 1.0) == pytest.approx(-np.pi / 2)
    # tangent of the circle through the origin centred on the y-axis: (x, y) = (r sin phi, r (1 - cos phi))
    phi = np.linspace(-3.0, 3.0, 13)
    x, y = 2.0 * np.sin(phi), 2.0 * (1 - np.cos(phi))
    np.testing.assert_allclose(geo.theta_d(x, y), phi, atol=1e-12)
    np.testing.assert_allclose(geo.arc_length(x, y), 2.0 * phi, atol=1e-12)


@given(coord, coord, angle)
def test_ranges_and_lemma_3_1_bounds(x, y, th):
    a, alpha, th_d = geo.arc_coordinates([x, y, th])
    assert -np.pi <= th_d < np.pi and -np.pi <= alpha < np.pi
    r = np.hypot(x, y)
    assert r * (1 - 1e-12) <= abs(a) <= np.pi / 2 * r * (1 + 1e-12)
    assert np.sign(a) == geo.sgn(x, y) or a == 0.0


def test_a_squared_continuous_across_y_axis():
    y = np.linspace(-2, 2, 9)
    y = y[y != 0]
    left, right, on = geo.arc_length(-1e-12, y), geo.arc_length(1e-12, y), geo.arc_length(0.0, y)
    np.testing.assert_allclose(left**2, right**2, rtol=1e-9)
    np.testing.assert_allclose(on**2, right**2, rtol=1e-9)
    np.testing.assert_allclose(np.abs(on), np.pi / 2 * np.abs(y), rtol=1e-12)


@settings(max_examples=300)
@given(st.floats(-1.5707, 1.5707), st.floats(-np.pi, np.pi))
def test_b1_bounds_lemma_3_2(h, alpha):
    b1 = geo.b1(alpha, h)
    lo = np.cos(alpha) - np.pi / 2 * abs(np.sin(alpha))
    hi = np.cos(alpha) + np.pi / 2 * abs(np.sin(alpha))
    assert lo - 1e-12 <= b1 <= hi + 1e-12
    assert abs(b1 - 1) <= (1 + np.pi / 2) * abs(alpha) + 1e-12
    assert abs(b1) <= geo.B1_MAX + 1e-12


@settings(max_examples=300)
@given(coord.filter(lambda v: abs(v) > 1e-3), coord.filter(lambda v: abs(v) > 1e-3), angle)
def test_bounded_forms_equal_printed_formulas(x, y, th):
    """b1 of (3.18) and b2 of (3.19) with beta = y/x agree with the bounded forms away from x = 0."""
    beta = y / x
    a, alpha, th_d = geo.arc_coordinates([x, y, th])
    b1_printed = np.cos(th) * (th_d / beta - 1) + np.sin(th) * (th_d / 2 * (1 - 1 / beta**2) + 1 / beta)
    b2_printed = np.cos(th) * 2 * beta / ((1 + beta**2) * x) - np.sin(th) * 2 / ((1 + beta**2) * x)
    h = geo.half_theta_d(x, y)
    assert geo.b1(alpha, h) == pytest.approx(b1_printed, rel=1e-7, abs=1e-7)
    assert geo.b2a(th, h) == pytest.approx(b2_printed * a, rel=1e-7, abs=1e-7)
    assert geo.b2([x, y, th]) == pytest.approx(b2_printed, rel=1e-7, abs=1e-7)
    assert abs(geo.b2a(th, h)) <= geo.B2A_MAX + 1e-12


def test_jacobian_3_16_by_finite_differences():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform([0.2, -2, -3], [2, 2, 3])
        x, y, _ = q
        beta = y / x
        th_d = geo.theta_d(x, y)
        J = np.array([[th_d / beta - 1, th_d / 2 * (1 - 1 / beta**2) + 1 / beta, 0],
                      [2 * beta / ((1 + beta**2) * x), -2 / ((1 + beta**2) * x), 1]])
        eps = 1e-6
        num = np.empty((2, 3))
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = eps
            zp, zm = geo.arc_coordinates(q + dq), geo.arc_coordinates(q - dq)
            num[0, j] = (zp.a - zm.a) / (2 * eps)
            num[1, j] = geo.wrap_angle(zp.alpha - zm.alpha) / (2 * eps)
        np.testing.assert_allclose(num, J, atol=1e-6)


def test_b_series_branch_matches_exact():
    h = np.array([0.0999999, 0.1000001, -0.0999999, -0.1000001])
    np.testing.assert_allclose(geo.big_b(h[0]), geo.big_b(h[1]), rtol=1e-5)
    assert geo.big_b(0.0) == 0.0
    assert geo.big_b(np.pi / 2) == pytest.approx(-np.pi / 2)


def test_goal_frame_round_trip():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(50, 3))
    goal = rng.normal(size=(50, 3))
    np.testing.assert_allclose(geo.from_goal_frame(geo.to_goal_frame(q, goal), goal), q, atol=1e-12)
    T = geo.rotation(goal[:, 2])
    np.testing.assert_allclose(np.einsum("nij,nj->ni", T, q - goal), geo.to_goal_frame(q, goal), atol=1e-12)


def test_wrap_angle_half_open():
    assert geo.wrap_angle(np.pi) == -np.pi
    assert geo.wrap_angle(-1e-20) < np.pi
    w = geo.wrap_angle(np.linspace(-20, 20, 1001))
    assert np.all((w >= -np.pi) & (w < np.pi))


def test_bad_input_named():
    with pytest.raises(ValueError, match="q"):
        geo.arc_coordinates([np.nan, 0, 0])
    with pytest.raises(ValueError, match="goal"):
        geo.arc_coordinates([0, 0, 0], goal=[0, 0])
