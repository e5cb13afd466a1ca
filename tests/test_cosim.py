"""Co-simulation (``nonholo_ctrl.fmi.cosimulate``): FMU and Python controllers and plants in any mix against
``simulate``, the two stepping orders against hand-written loops, multi-rate sampling, FMU errors."""

import logging
import os
import re

import numpy as np
import pytest
from fmi_support import EXPORTS, python_model

from nonholo_ctrl import registry
from nonholo_ctrl.cosim import components as comps
from nonholo_ctrl.experiments import chapter4, chapter6
from nonholo_ctrl.fmi import Fmu, cosimulate
from nonholo_ctrl.fmi.host import FmuInstance
from nonholo_ctrl.simulate import simulate

CIRCLE_Q0 = (-0.05 + 0.3, 1.0 - 0.2, np.pi / 2 + 0.7)  # the thesis start (-0.05, 1, pi/2) in the goal's frame


def _case(name):
    """(law FMU key, plant FMU key, Python law, Python plant, q0, t_final, dt) of the four loops."""
    if name == "circle":
        return "circle", "unicycle", python_model("circle"), python_model("unicycle"), CIRCLE_Q0, 10.0, 0.005
    if name == "corridor":
        return ("corridor", "unicycle_nominal", chapter4.corridor_follower(), registry.PLANTS["unicycle"].build(),
                chapter4.CORRIDOR_Q0, 25.0, chapter4.DT)
    if name == "chained4":
        return ("chained", "chained_system4", python_model("chained"), registry.PLANTS["chained_system"].build(n=4),
                chapter6.THESIS_X0, 60.0, chapter6.THESIS_DT)
    law = registry.LAWS["trailer"].build(lengths=(1.0, 0.8))
    plant = registry.PLANTS["car_trailers"].build(lengths=(1.0, 0.8), substeps=EXPORTS["car_trailers"]["substeps"])
    return "trailer2", "car_trailers", law, plant, (0.0, 0.5, 0.0, 0.0, 0.0), 60.0, 0.05


CASES = ("circle", "corridor", "chained4", "trailer2")


def _assert_same(res, ref, tol):
    assert res.states.shape == ref.states.shape
    np.testing.assert_allclose(res.time, ref.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.states, ref.states, rtol=0, atol=tol)
    np.testing.assert_allclose(res.inputs, ref.inputs, rtol=0, atol=tol)
    np.testing.assert_allclose(res.measurements, ref.measurements, rtol=0, atol=tol)
    np.testing.assert_allclose(res.controller_states, ref.controller_states, rtol=0, atol=tol)


@pytest.mark.parametrize("mix", ["fmu-fmu", "python-fmu", "fmu-python"])
@pytest.mark.parametrize("case", CASES)
def test_cosimulate_equals_simulate(fmus, case, mix):
    """Each mix of controller / plant (FMU or Python) reproduces ``simulate`` to 1e-9 in states, inputs,
    measurements and controller states (switching samples included) over the whole run."""
    law_key, plant_key, law, plant, q0, t_final, dt = _case(case)
    ref = simulate(plant, law, q0, t_final, dt, method="exact")
    controller = fmus[law_key, 2] if mix.startswith("fmu") else law
    model = fmus[plant_key, 2] if mix.endswith("fmu") else plant
    res = cosimulate(controller, model, q0, t_final, dt)
    _assert_same(res, ref, 1e-9)
    assert res.info["order"] == "gauss-seidel"
    assert np.count_nonzero(np.diff(ref.controller_states[:, 0])) >= 1  # the run switched at least once


@pytest.mark.parametrize("version", [2, 3])
def test_fmi3_circle_loop(fmus, version):
    """FMI 3.0 law and plant FMUs go through the same master: the circle loop equals ``simulate`` to 1e-9."""
    law_key, plant_key, law, plant, q0, _, dt = _case("circle")
    ref = simulate(plant, law, q0, 2.0, dt)
    _assert_same(cosimulate(fmus[law_key, version], fmus[plant_key, version], q0, 2.0, dt), ref, 1e-9)


