"""blocks.expression and blocks.rate_limiter: closed forms, tunable params, one-line errors."""

import math

import control as ct
import numpy as np
import pytest

from nonholo_ctrl import blocks

DT = 0.01


def pendulum():
    return blocks.expression("pend", DT, states=["th", "w"], inputs=["tau"], outputs=["y", "e"],
                             update={"th": "th + 0.01*w", "w": "w + 0.01*(-g*sin(th) + tau)"},
                             output=["th**2 + 0.5*tau", "cos(th)*g"], params={"g": 9.81})


def test_expression_block_steps_as_its_equations_with_params_from_python_control():
    time = DT * np.arange(200)
    tau = np.sin(time)
    resp = ct.input_output_response(pendulum(), time, tau, initial_state=[0.3, 0.0], params={"pend.g": 2.0})
    th, w = 0.3, 0.0
    for k in range(200):
        assert resp.outputs[0, k] == pytest.approx(th * th + 0.5 * tau[k], rel=1e-15, abs=1e-15)
        assert resp.outputs[1, k] == pytest.approx(math.cos(th) * 2.0, rel=1e-15)
        th, w = th + 0.01 * w, w + 0.01 * (-2.0 * math.sin(th) + tau[k])
    kernel = pendulum().outfcn.__self__
    assert kernel.feedthrough == (("tau",), ())
    assert kernel.constants == (0.01, -0.01, 0.5)  # the literals reach the program as written


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"update": ["th + q", "w"]}, "expression block 'pend', update 'th': column 6: name 'q' is not allowed"),
    ({"update": ["abs(th)", "w"]}, "update 'th': column 1: function 'abs' cannot be called"),
    ({"update": ["th**0.3", "w"]}, "update 'th': the exponent 0.3 is neither an integer nor a half in 'th**0.3'"),
    ({"update": ["th"]}, "update of expression block 'pend' must give 2 expressions (for ['th', 'w']), got 1"),
    ({"output": {"z": "th"}}, "must give one expression for each of ['y']; unknown ['z']"),
    ({"inputs": ["th"]}, "expression block 'pend': 'th' is used for more than one of states, inputs, params"),
    ({"states": ["th", "int"]}, "states of expression block 'pend': 'int' is not a name"),
    ({"params": {"g": "heavy"}}, "params of expression block 'pend': g = 'heavy' is not a number"),
])
def test_expression_errors_are_one_line_naming_the_expression(kwargs, message):
    spec = {"states": ["th", "w"], "inputs": ["tau"], "outputs": ["y"], "update": ["th + w", "w"],
            "output": ["th"], "params": {"g": 1.0}, **kwargs}
    with pytest.raises(ValueError) as exc:
        blocks.expression("pend", DT, **spec)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_rate_limiter_ramps_at_its_rates_and_takes_rates_from_params():
    time = DT * np.arange(100)
    target = np.vstack([np.ones(100), -np.ones(100)])
    limiter = blocks.rate_limiter(DT, rates=[2.0, 10.0])
    resp = ct.input_output_response(limiter, time, target)
    k = np.arange(100)
    np.testing.assert_allclose(resp.outputs[0], np.minimum(2.0 * DT * (k + 1), 1.0), atol=1e-12)
    np.testing.assert_allclose(resp.outputs[1], -np.minimum(10.0 * DT * (k + 1), 1.0), atol=1e-12)
    resp = ct.input_output_response(limiter, time, target, params={"rate_limiter.rates": [1.0, 1.0]})
    np.testing.assert_allclose(resp.outputs[1], -np.minimum(DT * (k + 1), 1.0), atol=1e-12)
    assert limiter.output_labels == ["v_limited", "omega_limited"]
    with pytest.raises(ValueError, match="rates must be non-negative, one per signal"):
        blocks.rate_limiter(DT, rates=[1.0, -1.0])
    with pytest.raises(ValueError, match=r"rate_limiter.rates must be non-negative"):
        ct.input_output_response(limiter, time, target, params={"rate_limiter.rates": [1.0]})
