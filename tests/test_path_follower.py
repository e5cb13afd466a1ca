"""PathFollower of section 4.3 on the corridor of Figures 4.4-4.6: numbers from the thesis and its bounds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nonholo_ctrl import geometry as geo
from nonholo_ctrl.analysis import distance_to_polyline, nominal_path
from nonholo_ctrl.laws.path_follower import STOP, PathFollower
from nonholo_ctrl.laws.path_validation import (
    arc_lengths,
    split_segments,
    validate_sequence,
)
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.simulate import simulate

PI = np.pi
CORRIDOR = np.array([(1, 1, PI / 2), (1, 2, PI / 2), (2, 3, 0), (4, 3, 0), (5, 2, -PI / 2), (5, 1, -PI / 2)])
V = (0.0, 0.5, 0.5, 0.5, 0.5)
EPS = (0.001, 0.01, 0.01, 0.01, 0.01)
Q0 = (0.9, 0.9, 0.5)


def used_states(follower, result):
    """The controller state each sample's input was computed with (the recorded state is the one before it)."""
    last = follower.update(result.time[-1], result.controller_states[-1], result.measurements[-1])
    return np.concatenate([result.controller_states[1:], last[None]], axis=0)


@pytest.fixture(scope="module")
def corridor():
    follower = PathFollower(CORRIDOR, V, EPS, terminal_tolerance=0.0)
    result = simulate(Unicycle(), follower, Q0, 100.0, 0.005, method="euler")
    return follower, result, used_states(follower, result)


def test_corridor_arc_lengths():
    d = arc_lengths(CORRIDOR)
    np.testing.assert_allclose(d, [-1, -PI / 2, -2, -PI / 2, -1], atol=1e-9, rtol=0)
    assert np.allclose(PathFollower(CORRIDOR, V, EPS).arc_lengths, d, atol=0)


def test_terminal_constants_make_v_and_vdot_continuous():
    f = PathFollower(CORRIDOR, V, EPS, gamma=2.0)
    v, d, g = 0.5, -1.0, 2.0
    assert f.delta == pytest.approx(1 + v / (d * g)) and 0 < f.delta < 1
    assert f.lambda_n == pytest.approx(v**2 / ((d * g + v) * d)) and f.lambda_n > 0
    # with b1 = 1 the closed loop (4.21) is a' = -gamma a (1 - delta exp(-lambda tau)), a(0) = d
    lam, delta = f.lambda_n, f.delta
    tau = np.linspace(0.0, 3.0, 30001)
    a_num = np.empty_like(tau)
    a_num[0] = d
    h = tau[1] - tau[0]
    rhs = lambda s, a: -g * a * (1 - delta * np.exp(-lam * s))  # noqa: E731
    for j in range(len(tau) - 1):  # RK4
        s, a = tau[j], a_num[j]
        k1 = rhs(s, a)
        k2 = rhs(s + h / 2, a + h / 2 * k1)
        k3 = rhs(s + h / 2, a + h / 2 * k2)
        a_num[j + 1] = a + h / 6 * (k1 + 2 * k2 + 2 * k3 + rhs(s + h, a + h * k3))
    corrected = d * np.exp(-g * tau + g * delta / lam * (1 - np.exp(-lam * tau)))
    printed = d * np.exp(-(g * tau + g * delta / lam * (1 - np.exp(-lam * tau))))  # (4.22) as printed
    assert np.abs(a_num - corrected).max() < 1e-10
    assert np.abs(a_num - printed).max() > 0.1
    vt = -g * corrected * (1 - delta * np.exp(-lam * tau))
    assert vt[0] == pytest.approx(v, abs=1e-12)
    assert (vt[1] - vt[0]) / h == pytest.approx(0.0, abs=1e-3)


def test_corridor_follows_nominal_path(corridor):
    follower, r, xc = corridor
    index = xc[:, 0]
    k1 = int(np.argmax(index >= 1))  # first sample after the cart reached p1
    assert 2.0 < r.time[k1] < 6.0
    nominal = nominal_path(CORRIDOR, step=0.002)
    dist = distance_to_polyline(r.states[k1:, :2], nominal[:, :2])
    assert dist.max() < 0.02
    assert np.all(np.diff(index) >= 0) and index[-1] == 5
    # alpha in the frame of the point of attraction actually used at each sample
    alpha = geo.arc_coordinates(r.states, CORRIDOR[follower.index(xc)]).alpha
    assert np.abs(alpha[k1:]).max() < 0.05
    assert np.abs(alpha[r.time >= r.time[k1] + 1.0]).max() < 0.02


