"""The circle law (3.22)-(3.23): the thesis's runs, the bounds of Lemma 3.2 / Corollary 3.1, goal frames."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nonholo_ctrl import CircleStabilizer, Unicycle, simulate
from nonholo_ctrl.experiments.chapter3 import THESIS_START, unit_circle_starts
from nonholo_ctrl.geometry import B1_MAX, from_goal_frame, to_goal_frame, wrap_angle

GAMMA, K = 1.3, 4.6
V_BOUND_FACTOR = GAMMA * B1_MAX  # |v| <= gamma sqrt(1 + pi^2/4) |a|
OMEGA_BOUND = GAMMA * B1_MAX * np.pi + K * np.pi


def thesis_law(**kw) -> CircleStabilizer:
    """The thesis's gains without the terminal mode (the deadband kept unless given)."""
    return CircleStabilizer(GAMMA, K, terminal_tolerance=0.0, **kw)


def _thesis_run():
    return simulate(Unicycle(), thesis_law(), THESIS_START, 10.0, 0.005, method="euler")


def test_thesis_run_crosses_once_and_converges():
    res = _thesis_run()
    x = res.states[:, 0]
    assert np.count_nonzero(np.sign(x[1:]) != np.sign(x[:-1])) == 1
    i5 = np.argmin(np.abs(res.time - 5.0))
    assert res.time[i5] == pytest.approx(5.0)
    assert abs(res.a[i5]) / abs(res.a[0]) <= 0.01
    q10 = res.states[-1]
    assert np.linalg.norm(q10) < 1e-4


def test_alpha_decays_exactly_exponentially_with_continuous_feedback():
    res = simulate(Unicycle(), thesis_law(), THESIS_START, 1.0, 1e-3, method="rk4",
                   feedback="continuous")
    expected = res.alpha[0] * np.exp(-K * res.time)
    np.testing.assert_allclose(res.alpha, expected, rtol=1e-6)
    crossing = res.time[np.argmax(res.states[:, 0] > 0)]
    assert 0.08 < crossing < 0.1


def test_unit_circle_starts_converge():
    res = simulate(Unicycle(), thesis_law(), unit_circle_starts(), 10.0, 0.005, method="euler")
    final = res.states[-1]
    assert np.all(np.hypot(final[:, 0], final[:, 1]) < 1e-3)
    assert np.all(np.abs(wrap_angle(final[:, 2])) < 1e-3)


def _check_bounds(res):
    a = np.abs(res.a)
    v, w = np.abs(res.inputs[..., 0]), np.abs(res.inputs[..., 1])
    assert np.all(v <= V_BOUND_FACTOR * a * (1 + 1e-12) + 1e-15)
    assert np.all(w <= OMEGA_BOUND * (1 + 1e-12))


def test_input_bounds_corollary_3_1_on_runs():
    starts = np.vstack([unit_circle_starts(), [THESIS_START, (0, 1, 0), (0, 0, np.pi / 2), (1, 0, np.pi)]])
    for method in ("euler", "exact"):
        _check_bounds(simulate(Unicycle(), thesis_law(), starts, 10.0, 0.005, method=method))
    noisy = simulate(Unicycle(), thesis_law(), starts, 5.0, 0.005, method="euler", noise=0.05, seed=2)
    # with noise the law sees the measurement: bound |v| by a of what was measured
    from nonholo_ctrl.geometry import arc_coordinates
    a_meas = np.abs(arc_coordinates(noisy.measurements).a)
    assert np.all(np.abs(noisy.inputs[..., 0]) <= V_BOUND_FACTOR * a_meas * (1 + 1e-12) + 1e-15)
    assert np.all(np.abs(noisy.inputs[..., 1]) <= OMEGA_BOUND * (1 + 1e-12))


