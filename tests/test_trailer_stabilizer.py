"""Parking a car with trailers through the chained form (TrailerStabilizer)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from nonholo_ctrl.analysis import DomainWarning, domain_report
from nonholo_ctrl.experiments.chapter6 import parking_run
from nonholo_ctrl.laws.trailer import TrailerStabilizer
from nonholo_ctrl.registry import plant_for
from nonholo_ctrl.simulate import SimulationResult, simulate


def test_one_trailer_parks_within_1cm(record_property):
    r, _ = parking_run((1.0,), 1.0, 60.0)
    q = r.final()
    pos, ang = float(np.hypot(q[0], q[1])), float(np.abs(q[2:]).max())
    rep = r.info["domain"]
    record_property("errors", (pos, ang, rep.min_margin))
    print(f"1 trailer: position error {pos:.3g} m, angle error {ang:.2g} rad, smallest margin {rep.min_margin:.3f}")
    assert pos < 1e-2 and ang < 1e-2
    assert not rep.left_domain and rep.min_margin > 0.0


def test_two_trailers_park_within_10cm(record_property):
    r, _ = parking_run((1.0, 1.0), 0.5, 120.0)
    q = r.final()
    pos, ang = float(np.hypot(q[0], q[1])), float(np.abs(q[2:]).max())
    rep = r.info["domain"]
    record_property("errors", (pos, ang, rep.min_margin))
    print(f"2 trailers: position error {pos:.3g} m, angle error {ang:.2g} rad, smallest margin {rep.min_margin:.3f}")
    assert pos < 0.1 and ang < 1e-2
    assert not rep.left_domain and rep.min_margin > 0.0


def test_goal_away_from_origin_and_batch():
    """A rotated, shifted goal: the same manoeuvre as at the origin, in the goal's frame (batch of two)."""
    goal = np.array([3.0, -2.0, 0.8])
    stab = TrailerStabilizer((1.0,), goal=goal)
    c, s = np.cos(goal[2]), np.sin(goal[2])
    start = np.array([goal[0] - s * 1.0, goal[1] + c * 1.0, goal[2], goal[2]])  # 1 m to the goal's left
    q0 = np.stack([start, np.array([0.0, 1.0, 0.0, 0.0])])
    stab0 = TrailerStabilizer((1.0,))
    r = simulate(plant_for(stab), stab, q0[:1], 20.0, 0.05, method="exact")
    r0 = simulate(plant_for(stab0), stab0, q0[1:], 20.0, 0.05, method="exact")
    np.testing.assert_allclose(stab.goal_frame(r.states), r0.states, atol=1e-8)
    np.testing.assert_allclose(r.inputs, r0.inputs, atol=1e-8)
    batch = simulate(plant_for(stab0), stab0, np.stack([q0[1], [0.0, 0.5, 0.1, 0.0]]), 20.0, 0.05, method="exact")
    np.testing.assert_allclose(batch.states[:, 0], r0.states[:, 0], atol=1e-12)
    single = simulate(plant_for(stab0), stab0, [0.0, 0.5, 0.1, 0.0], 20.0, 0.05, method="exact")
    np.testing.assert_allclose(batch.states[:, 1], single.states, atol=1e-12)


def test_refuses_start_outside_domain():
    stab = TrailerStabilizer((1.0, 1.0))
    with pytest.raises(ValueError, match=r"q0.*margin"):
        simulate(plant_for(stab), stab, [0.0, 0.0, 0.0, 0.0, 1.7], 1.0, 0.05)
    with pytest.raises(ValueError, match=r"q0.*margin"):
        stab.initial_state([0.0, 0.0, 2.0, 0.0, 0.0])
    # outside relative to a goal heading too
    with pytest.raises(ValueError, match="margin"):
        TrailerStabilizer((1.0,), goal=(0.0, 0.0, np.pi)).initial_state([0.0, 1.0, 0.0, 0.0])


def test_flags_samples_outside_domain():
    stab = TrailerStabilizer((1.0,))
    states = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.5, 1.7], [0.0, 0.0, 0.0, 0.0]])
    result = SimulationResult(np.arange(3.0), states, np.zeros((3, 2)), states, np.zeros((3, 2)))
    rep = domain_report(result, stab)
    assert rep.outside.tolist() == [False, True, False] and rep.guarded.tolist() == [False, True, False]
    assert rep.left_domain and rep.first_exit_time == 1.0 and rep.left_runs == 1 and rep.stopped_runs == 1
    assert rep.min_margin == pytest.approx(np.cos(1.7))
    # outside the domain the law stops the car instead of returning garbage
    xc = stab.initial_state(states[0])
    np.testing.assert_array_equal(stab.output(0.0, xc, states[1]), [0.0, 0.0])


def test_bad_input():
    with pytest.raises(ValueError, match="lengths"):
        TrailerStabilizer((1.0, -1.0))
    with pytest.raises(ValueError, match="goal"):
        TrailerStabilizer((1.0,), goal=(0.0, np.nan, 0.0))
    with pytest.raises(ValueError, match="goal"):
        TrailerStabilizer((1.0,), goal=(0.0, 0.0))
    with pytest.raises(ValueError, match="q0"):
        TrailerStabilizer((1.0,)).initial_state([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="K"):
        TrailerStabilizer((1.0,), K=-2.0)


def test_leaving_the_domain_is_reported_and_the_inputs_stay_bounded():
    """Issue 9 item 2: two trailers, angles within +-0.5 rad, lateral offsets up to 2 m. As printed (no guard, no
    bound) some runs leave the domain with commands of hundreds of m/s; the default law keeps every run inside,
    bounds the commands, stops the car at the guard where needed and says so in the result and as a warning."""
    rng = np.random.default_rng(0)
    n = 300
    q0 = np.column_stack([np.zeros(n), rng.uniform(-2, 2, n), rng.uniform(-0.5, 0.5, (n, 3))])
    printed = TrailerStabilizer((1.0, 1.0), margin_guard=0.0, max_speed=1e300, max_turn_rate=1e300)
    q0 = q0[printed.domain_margin(q0) > 0.1]
    with pytest.warns(DomainWarning, match="left the domain"):
        raw = simulate(plant_for(printed), printed, q0, 30.0, 0.05)
    assert raw.info["domain"].left_runs > 0
    assert np.abs(raw.inputs[..., 0]).max() > 50.0  # what the probe saw: the input map is singular at margin 0
    law = TrailerStabilizer((1.0, 1.0))
    with pytest.warns(DomainWarning, match="guard") as caught:
        res = simulate(plant_for(law), law, q0, 30.0, 0.05)
    rep = res.info["domain"]
    assert rep.left_runs == 0 and rep.stopped_runs > 0 and rep.min_margin > 0.0 and "0 left" in str(caught[0].message)
    stopped = rep.guarded.any(axis=0)
    assert np.all(res.inputs[-1, stopped] == 0.0)  # stopped at the guard and stays there
    assert np.abs(res.inputs[..., 0]).max() <= 5.0 and np.abs(res.inputs[..., 1]).max() <= 10.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a run that stays clear of the guard warns nothing
        calm = simulate(plant_for(law), law, [0.0, 0.5, 0.0, 0.0, 0.0], 10.0, 0.05)
    assert calm.info["domain"].stopped_runs == 0