def test_corridor_speed_continuous_and_terminal_convergence(corridor):
    _, r, _ = corridor
    v = r.inputs[:, 0]
    assert np.abs(np.diff(v)).max() <= 0.01
    assert v.max() == pytest.approx(0.5, abs=0.01)
    err = r.states - CORRIDOR[-1]
    err[:, 2] = geo.wrap_angle(err[:, 2])
    k40 = int(np.searchsorted(r.time, 40.0 - 1e-9))
    assert np.abs(err[k40]).max() < 1e-3
    assert np.abs(err[k40:, 2]).max() < 1e-6


def test_profile_phases_speed_and_theorem_4_1(corridor):
    follower, r, xc = corridor
    phases = np.array([follower.phase(t, x) for t, x in zip(r.time, xc, strict=True)])
    i = follower.index(xc)
    in_profile = np.isin(phases, (1, 2))
    assert in_profile.sum() > 2000
    va, vb = np.abs(follower._va[i]), np.abs(follower._vb[i])
    v = r.inputs[:, 0]
    assert np.all(np.abs(v[in_profile]) <= np.maximum(va, vb)[in_profile] + 1e-12)
    q_e = geo.to_goal_frame(r.states, CORRIDOR[i])
    b2v = np.abs(geo.b2(q_e) * v)
    bound = follower.theorem_4_1_bound()
    assert bound == pytest.approx(PI * 0.5 / 0.001)
    assert np.all(b2v[in_profile] <= bound)
    # sharper form of the same proof: |b2 v| <= pi |v| / |a| with |a| >= eps_I in the profile phases
    a = np.abs(geo.arc_length(q_e[:, 0], q_e[:, 1]))
    assert np.all(a[in_profile] >= follower._eps[i][in_profile])
    assert np.all(b2v[in_profile] <= PI * np.abs(v[in_profile]) / a[in_profile] + 1e-12)


def test_printed_theorem_4_1_constant_is_too_small():
    # |b2 a| reaches pi (Lemma 3.2, 4) near the y-axis, beyond the printed 4 / pi of Theorem 4.1
    r, h = 1.0, PI / 2 - 1e-6
    x, y = -r * np.cos(h), r * np.sin(h)  # x < 0: sgn = -1, so half_theta_d = atan2(-y, |x|) = -h
    q_e = np.array([x, y, -h + PI / 2])
    ratio = abs(geo.b2(q_e) * geo.arc_length(x, y))
    assert ratio > 4 / PI + 1.8 and ratio == pytest.approx(PI, rel=1e-5)


@settings(max_examples=200, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-PI, PI))
def test_b2_v_bound_constant_is_pi(x, y, th):
    if np.hypot(x, y) < 1e-6:
        return
    q_e = np.array([x, y, th])
    assert abs(geo.b2(q_e) * geo.arc_length(x, y)) <= PI * (1 + 1e-12)


def test_batch_equals_single_runs():
    follower = PathFollower(CORRIDOR, V, EPS, terminal_tolerance=0.0)
    starts = np.array([Q0, (0.5, 1.2, -2.0), (2.0, 0.0, 3.0), (1.0, 1.0, PI / 2)])
    batch = simulate(Unicycle(), follower, starts, 20.0, 0.01, method="euler")
    for j, q0 in enumerate(starts):
        single = simulate(Unicycle(), follower, q0, 20.0, 0.01, method="euler")
        assert np.abs(batch.states[:, j] - single.states).max() <= 1e-12
        assert np.abs(batch.inputs[:, j] - single.inputs).max() <= 1e-12
        assert np.abs(batch.controller_states[:, j] - single.controller_states).max() <= 1e-12
    assert len(set(batch.controller_states[-1, :, 0])) == 1  # all reached p6


def test_dwell_stands_still_at_a_stop():
    pts = np.array([(0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0), (4, 0, 0)])
    follower = PathFollower(pts, (0.0, 0.5, 0.0, 0.5), (0.001,) * 4, dwell=(0.0, 0.0, 2.0, 0.0),
                            terminal_tolerance=0.0)
    r = simulate(Unicycle(), follower, pts[0], 30.0, 0.005, method="euler")
    v = r.inputs[:, 0]
    near = np.linalg.norm(r.states[:, :2] - pts[2, :2], axis=1) < 0.001
    standing = near & (np.abs(v) == 0.0)
    assert r.time[standing].max() - r.time[standing].min() >= 2.0
    assert np.abs(np.diff(v)).max() <= 0.01
    assert np.abs(r.states[-1] - pts[-1]).max() < 1e-3
    with pytest.raises(ValueError, match=r"dwell\[1\].*speeds\[1\] = 0"):
        PathFollower(pts, (0.0, 0.5, 0.0, 0.5), (0.001,) * 4, dwell=(0.0, 1.0, 0.0, 0.0))


