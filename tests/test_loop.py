"""The closed-loop stepper: stepped by hand it is `simulate`, bit for bit; it refuses what cannot be run."""

from __future__ import annotations

import numpy as np
import pytest

from nonholo_ctrl import CarTrailers, ChainedSystem, CircleStabilizer, ClosedLoop, Unicycle, simulate
from nonholo_ctrl.experiments.chapter4 import corridor_follower
from nonholo_ctrl.experiments.chapter6 import THESIS_DT, THESIS_X0
from nonholo_ctrl.laws.chained import ChainedStabilizer
from nonholo_ctrl.laws.trailer import TrailerStabilizer
from nonholo_ctrl.registry import LAWS, plant_for

SCENARIOS = {
    "circle": lambda: (Unicycle(), CircleStabilizer(), [-0.05, 1.0, np.pi / 2], 10.0, 0.005, "euler"),
    "corridor": lambda: (Unicycle(), corridor_follower(), [0.9, 0.9, 0.5], 40.0, 0.005, "euler"),
    "chained n=4": lambda: (ChainedSystem(4), ChainedStabilizer(4), THESIS_X0, 60.0, THESIS_DT, "euler"),
    "1-trailer parking": lambda: (plant_for(TrailerStabilizer([1.0])), TrailerStabilizer([1.0]),
                                  [0.0, 1.0, 0.0, 0.0], 60.0, 0.05, "exact"),
}


def by_hand(plant, law, q0, t_final, dt, method, **kw):
    loop = ClosedLoop(plant, law, dt, method, **kw)
    loop.reset(q0)
    samples = [loop.step() for _ in range(round(t_final / dt))]
    samples.append(loop.sample())
    return samples


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_stepped_by_hand_equals_simulate_bit_for_bit(name):
    plant, law, q0, t_final, dt, method = SCENARIOS[name]()
    samples = by_hand(plant, law, q0, t_final, dt, method)
    res = simulate(plant, law, q0, t_final, dt, method=method)
    assert len(samples) == len(res.time)
    np.testing.assert_array_equal(np.array([s.t for s in samples]), res.time)
    np.testing.assert_array_equal(np.array([s.q for s in samples]), res.states)
    np.testing.assert_array_equal(np.array([s.u for s in samples]), res.inputs)
    np.testing.assert_array_equal(np.array([s.xc for s in samples]), res.controller_states)
    if name != "circle":
        assert np.any(np.diff(res.controller_states[:, ..., 0], axis=0) != 0)  # the run switched


def test_noise_depends_on_seed_sample_and_member_only():
    law, cart = CircleStabilizer(), Unicycle()
    q0 = np.array([[-0.05, 1.0, np.pi / 2], [0.5, -0.5, 0.0], [1.0, 1.0, 1.0]])
    batch = simulate(cart, law, q0, 2.0, 0.01, noise=0.01, seed=7)
    first = simulate(cart, law, q0[0], 2.0, 0.01, noise=0.01, seed=7)
    np.testing.assert_array_equal(batch.measurements[:, 0], first.measurements)  # member 0 = the single run
    np.testing.assert_array_equal(batch.states[:, 0], first.states)
    two = simulate(cart, law, q0[:2], 2.0, 0.01, noise=0.01, seed=7)
    np.testing.assert_array_equal(two.measurements, batch.measurements[:, :2])  # independent of batch size
    other = simulate(cart, law, q0[0], 2.0, 0.01, noise=0.01, seed=8)
    assert not np.array_equal(other.measurements, first.measurements)
    noise = batch.measurements - batch.states
    assert 0.008 < noise.std() < 0.012


def test_sample_is_measured_once_and_reset_is_required():
    loop = ClosedLoop(Unicycle(), CircleStabilizer(), 0.01, noise=0.1, seed=1)
    with pytest.raises(RuntimeError, match="reset"):
        loop.step()
    loop.reset([0.0, 1.0, 0.0])
    a, b = loop.sample(), loop.sample()
    assert a is b and loop.step() is a and loop.t == pytest.approx(0.01)


@pytest.mark.parametrize(("plant", "law", "match"), [
    (ChainedSystem(4), CircleStabilizer(), "measures"),
    (CarTrailers([1.0]), CircleStabilizer(), "measures"),
    (ChainedSystem(3), CircleStabilizer(), "measures"),
    (Unicycle(), ChainedStabilizer(3), "measures"),
    (Unicycle(), "not a law", "Controller protocol"),
    (object(), CircleStabilizer(), "Plant protocol"),
])
def test_mismatched_pairs_are_refused(plant, law, match):
    with pytest.raises((ValueError, TypeError), match=match):
        ClosedLoop(plant, law, 0.01)
    with pytest.raises((ValueError, TypeError), match=match):
        simulate(plant, law, np.zeros(3), 1.0, 0.01)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"seed": "abc"}, "seed"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"), ({"method": "heun"}, "method"),
    ({"dt": 0.0}, "dt"), ({"noise": -0.1}, "noise"), ({"feedback": "continuous"}, "feedback"),
])
def test_bad_arguments_name_the_argument(kwargs, match):
    args = {"dt": 0.01, **kwargs}
    with pytest.raises(ValueError, match=match):
        ClosedLoop(Unicycle(), CircleStabilizer(), **args)


@pytest.mark.parametrize("name", list(LAWS))
def test_a_batch_member_equals_its_single_run_bit_for_bit(name):
    """numpy rounds scalar and array operations differently; the stepper evaluates a single run as a batch of one."""
    spec = LAWS[name]
    law = spec.build(goal=(3.0, -2.0, 1.0)) if spec.has_goal else spec.build()
    plant = plant_for(law)
    rng = np.random.default_rng(5)
    base = np.array(law.reference(np.zeros((1, law.n_states)))[0].tolist() + [0.0] * (plant.n_states - 3)) \
        if spec.has_goal else np.zeros(plant.n_states)
    if name == "trailer":
        base[2:] = 1.0  # every unit along the goal heading
    q0 = base + rng.uniform(-0.4, 0.4, (4, plant.n_states))
    t_final = 200 * spec.dt
    batch = simulate(plant, law, q0, t_final, spec.dt)
    for j in range(len(q0)):
        single = simulate(plant, law, q0[j], t_final, spec.dt)
        np.testing.assert_array_equal(batch.states[:, j], single.states)
        np.testing.assert_array_equal(batch.inputs[:, j], single.inputs)
    noisy = simulate(plant, law, q0, t_final, spec.dt, noise=0.01, seed=3)
    first = simulate(plant, law, q0[0], t_final, spec.dt, noise=0.01, seed=3)  # member 0 shares the seed's noise
    np.testing.assert_array_equal(noisy.states[:, 0], first.states)
