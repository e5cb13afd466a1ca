"""The simulator: argument checks, sampling conventions, noise, recording."""

import numpy as np
import pytest

from nonholo_ctrl import CircleStabilizer, DynamicUnicycle, Unicycle, simulate


def test_zero_order_hold_convention():
    res = simulate(Unicycle(), CircleStabilizer(), [1.0, 0.5, 0.2], 0.1, 0.01, method="exact")
    assert res.time.shape == (11,) and res.states.shape == (11, 3) and res.inputs.shape == (11, 2)
    cart = Unicycle()
    for i in range(10):
        np.testing.assert_allclose(cart.step(0, res.states[i], res.inputs[i], 0.01), res.states[i + 1], atol=1e-15)
    law = CircleStabilizer()
    np.testing.assert_allclose(np.stack(law(res.states), -1), res.inputs, atol=1e-15)


def test_noise_is_seeded_and_only_in_measurements():
    kw = dict(method="euler", noise=0.05, seed=4)
    a = simulate(Unicycle(), CircleStabilizer(), [-0.05, 1, np.pi / 2], 1.0, 0.005, **kw)
    b = simulate(Unicycle(), CircleStabilizer(), [-0.05, 1, np.pi / 2], 1.0, 0.005, **kw)
    np.testing.assert_array_equal(a.states, b.states)
    err = a.measurements - a.states
    assert 0.04 < err.std() < 0.06
    c = simulate(Unicycle(), CircleStabilizer(), [-0.05, 1, np.pi / 2], 1.0, 0.005, method="euler", noise=0.05, seed=5)
    assert np.abs(c.states - a.states).max() > 1e-3


def test_record_every_keeps_last_sample():
    res = simulate(Unicycle(), CircleStabilizer(), [1, 1, 0], 1.0, 0.01, record_every=30)
    np.testing.assert_allclose(res.time, [0, 0.3, 0.6, 0.9, 1.0])
    full = simulate(Unicycle(), CircleStabilizer(), [1, 1, 0], 1.0, 0.01)
    np.testing.assert_allclose(res.states[-1], full.states[-1], atol=0)


def test_dynamic_plant_measures_configuration_only():
    res = simulate(DynamicUnicycle(), CircleStabilizer(), [-0.05, 1, np.pi / 2, 0, 0], 1.0, 0.005, method="rk4")
    assert res.states.shape[-1] == 5 and res.measurements.shape[-1] == 3 and res.a.shape == (201,)


@pytest.mark.parametrize("kwargs, name", [
    ({"dt": 0.0}, "dt"), ({"dt": -1.0}, "dt"), ({"dt": np.nan}, "dt"), ({"t_final": 0.0}, "t_final"),
    ({"q0": [np.nan, 0, 0]}, "q0"), ({"q0": [0, 0, np.inf]}, "q0"), ({"q0": [0, 0]}, "q0"),
    ({"method": "heun"}, "method"), ({"feedback": "magic"}, "feedback"), ({"noise": -0.1}, "noise"),
    ({"noise": [0.1, 0.1]}, "noise"), ({"record_every": 0}, "record_every"),
    ({"feedback": "continuous", "method": "exact"}, "continuous"),
])
def test_bad_arguments(kwargs, name):
    args = dict(q0=[1.0, 1.0, 0.0], t_final=1.0, dt=0.01)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        simulate(Unicycle(), CircleStabilizer(), **args)