# ---- validation -------------------------------------------------------------------------------------------
def quarter_arc(turns: float, radius: float = 1.0):
    """Two points joined by a forward left arc turning by ``turns`` * pi / 2."""
    phi = turns * PI / 2
    return np.array([(0, 0, 0), (radius * np.sin(phi), radius * (1 - np.cos(phi)), phi)])


FAILING_GEOMETRY = {
    "semicircle": (quarter_arc(2), (0.5,), (0.01,), r"segment 1 \(p_1 -> p_2.*y-axis"),
    "three_quarter": (quarter_arc(3), (0.5,), (0.01,), r"segment 1 .*crosses the y-axis"),
    "middle_long_arc": (
        np.concatenate([[(-1, 0, 0)], quarter_arc(3)]), (0.0, 0.5), (0.01, 0.01), r"segment 2 \(p_2 -> p_3"),
    "reverse_three_quarter": (
        np.array([(0, 0, 0), (-1, 1, -3 * PI / 2 + 2 * PI)]), (-0.5,), (0.01,), r"segment 1 .*crosses"),
}


@pytest.mark.parametrize("name", sorted(FAILING_GEOMETRY))
def test_geometry_failures_are_named_and_split_fixes_them(name):
    pts, v, eps, message = FAILING_GEOMETRY[name]
    with pytest.raises(ValueError, match=message):
        validate_sequence(pts, v, eps)
    fixed = split_segments(pts, v, eps)
    validate_sequence(*fixed, gamma=2.0)
    assert len(fixed.points) > len(pts)
    # the original points are kept, in order, and the inserted ones lie on the intended circle
    assert all(any(np.allclose(p, f) for f in fixed.points) for p in pts)
    r = simulate(Unicycle(), PathFollower(*fixed, terminal_tolerance=0.0), fixed.points[0], 40.0, 0.01, method="euler")
    err = r.states[-1] - pts[-1]
    err[2] = geo.wrap_angle(err[2])
    assert np.abs(err).max() < 1e-3


def test_speed_and_gain_failures_are_named():
    pts = np.array([(0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0)])
    cases = [
        ((0.0, 0.5, -0.5), (0.01,) * 3, {}, r"segment 2 \(p_2 -> p_3.*opposite sign"),
        ((0.0, 0.0, 0.5), (0.01,) * 3, {}, r"segment 1 .*zero speed at both ends"),
        ((0.0, 0.5, 0.5), (0.01, 0.0, 0.01), {}, r"tolerances\[1\] \(eps_2"),
        ((0.0, 0.5, 0.5), (0.01, 0.01, -1.0), {}, r"tolerances\[2\]"),
        ((0.0, 0.5, 0.5), (0.01,) * 3, {"gamma": 0.5}, r"gamma = 0.5 must exceed .* 0.5 .*segment 3"),
        ((0.0, -0.5, 0.0), (0.01,) * 3, {}, r"segment 1 .*driven with speed -0.5"),
    ]
    for v, eps, kw, message in cases:
        with pytest.raises(ValueError, match=message):
            validate_sequence(pts, v, eps, **kw)
    with pytest.raises(ValueError, match=r"segment 2 .*zero length"):
        validate_sequence(np.array([(0, 0, 0), (1, 0, 0), (1, 0, 0)]), (0.0, 0.5), (0.01, 0.01))
    with pytest.raises(ValueError, match="speeds must have n - 1 = 3"):
        validate_sequence(pts, (0.0, 0.5), (0.01,) * 3)
    with pytest.raises(ValueError, match="straight line driven away"):
        split_segments(pts, (0.0, -0.5, 0.0), (0.01,) * 3)
    with pytest.raises(ValueError, match="gamma"):
        PathFollower(pts, (0.0, 0.5, 0.5), (0.01,) * 3, gamma=0.4)


def test_controller_protocol_shapes_and_reference():
    f = PathFollower(CORRIDOR, V, EPS)
    q = np.zeros((2, 4, 3)) + np.array(Q0)
    xc = f.initial_state(q)
    assert xc.shape == (2, 4, 7) and f.state_names[-2:] == ("terminal", "t_inside")  # terminal mode is on by default
    assert PathFollower(CORRIDOR, V, EPS, terminal_tolerance=0.0).initial_state(q).shape == (2, 4, 5)
    u = f.output(0.0, xc, q)
    assert u.shape == (2, 4, 2) and np.all(np.isfinite(u))
    assert np.allclose(f.reference(xc), CORRIDOR[0])
    assert np.all(f.update(0.0, xc, q) == xc)  # far from p1: no switch at t = 0
    at_p1 = np.broadcast_to(CORRIDOR[0], q.shape)
    assert np.all(f.update(0.0, xc, at_p1)[..., 0] == 1)


