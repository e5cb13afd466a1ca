"""python-control blocks: reproduce simulate, named signals, prefixed parameters, finite outputs."""

import sys
from pathlib import Path

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nonholo_ctrl as nc
from nonholo_ctrl import blocks
from nonholo_ctrl.experiments.chapter3 import THESIS_START

ROOT = Path(__file__).resolve().parents[1]
DT = 0.005
#: the laws without the terminal mode: the thesis scenarios converge exponentially to the goal
PRINTED = {"terminal_tolerance": 0.0}


def closed_loop(controller, plant, outputs):
    return ct.interconnect([controller, plant], inputs=[], outputs=outputs)


def run(loop, x0, t_final, dt=DT, params=None):
    time = np.arange(0.0, t_final + dt / 2, dt)
    return ct.input_output_response(loop, time, 0.0, initial_state=x0, params=params)


def test_circle_loop_reproduces_simulate():
    loop = closed_loop(blocks.circle_stabilizer(DT, **PRINTED), blocks.unicycle(DT, method="euler"),
                       ["x", "y", "theta", "v", "omega"])
    resp = run(loop, THESIS_START, 10.0)
    sim = nc.simulate(nc.Unicycle(), nc.CircleStabilizer(**PRINTED), THESIS_START, 10.0, DT, method="euler")
    np.testing.assert_allclose(resp.states.T, sim.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[3:].T, sim.inputs, rtol=0, atol=1e-9)


def test_dynamic_unicycle_and_goal_inputs():
    goal = np.array([1.0, 2.0, 0.5])
    law = blocks.circle_stabilizer(DT, goal_inputs=True, **PRINTED)
    plant = blocks.unicycle(DT)
    loop = ct.interconnect([law, plant], inputs=["x_goal", "y_goal", "theta_goal"], outputs=["x", "y", "theta"])
    time = np.arange(0.0, 5.0 + DT / 2, DT)
    q0 = nc.geometry.from_goal_frame(np.array(THESIS_START), goal)
    resp = ct.input_output_response(loop, time, np.tile(goal[:, None], (1, time.size)), initial_state=q0)
    sim = nc.simulate(nc.Unicycle(), nc.CircleStabilizer(goal=goal, **PRINTED), q0, 5.0, DT)
    np.testing.assert_allclose(resp.states.T, sim.states, atol=1e-9)
    dyn = closed_loop(blocks.circle_stabilizer(DT, **PRINTED), blocks.dynamic_unicycle(DT), ["x", "y", "theta"])
    resp = run(dyn, [*THESIS_START, 0.0, 0.0], 2.0)
    sim = nc.simulate(nc.DynamicUnicycle(), nc.CircleStabilizer(**PRINTED), [*THESIS_START, 0, 0], 2.0, DT)
    np.testing.assert_allclose(resp.states.T, sim.states, atol=1e-9)


def test_trailer_goal_inputs_equal_the_law_with_that_goal():
    """A trailer law with goal_inputs takes every angle relative to theta_goal (it read only x, y, theta0 before):
    its commands at random poses equal those of the law built with the goal."""
    from nonholo_ctrl.laws.trailer import TrailerStabilizer

    block = blocks.trailer_stabilizer([1.0, 0.8], DT, goal_inputs=True)
    rng = np.random.default_rng(8)
    for _ in range(50):
        goal = rng.uniform([-1, -1, -0.5], [1, 1, 0.5])
        q = np.concatenate([goal[:2] + rng.uniform(-1, 1, 2), goal[2] + rng.uniform(-0.3, 0.3, 3)])
        law = TrailerStabilizer([1.0, 0.8], goal=goal)
        xc = law.initial_state(q)
        want = law.output(0.0, xc, q)
        assert np.max(np.abs(want)) > 1e-3
        np.testing.assert_allclose(block.output(0.0, xc, np.concatenate([q, goal])), want, rtol=0, atol=1e-12)