@settings(max_examples=300)
@given(st.floats(-10, 10), st.floats(-10, 10), st.floats(-20, 20))
def test_input_bounds_at_random_states(x, y, th):
    law = CircleStabilizer(GAMMA, K, deadband=0.0)
    v, w = law([x, y, th])
    a = abs(law_arc(x, y))
    assert np.isfinite(v) and np.isfinite(w)
    assert abs(v) <= V_BOUND_FACTOR * a * (1 + 1e-12) + 1e-300
    assert abs(w) <= OMEGA_BOUND * (1 + 1e-12)


def law_arc(x, y):
    from nonholo_ctrl.geometry import arc_length
    return float(arc_length(x, y))


@pytest.mark.parametrize("q", [(0, 1, 0), (0, -2, 1), (0, 0, 0), (0, 0, 2.0), (1e-300, 1, 0), (1, 1e-300, 0),
                               (-1e-12, 3, -np.pi)])
def test_finite_on_discontinuity_surfaces(q):
    v, w = CircleStabilizer(deadband=0.0)(q)
    assert np.isfinite(v) and np.isfinite(w)


def test_goal_away_from_origin_same_trajectory_in_goal_frame():
    goal = np.array([2.0, -1.5, 0.7])
    q0_e = np.array(THESIS_START)
    q0 = from_goal_frame(q0_e, goal)
    ref = simulate(Unicycle(), thesis_law(), q0_e, 10.0, 0.005, method="exact")
    moved = simulate(Unicycle(), thesis_law(goal=goal), q0, 10.0, 0.005, method="exact")
    np.testing.assert_allclose(to_goal_frame(moved.states, goal), ref.states, atol=1e-9)
    np.testing.assert_allclose(moved.a, ref.a, atol=1e-9)


def test_holding_a_goal_away_from_origin_keeps_heading():
    goal = np.array([3.0, -2.0, 1.0])
    res = simulate(Unicycle(), thesis_law(goal=goal), from_goal_frame(THESIS_START, goal), 80.0,
                   0.005, method="exact", record_every=10)
    held = res.time >= 20.0  # converged by then; hold for 60 s
    heading = np.abs(wrap_angle(res.states[held, 2] - goal[2]))
    assert heading.max() < 1e-6
    assert np.abs(res.states[held, :2] - goal[:2]).max() < 1e-6
    # without the deadband the round-off in (x_e, y_e) drives theta_d and the heading wanders
    raw = simulate(Unicycle(), CircleStabilizer.as_printed(GAMMA, K, goal=goal), from_goal_frame(THESIS_START, goal),
                   80.0, 0.005, method="exact", record_every=10)
    assert np.abs(wrap_angle(raw.states[held, 2] - goal[2])).max() > 1e-6


def test_batch_of_10000_equals_single_runs():
    rng = np.random.default_rng(11)
    q0 = rng.uniform([-2, -2, -np.pi], [2, 2, np.pi], size=(10_000, 3))
    law = thesis_law()
    batch = simulate(Unicycle(), law, q0, 5.0, 0.005, method="exact", record_every=50)
    assert batch.states.shape == (21, 10_000, 3)
    for j in rng.choice(10_000, size=5, replace=False):
        single = simulate(Unicycle(), law, q0[j], 5.0, 0.005, method="exact", record_every=50)
        np.testing.assert_allclose(batch.states[:, j], single.states, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.inputs[:, j], single.inputs, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kwargs, name", [({"gamma": 0}, "gamma"), ({"k": -1}, "k"), ({"gamma": np.inf}, "gamma"),
                                          ({"goal": (0, 0)}, "goal"), ({"deadband": -1}, "deadband")])
def test_bad_gains(kwargs, name):
    with pytest.raises(ValueError, match=name):
        CircleStabilizer(**kwargs)


def test_bad_state():
    law = CircleStabilizer()
    for q, name in [((np.nan, 0, 0), "q"), ((np.inf, 0, 0), "q"), ((0, 0), "q")]:
        with pytest.raises(ValueError, match=name):
            law(q)