def _reeds_shepp_follower(**gains) -> PathFollower:
    from nonholo_ctrl.paths import reeds_shepp

    path = reeds_shepp(start=(0, 0, 0), goal=(0, 1, 0), turning_radius=1.0, speed=0.5, tolerance=0.001)
    return PathFollower.from_path(path, **gains)


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_turn_rate_bound_keeps_the_curvature_and_the_arrival(seed):
    """With measurement noise (sigma = 1e-3) on a Reeds-Shepp path with two cusps samples land millimetres from the
    points: unbounded, (4.13) then commands over 100 rad/s; with the default bound |omega| <= 20
    rad/s, omega / v equals the unbounded law's on every bounded sample, and both arrive within 0.02 m in 60 s
    (noise seed 0 in the default run, seed 1 with -m slow)."""
    law, free = _reeds_shepp_follower(), _reeds_shepp_follower(max_turn_rate=1e300)
    assert law.max_turn_rate == 20.0
    res = simulate(Unicycle(), law, (0, 0, 0), 60.0, 0.01, noise=1e-3, seed=seed)
    ref = simulate(Unicycle(), free, (0, 0, 0), 60.0, 0.01, noise=1e-3, seed=seed)
    assert np.abs(res.inputs[:, 1]).max() <= 20.0
    assert np.abs(ref.inputs[:, 1]).max() > 100.0
    for r in (res, ref):
        assert np.linalg.norm(r.states[-1, :2] - law.points[-1, :2]) < 0.02
    bounded = np.flatnonzero(np.abs(res.inputs[:, 1]) == 20.0)
    assert len(bounded) >= 5
    unbounded = np.array([free.output(res.time[j], res.controller_states[j], res.measurements[j])
                          for j in bounded])
    assert np.all(np.abs(unbounded[:, 1]) > 20.0)
    v, w = res.inputs[bounded, 0], res.inputs[bounded, 1]
    np.testing.assert_allclose(v * unbounded[:, 1], w * unbounded[:, 0], rtol=1e-12, atol=1e-15)  # same curvature


#: (plant, noise sigma, horizon): the chapter-4 corridor with noise peaks at 26.6 s, with unbalanced wheels at 50.1 s
THESIS_RUNS = {"noise": (Unicycle(), 0.002, 30.0), "wheels": (Unicycle(wheel_gains=(1.2, 1.0)), 0.0, 55.0)}


@pytest.mark.parametrize("case", ["noise", pytest.param("wheels", marks=pytest.mark.slow)])
def test_default_turn_rate_bound_is_inactive_in_the_thesis_runs(case):
    """The chapter-4 corridor with noise and with unbalanced wheels peak at 12.9 and 13.3 rad/s (at 26.6 s and
    50.1 s of the demo's 100 s): with the default bound (20 rad/s) their first 30 s and 55 s equal the unbounded
    runs bit for bit (the noisy run in the default run, the wheels' with -m slow)."""
    from nonholo_ctrl.experiments import chapter4 as c4

    plant, noise, horizon = THESIS_RUNS[case]
    runs = [simulate(plant, c4.corridor_follower(**gains), c4.CORRIDOR_Q0, horizon, c4.DT, method="euler",
                     noise=noise, seed=4) for gains in ({}, {"max_turn_rate": 1e300})]
    assert 12.0 < np.abs(runs[0].inputs[:, 1]).max() < 20.0
    assert np.array_equal(runs[0].states, runs[1].states)


def test_heading_alone_while_waiting_at_a_stop():
    """Arrived within eps_I of a zero-speed point while the profile runs out, the follower regulates the heading
    alone (omega = -k wrap(theta - theta_I)): on the demo's parallel parking the turn rate stays below 1.5 rad/s
    (with (4.13) there, theta_d's ill-conditioning near p_I gave spikes of 5.1 rad/s before each cusp)."""
    from nonholo_ctrl.experiments import chapter4 as c4
    from nonholo_ctrl.paths import reeds_shepp

    path = reeds_shepp(c4.PARKING_START, c4.PARKING_GOAL, turning_radius=1.0, speed=0.5, tolerance=0.001)
    law = PathFollower.from_path(path, terminal_tolerance=0.0)
    res = simulate(Unicycle(), law, c4.PARKING_START, 25.0, c4.DT, method="euler")
    assert np.abs(res.inputs[:, 1]).max() < 1.5
    waiting = 0
    for j in range(len(res.time) - 1):
        u, nxt = law.advance(res.time[j], res.controller_states[j][None], res.states[j][None])
        i = int(nxt[0, 0])
        terms = geo.goal_frame_terms(res.states[j], law.points[i])
        if law._kind[i] == STOP and abs(terms.a) <= law._eps[i]:  # a zero-speed point, inside its window
            waiting += 1
            assert u[0, 1] == -law.k * geo.wrap_angle(terms.q_e[2])
    assert waiting >= 2 * len(path.cusps)