def test_params_override_changes_only_that_block():
    c1 = blocks.circle_stabilizer(DT, name="c1", **PRINTED)
    c2 = blocks.circle_stabilizer(DT, name="c2", **PRINTED, inputs=["x2", "y2", "theta2"], outputs=["v2", "omega2"])
    p1 = blocks.unicycle(DT, name="p1")
    p2 = blocks.unicycle(DT, name="p2", inputs=["v2", "omega2"], outputs=["x2", "y2", "theta2"])
    assert set(c1.params) == {"c1.gamma", "c1.k", "c1.goal", "c1.deadband", "c1.terminal_exit_time"}
    loop = ct.interconnect([c1, c2, p1, p2], inputs=[], outputs=["x", "y", "theta", "x2", "y2", "theta2"])
    x0 = [*THESIS_START, *THESIS_START]
    base = run(loop, x0, 3.0)
    changed = run(loop, x0, 3.0, params={"c1.k": 2.0})
    np.testing.assert_array_equal(changed.outputs[3:], base.outputs[3:])  # loop 2 untouched
    assert np.abs(changed.outputs[:3] - base.outputs[:3]).max() > 1e-2
    sim = nc.simulate(nc.Unicycle(), nc.CircleStabilizer(k=2.0, **PRINTED), THESIS_START, 3.0, DT)
    np.testing.assert_allclose(changed.outputs[:3].T, sim.states, atol=1e-9)
    # and the override does not stick to the block
    again = run(loop, x0, 3.0)
    np.testing.assert_array_equal(again.outputs, base.outputs)


def test_blocks_are_discrete_and_named():
    for sys_ in (blocks.circle_stabilizer(0.01), blocks.polar_stabilizer(0.01), blocks.pomet_stabilizer(0.01),
                 blocks.unicycle(0.01), blocks.dynamic_unicycle(0.01), blocks.measurement_noise(0.01),
                 blocks.wheel_gain_error(0.01), blocks.saturation(0.01), blocks.rate_transition(0.01)):
        assert sys_.dt == 0.01 and sys_.name and all(sys_.input_labels) and all(sys_.output_labels)
    for bad in (0.0, -1.0, True, np.nan):
        with pytest.raises(ValueError, match="dt"):
            blocks.circle_stabilizer(bad)