def _hand_fmu_loop(law_path, plant_path, q0, n, dt, order):
    """Circle and unicycle FMUs stepped by hand (fmpy host) in Gauss-Seidel or Jacobi order; plant outputs."""
    law, cart = FmuInstance(law_path, "law"), FmuInstance(plant_path, "cart", initialize=False)
    cart.initialize(**{f"{s}_start": v for s, v in zip(("x", "y", "theta"), q0, strict=True)})
    q = cart.get("x", "y", "theta")
    law.set_many(("x", "y", "theta"), q)
    u = law.get("v", "omega")  # initial values propagated: u0 = law(q0)
    cart.set_many(("v", "omega"), u)
    out = [q]
    for _ in range(n):
        if order == "gauss-seidel":
            law.set_many(("x", "y", "theta"), cart.get("x", "y", "theta"))
            cart.set_many(("v", "omega"), law.get("v", "omega"))
            law.step(), cart.step()
        else:
            law.step(), cart.step()
            q, u = cart.get("x", "y", "theta"), law.get("v", "omega")  # all outputs read, then passed on
            law.set_many(("x", "y", "theta"), q)
            cart.set_many(("v", "omega"), u)
        out.append(cart.get("x", "y", "theta"))
    law.free(), cart.free()
    return np.array(out)


def _hand_python_loop(law, plant, q0, n, dt, order):
    """The Python law (its kernel ``advance``) and plant (``step``) by hand, batch of one, in either order."""
    q = np.asarray(q0, dtype=float)[None]
    xc = law.initial_state(q)
    u, _ = law.advance(0.0, xc, q)
    y, out = q, [q[0]]
    for i in range(n):
        t = i * dt
        if order == "gauss-seidel":
            y = q
            u, xc = law.advance(t, xc, y)
            q = plant.step(t, q, u, dt)
        else:
            q_next = plant.step(t, q, u, dt)  # the plant steps with the output exchanged at t_i
            _, xc = law.advance(t, xc, y)  # the law steps from the measurement exchanged at t_i
            u_next = law.advance(t + dt, xc, y)[0]  # its output after the step, for the old measurement
            q, u, y = q_next, u_next, q_next
        out.append(q[0])
    return np.array(out)


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
def test_orders_equal_hand_written_loops(fmus, order):
    """Each order equals a hand-written loop of that order to 1e-15, both for FMU <-> FMU (fmpy host by hand) and
    Python <-> Python (kernel and step by hand); the two orders differ by more than 1e-3 (the test can fail)."""
    law_key, plant_key, law, plant, q0, _, dt = _case("circle")
    n = 400
    fmu_res = cosimulate(fmus[law_key, 2], fmus[plant_key, 2], q0, n * dt, dt, order=order)
    np.testing.assert_allclose(fmu_res.states, _hand_fmu_loop(fmus[law_key, 2], fmus[plant_key, 2], q0, n, dt, order),
                               rtol=0, atol=1e-15)
    py_res = cosimulate(law, plant, q0, n * dt, dt, order=order)
    np.testing.assert_allclose(py_res.states, _hand_python_loop(law, plant, q0, n, dt, order), rtol=0, atol=1e-15)
    other = "jacobi" if order == "gauss-seidel" else "gauss-seidel"
    assert np.max(np.abs(fmu_res.states - cosimulate(law, plant, q0, n * dt, dt, order=other).states)) > 1e-3
    np.testing.assert_allclose(fmu_res.states, py_res.states, rtol=0, atol=1e-9)


def test_jacobi_matches_the_libcosim_replica(fmus):
    """order="jacobi" is the scheme libcosim runs (tests/test_fmi_checks.py): the cart gets law(q_{i-1}), the
    first two steps law(q0), to 1e-12 over 400 steps."""
    law_key, plant_key, law, plant, q0, _, dt = _case("circle")
    res = cosimulate(fmus[law_key, 2], fmus[plant_key, 2], q0, 400 * dt, dt, order="jacobi")
    q, u_held, replica = np.asarray(q0), law.output(0.0, law.initial_state(np.asarray(q0)), q0), [q0]
    for i in range(400):
        q_next = plant.step(i * dt, q, u_held, dt)
        u_held = law.output(i * dt, law.initial_state(q), q)
        replica.append(q_next)
        q = q_next
    np.testing.assert_allclose(res.states, np.array(replica), rtol=0, atol=1e-12)


