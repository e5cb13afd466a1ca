"""Cart models: exact hold step (3.1), wheel map (3.3), wheel-gain error (3.4.3), torque extension (3.4.4)."""

import numpy as np
import pytest

from nonholo_ctrl.models.integrators import rk4_step
from nonholo_ctrl.models.unicycle import DynamicUnicycle, Unicycle


def test_exact_step_matches_fine_rk4_including_straight_lines():
    cart = Unicycle()
    rng = np.random.default_rng(7)
    q = rng.uniform(-3, 3, size=(200, 3))
    u = np.column_stack([rng.uniform(-2, 2, 200), rng.uniform(-4, 4, 200)])
    u[:40, 1] = 0.0  # omega = 0 exactly
    u[40:60, 1] = 1e-12  # omega -> 0
    dt = 0.05
    exact = cart.step(0.0, q, u, dt)
    fine = rk4_step(cart.f, 0.0, q, u, dt, substeps=1000)
    np.testing.assert_allclose(exact, fine, rtol=0, atol=1e-12)


def test_wheel_map_round_trip_and_gain_error_matrix():
    cart = Unicycle(axle_half_length=1.0, wheel_gains=(1.2, 1.0))
    np.testing.assert_allclose(cart.input_error, [[1.1, 0.1], [0.1, 1.1]], atol=1e-15)
    u = np.array([[0.3, -0.7], [1.0, 2.0]])
    np.testing.assert_allclose(cart.from_wheels(cart.to_wheels(u)), u, atol=1e-15)
    c2 = Unicycle(axle_half_length=0.25)
    wheels = c2.to_wheels([1.0, 2.0])
    np.testing.assert_allclose(wheels, [1.5, 0.5])  # v1 = v + c w, v2 = v - c w
    np.testing.assert_allclose(c2.applied_input([1.0, 2.0]), [1.0, 2.0])


def test_dynamic_unicycle_tracks_constant_reference():
    plant = DynamicUnicycle(10.0, 10.0)
    q = np.zeros(5)
    for i in range(400):
        q = plant.step(i * 0.005, q, np.array([0.5, 0.2]), 0.005)
    # v_r(t) = v (1 - exp(-k1 t)) at t = 2
    assert q[3] == pytest.approx(0.5 * (1 - np.exp(-20)), rel=1e-9)
    assert q[4] == pytest.approx(0.2 * (1 - np.exp(-20)), rel=1e-9)
    assert plant.output(q).shape == (3,)


@pytest.mark.parametrize("kwargs, name", [
    ({"axle_half_length": 0.0}, "axle_half_length"),
    ({"axle_half_length": np.nan}, "axle_half_length"),
    ({"wheel_gains": (1.0, -1.0)}, "wheel_gains"),
    ({"wheel_gains": (1.0,)}, "wheel_gains"),
])
def test_unicycle_bad_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Unicycle(**kwargs)


def test_dynamic_unicycle_bad_gain():
    with pytest.raises(ValueError, match="k1"):
        DynamicUnicycle(k1=0.0)
    with pytest.raises(ValueError, match="substeps"):
        DynamicUnicycle(substeps=0)