def test_signal_blocks():
    noise = blocks.measurement_noise(DT, sigma=0.1, seed=3)
    y1 = noise.output(0.5, [], [1.0, 2.0, 3.0])
    y2 = noise.output(0.5, [], [1.0, 2.0, 3.0])
    y3 = noise.output(0.505, [], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(y1, y2)  # pure within a step
    assert np.abs(y3 - y1).max() > 0 and np.abs(y1 - [1, 2, 3]).max() < 1.0
    err = blocks.wheel_gain_error(DT)
    np.testing.assert_allclose(err.output(0, [], [1.0, 0.0]), [1.1, 0.1])
    sat = blocks.saturation(DT, limits=[1.0, 2.0])
    np.testing.assert_allclose(sat.output(0, [], [3.0, -5.0]), [1.0, -2.0])
    hold = blocks.rate_transition(DT, factor=10)
    assert np.allclose(hold.output(0.0, [9, 9], [1, 2]), [1, 2])  # sampling instant: passes through
    assert np.allclose(hold.output(DT, [1, 2], [5, 6]), [1, 2])  # in between: holds
    assert np.allclose(hold.dynamics(10 * DT, [1, 2], [5, 6]), [5, 6])


def test_rate_transition_equals_a_slow_controller():
    """Circle law held for 10 samples == the law sampled at Ts = 0.05 with the cart stepped exactly at 0.005."""
    law = blocks.circle_stabilizer(DT, **PRINTED, outputs=["v_cmd", "omega_cmd"])
    hold = blocks.rate_transition(DT, factor=10, signals=["v_cmd", "omega_cmd"], outputs=["v", "omega"])
    loop = ct.interconnect([law, hold, blocks.unicycle(DT)], inputs=[], outputs=["x", "y", "theta"])
    assert loop.state_labels[:2] == ["hold_v_cmd_held_state", "hold_omega_cmd_held_state"]
    resp = run(loop, [0.0, 0.0, *THESIS_START], 2.0)
    cart, ctrl = nc.Unicycle(), nc.CircleStabilizer(**PRINTED)
    q = np.array(THESIS_START)
    for i in range(400):
        if i % 10 == 0:
            u = ctrl.output(i * DT, np.zeros(0), q)
        q = cart.step(i * DT, q, u, DT)
    np.testing.assert_allclose(resp.outputs[:, 400], q, atol=1e-12)


CART_BLOCKS = [blocks.circle_stabilizer(DT, deadband=0.0), blocks.circle_stabilizer(DT, goal_inputs=True, **PRINTED),
               blocks.polar_stabilizer(DT), blocks.pomet_stabilizer(DT)]
surface = st.sampled_from(["zero", "y_axis", "goal", "random", "alpha_minus_pi"])


@settings(max_examples=200, deadline=None)
@given(surface, st.floats(-5, 5), st.floats(-10, 10), st.floats(0, 100))
def test_outputs_finite_at_zero_and_on_discontinuities(kind, y, th, t):
    u = {"zero": [0.0, 0.0, 0.0], "y_axis": [0.0, y, th], "goal": [0.0, 0.0, th], "random": [y / 3, y, th],
         "alpha_minus_pi": [1.0, 1.0, np.pi / 2 - np.pi]}[kind]
    for b in CART_BLOCKS:
        uu = np.zeros(b.ninputs)
        uu[:3] = u
        out = b.output(t, np.zeros(b.nstates), uu)
        assert np.all(np.isfinite(out)), (b.name, kind, u)
        assert np.all(np.isfinite(b.output(t, np.zeros(b.nstates), np.zeros(b.ninputs))))


def test_block_diagram_example(tmp_path):
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import block_diagram
    finally:
        sys.path.pop(0)
    path = block_diagram.main(str(tmp_path))
    assert path.exists() and path.read_bytes()[:4] == b"\x89PNG" and path.stat().st_size > 10_000
    resp = block_diagram.simulate(6.0)
    assert np.hypot(resp.outputs[0, -1], resp.outputs[1, -1]) < 0.02
    assert np.abs(resp.outputs[3]).max() <= 1.5 and np.abs(resp.outputs[4]).max() <= 4.0 + 0.5


CORRIDOR = dict(
    points=[(1, 1, np.pi / 2), (1, 2, np.pi / 2), (2, 3, 0), (4, 3, 0), (5, 2, -np.pi / 2), (5, 1, -np.pi / 2)],
    speeds=[0, 0.5, 0.5, 0.5, 0.5], tolerances=[0.001, 0.01, 0.01, 0.01, 0.01])


def test_corridor_loop_reproduces_simulate():
    from nonholo_ctrl.laws.path_follower import PathFollower

    follower = blocks.path_follower(**CORRIDOR, dt=DT, **PRINTED)
    assert follower.nstates == 5 and follower.state_labels[0] == "index"
    loop = ct.interconnect([follower, blocks.unicycle(DT, method="euler")], inputs=[],
                           outputs=["x", "y", "theta", "v", "omega"])
    q0 = [0.9, 0.9, 0.5]
    resp = run(loop, [0, 0, 0, 0, 0, *q0], 20.0)
    sim = nc.simulate(nc.Unicycle(), PathFollower(**CORRIDOR, **PRINTED), q0, 20.0, DT, method="euler")
    np.testing.assert_allclose(resp.states[5:].T, sim.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.states[:5].T, sim.controller_states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[3:].T, sim.inputs, rtol=0, atol=1e-9)
    assert sim.controller_states[-1, 0] >= 4  # the run got past p5


@settings(max_examples=100, deadline=None)
@given(surface, st.floats(-5, 5), st.floats(-10, 10), st.floats(0, 100), st.integers(0, 5))
def test_path_follower_block_finite(kind, y, th, t, index):
    b = blocks.path_follower(**CORRIDOR, dt=DT, **PRINTED)
    u = {"zero": [0.0, 0.0, 0.0], "y_axis": [1.0, y, th], "goal": [5.0, 1.0, th], "random": [y / 3, y, th],
         "alpha_minus_pi": [1.0, 1.0, np.pi / 2 - np.pi]}[kind]
    x = np.array([index, 0.0, 0.0, 0.0, 0.0])
    assert np.all(np.isfinite(b.output(t, x, u))) and np.all(np.isfinite(b.dynamics(t, x, u)))
    assert np.all(np.isfinite(b.output(0.0, np.zeros(5), np.zeros(3))))


def test_chained_loop_reproduces_simulate():
    from nonholo_ctrl.laws.chained import ChainedStabilizer
    from nonholo_ctrl.models.chained import ChainedSystem

    dt = 0.05
    law = blocks.chained_stabilizer(4, dt)
    assert law.state_labels == ["k", "t_next"] and law.input_labels == ["x1", "x2", "x3", "x4"]
    loop = ct.interconnect([law, blocks.chained_system(4, dt, method="euler")], inputs=[],
                           outputs=[f"x{i}" for i in range(1, 5)] + ["u1", "u2"])
    x0 = [0.0, -0.1, 0.1, 1.0]
    resp = run(loop, [0.0, 0.0, *x0], 60.0, dt=dt)
    sim = nc.simulate(ChainedSystem(4), ChainedStabilizer(4), x0, 60.0, dt, method="euler")
    np.testing.assert_allclose(resp.states[2:].T, sim.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[4:].T, sim.inputs, rtol=0, atol=1e-9)
    assert np.linalg.norm(sim.states[-1]) < 1e-2
    tmw = ct.interconnect([blocks.teel_murray_walsh(dt), blocks.chained_system(4, dt, method="euler")], inputs=[],
                          outputs=[f"x{i}" for i in range(1, 5)])
    from nonholo_ctrl.laws.teel_murray_walsh import TeelMurrayWalsh
    resp = run(tmw, x0, 10.0, dt=dt)
    sim = nc.simulate(ChainedSystem(4), TeelMurrayWalsh(), x0, 10.0, dt, method="euler")
    np.testing.assert_allclose(resp.states.T, sim.states, rtol=0, atol=1e-9)


def test_trailer_parking_loop_reproduces_simulate():
    from nonholo_ctrl.laws.trailer import TrailerStabilizer
    from nonholo_ctrl.models.car_trailers import CarTrailers

    dt = 0.05
    law = blocks.trailer_stabilizer([1.0], dt=dt)
    plant = blocks.car_trailers([1.0], dt=dt, substeps=2)
    assert law.input_labels == ["x", "y", "theta0", "theta1"] and plant.input_labels == ["v0", "omega"]
    loop = ct.interconnect([law, plant], inputs=[], outputs=["x", "y", "theta0", "theta1", "v0", "omega"])
    q0 = [0.0, 1.0, 0.0, 0.0]
    resp = run(loop, [0.0, 0.0, *q0], 20.0, dt=dt)
    sim = nc.simulate(CarTrailers([1.0], substeps=2), TrailerStabilizer([1.0]), q0, 20.0, dt)
    np.testing.assert_allclose(resp.states[2:].T, sim.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(resp.outputs[4:].T, sim.inputs, rtol=0, atol=1e-9)
    assert np.abs(sim.inputs).max() > 0.05  # it did move


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=5, max_size=5), st.floats(0, 50), st.floats(-2, 2))
def test_chained_and_trailer_blocks_finite(v, t, k):  # |k| <= K = 2: a latched k never exceeds K (6.57)
    chained = blocks.chained_stabilizer(4, 0.05)
    trailer = blocks.trailer_stabilizer([1.0, 1.0], dt=0.05)
    tmw = blocks.teel_murray_walsh(0.05)
    for x in (np.zeros(2), np.array([k, t + 1.0]), np.array([0.0, t + 1.0])):
        assert np.all(np.isfinite(chained.output(t, x, v[:4])))
        assert np.all(np.isfinite(chained.output(t, x, np.zeros(4))))
        assert np.all(np.isfinite(trailer.output(t, x, v)))  # outside the domain: zero input, still finite
        assert np.all(np.isfinite(trailer.output(t, x, np.zeros(5))))
        assert np.all(np.isfinite(trailer.dynamics(t, x, v)))
    assert np.all(np.isfinite(tmw.output(t, [], v[:4])))