@pytest.mark.parametrize("python_law", [False, True])
def test_slow_controller_held_over_ten_plant_steps(fmus, python_law):
    """A controller at 0.05 s against a plant FMU at 0.005 s: the law held over 10 plant steps, equal to the
    hand-built reference (law ``advance`` every 10th step, plant ``step`` every step) to 1e-9."""
    law, plant = python_model("circle"), python_model("unicycle")
    controller = law if python_law else fmus["circle_slow", 2]
    res = cosimulate(controller, fmus["unicycle", 2], CIRCLE_Q0, 10.0, 0.005, controller_period=0.05)
    q = np.asarray(CIRCLE_Q0, dtype=float)[None]
    xc = law.initial_state(q)
    ref, inputs = [q[0]], []
    for i in range(2000):
        if i % 10 == 0:
            u, xc = law.advance(i * 0.005, xc, q)
        inputs.append(u[0])
        q = plant.step(i * 0.005, q, u, 0.005)
        ref.append(q[0])
    np.testing.assert_allclose(res.states, np.array(ref), rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.inputs[:-1], np.array(inputs), rtol=0, atol=1e-9)
    assert np.all(res.inputs[1:10] == res.inputs[0]) and np.any(res.inputs[10] != res.inputs[9])
    fast = simulate(plant, law, CIRCLE_Q0, 10.0, 0.005).states
    assert np.max(np.abs(fast - res.states)) > 1e-4  # holding for 0.05 s is measurably different


class _NanAfter:
    """The circle law, but its output is NaN from t_bad on (to make the plant FMU fail mid-run)."""

    def __init__(self, law, t_bad):
        self.law, self.t_bad = law, t_bad
        for attr in ("n_states", "n_inputs", "n_measurements", "state_names", "measurement_names", "command_names"):
            setattr(self, attr, getattr(law, attr))

    def initial_state(self, q0):
        return self.law.initial_state(q0)

    def output(self, t, xc, q):
        u = self.law.output(t, xc, q)
        return u * np.nan if t >= self.t_bad - 1e-12 else u

    def update(self, t, xc, q):
        return self.law.update(t, xc, q)


def _nan_step_error(cart, q0, dt) -> str:
    """The RuntimeError text of a plant instance of ``cart`` stepped at t = 0 with a NaN speed."""
    inst = cart.instantiate("plant")
    try:
        inst.initialize(0.0, dict(zip(cart.starts, q0, strict=True)))
        inst.set_inputs([np.nan, 0.0])
        with pytest.raises(RuntimeError) as err:
            inst.do_step(0.0, dt)
    finally:
        inst.close()
    return str(err.value)


def test_fmu_error_stops_the_run_and_frees_everything(fmus, monkeypatch, caplog):
    """A controller whose output turns NaN at t = 1 s is reported as the producer (FloatingPointError naming it,
    the variable and the time) before the plant FMU receives it; the same NaN given to the plant FMU by hand makes
    it return Error: RuntimeError naming the FMU, the time and its logged message; every instance freed, no unzip
    directory left (also for an FMU that fails to load)."""
    made, closed = [], []
    extract = comps.extract
    monkeypatch.setattr(comps, "extract", lambda path: made.append(extract(path)) or made[-1])
    close = comps.FmuComponent.close
    monkeypatch.setattr(comps.FmuComponent, "close", lambda self: closed.append(self.name) or close(self))
    law_key, plant_key, law, _, q0, _, dt = _case("circle")
    with pytest.raises(FloatingPointError) as err:
        cosimulate(_NanAfter(law, 1.0), fmus[plant_key, 2], q0, 2.0, dt)
    text = str(err.value)
    assert text.startswith("'controller' produced a non-finite output at t = 1 s: 'v' = ") and "'plant'" not in text
    assert closed == ["plant"]
    with Fmu(fmus[plant_key, 2]) as cart, caplog.at_level(logging.ERROR):
        text = _nan_step_error(cart, q0, dt)
    assert "'plant'" in text and "unicycle-fmi2.fmu" in text and "t = 0 s" in text
    assert "not finite (nan)" in text
    closed.remove("plant")
    assert len(made) == 2 and not any(os.path.exists(d) for d in made)
    with pytest.raises(ValueError, match="multiple of dt"):
        cosimulate(fmus[law_key, 2], fmus[plant_key, 2], q0, 1.0, 0.003)
    assert sorted(closed) == ["plant"]  # refused before anything was instantiated
    with pytest.raises(ValueError, match="steps only with its step size"):
        cosimulate(fmus[law_key, 2], fmus[plant_key, 2], q0, 1.0, 0.005, controller_period=0.05)
    assert sorted(closed) == ["controller", "plant", "plant"]
    assert not any(os.path.exists(d) for d in made)


def test_loaded_fmu_object_and_renamed_variables(fmus):
    """An :class:`Fmu` opened once runs twice (its directory removed only on close), and ``connections`` maps
    a plant's names to the registry's: renaming the cart's outputs still reproduces the plain run."""
    law_key, plant_key, law, plant, q0, _, dt = _case("circle")
    with Fmu(fmus[law_key, 2]) as fmu:
        a = cosimulate(fmu, plant, q0, 1.0, dt)
        b = cosimulate(fmu, plant, q0, 1.0, dt)
        assert fmu.unzip_dir is not None
    assert fmu.unzip_dir is None
    np.testing.assert_array_equal(a.states, b.states)
    rename = {"x": "pos_x", "theta": "yaw"}  # applied to both FMUs: they connect by the new names
    with Fmu(fmus[plant_key, 2], rename) as renamed:
        assert renamed.outputs == ("pos_x", "y", "yaw") and "pos_x_start" not in renamed.starts
        with pytest.raises(ValueError, match="does not output"):
            cosimulate(law, renamed, q0, 1.0, dt)
    fmu_fmu = cosimulate(fmus[law_key, 2], fmus[plant_key, 2], q0, 1.0, dt)
    renamed_run = cosimulate(fmus[law_key, 2], fmus[plant_key, 2], q0, 1.0, dt, connections=rename)
    np.testing.assert_array_equal(renamed_run.states, fmu_fmu.states)
    np.testing.assert_allclose(fmu_fmu.states, a.states, rtol=0, atol=1e-12)


def test_fmpy_wrapper_path_equals_fast_path(fmus):
    """Instances calling through fmpy's wrappers (Fmu(fast=False)) give the same run bit for bit, and an Error
    there (fmpy raises) is reported the same way."""
    law_key, plant_key, _, _, q0, _, dt = _case("circle")
    fast = cosimulate(fmus[law_key, 2], fmus[plant_key, 2], q0, 1.0, dt)
    with Fmu(fmus[law_key, 2], fast=False) as a, Fmu(fmus[plant_key, 2], fast=False) as b:
        slow = cosimulate(a, b, q0, 1.0, dt)
        expected = r"'plant' \(unicycle-fmi2.fmu\): fmi2\w+ returned Error at t = 0 s: input v is not finite"
        assert re.search(expected, _nan_step_error(b, q0, dt))
    np.testing.assert_array_equal(fast.states, slow.states)
    np.testing.assert_array_equal(fast.inputs, slow.inputs)


def test_status_warning_is_logged_and_error_raised(fmus, caplog):
    """A Warning status is logged with the instance, the function and the time, and the run goes on; an Error
    status raises (the FMI function stubbed to return the status)."""
    with Fmu(fmus["unicycle", 2]) as fmu:
        comp = fmu.instantiate("cart")
        try:
            comp.initialize(0.0, {"x_start": 1.0})
            name, step = comp._step_fn
            comp._step_fn = (name, lambda *args: step(*args) or 1)
            with caplog.at_level(logging.WARNING, logger="nonholo_ctrl.cosim.components"):
                comp.do_step(0.0, 0.005)
            assert "FMU cart: fmi2DoStep returned Warning at t = 0 s" in caplog.text
            assert comp.t == 0.005 and comp.outputs()[0] == 1.0
            comp._step_fn = (name, lambda *args: 3)
            with pytest.raises(RuntimeError, match=r"FMU 'cart' \(unicycle-fmi2.fmu\): fmi2DoStep returned Error at "
                                                   r"t = 0.005 s: no message logged"):
                comp.do_step(0.005, 0.005)
        finally:
            comp.close()
