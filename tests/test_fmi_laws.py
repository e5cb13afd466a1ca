"""Law FMUs (FMI 2.0 and 3.0, gcc-compiled, loaded by fmpy) against the Python laws, point-wise and in closed loop."""

import numpy as np
import pytest
from fmi_support import (
    CART_LAWS,
    EXPORTS,
    VERSIONS,
    cart_states,
    chained_states,
    fmu_inputs,
    fmu_outputs,
    python_model,
    trailer_states,
)
from scipy.integrate import quad

from nonholo_ctrl import registry
from nonholo_ctrl.fmi.host import FmuInstance
from nonholo_ctrl.registry import plant_for
from nonholo_ctrl.simulate import simulate


def _outputs(inst, names_in, names_out, q) -> np.ndarray:
    out = np.empty((len(q), len(names_out)))
    for i, qi in enumerate(q):
        inst.set_many(names_in, qi)
        out[i] = inst.get(*names_out)
    return out


def _states(name, law) -> np.ndarray:
    if name in CART_LAWS:
        return cart_states(getattr(law, "goal", np.zeros(3)))
    if name == "trailer":
        return trailer_states(law.n, law.goal)
    return chained_states(law.n_measurements)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", list(registry.LAWS))
def test_law_outputs_equal_python(fmus, name, version):
    """10^4 states (cart laws: x_e = 0, alpha = -pi, the goal, 1e-15 from it; chained laws: 0, 1e-15, tiny z,
    x1 = 0; trailer: the goal, 1e-15 from it, outside the domain, below the margin guard, beyond the speed
    bound): |FMU - Python| <= 1e-12 (1 + |u|)."""
    law = python_model(name)
    q = _states(name, law)
    # time-varying laws at t0 = 2 s (the FMU's start time), where f(t) != 0: u1 = k f(t) is not trivially 0
    t0 = 0.0 if name in ("circle", "polar", "path_follower") else 2.0
    inst = FmuInstance(fmus[name, version], start_time=t0)
    out = _outputs(inst, fmu_inputs(law), fmu_outputs(law), q)
    # the trailer law refuses to *start* outside its domain; its initial state is the chained law's (0, 0)
    xc0 = np.zeros(q.shape[:-1] + (2,)) if name == "trailer" else law.initial_state(q)
    ref = law.output(t0, xc0, q)
    close = np.all(np.abs(out - ref) <= 1e-12 * (1.0 + np.abs(ref)), axis=-1)
    if name in CART_LAWS:
        # On the cuts of atan2-based angles (alpha = -pi, polar's |alpha| = pi/2) one ulp decides the branch, and
        # numpy's SIMD arctan2 and glibc's atan2 differ by an ulp on a few states: there the FMU must equal the
        # Python law's one-sided limit (theta moved by 2e-13 to either side), on at most 0.1 % of the states.
        if name in ("circle", "path_follower"):  # alpha = -pi exactly on the goal's axes: no ulp can differ
            assert np.all(close[900:1000])
        cut = np.flatnonzero(~close)
        assert len(cut) <= len(q) // 1000, len(cut)
        for i in cut:
            sides = [law.output(0.0, law.initial_state(q[i]), q[i] + [0, 0, d]) for d in (-2e-13, 2e-13)]
            assert min(np.max(np.abs(out[i] - side)) for side in sides) <= 1e-10, (q[i], out[i], ref[i])
        close[cut] = True
        assert np.all(close[1000:1100])  # the goal and 1e-15 from it are never on a cut
    assert np.all(close)
    if name in ("circle", "polar", "path_follower"):
        assert np.all(out[1000:1100, 0] == ref[1000:1100, 0])  # at and 1e-15 from the goal: the same v
    if name == "trailer":
        assert np.all(out[100:300] == 0.0)  # outside the domain and at or below the margin guard the car stops
        assert np.sum(np.abs(out[:, 0]) == law.max_speed) > 10  # the speed bound is active on some states
    inst.free()


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ["pomet", "teel_murray_walsh"])
def test_time_varying_law_follows_counted_time(fmus, name, version):
    """A time-varying law after 123 steps is evaluated at t = 123 dt (counted, not summed)."""
    law = python_model(name)
    inst = FmuInstance(fmus[name, version])
    q = np.linspace(-0.4, 0.3, law.n_measurements)
    inst.set_many(fmu_inputs(law), q)
    for _ in range(123):
        inst.step()
    t = 123 * EXPORTS[name]["dt"]
    assert inst.get("time")[0] == t
    np.testing.assert_allclose(inst.get(*fmu_outputs(law)), law.output(t, law.initial_state(q), q), rtol=0,
                               atol=1e-12)
    inst.free()


CLOSED_LOOP = {  # name: (start, t_final): the circle law into its terminal mode, a path with two cusps, the run of
    # section 6.7, 1-trailer parking
    "circle": ((-0.05 + 0.3, 1.0 - 0.2, np.pi / 2 + 0.7), 10.0),
    "path_follower": ((0.0, 0.0, 0.0), 30.0),
    "chained": ((0.0, -0.1, 0.1, 1.0), 60.0),
    "trailer": ((0.5, 0.7, 0.2, 0.2), 60.0),
}


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", list(CLOSED_LOOP))
def test_closed_loop_fmu_law_with_python_plant_equals_simulate(fmus, name, version):
    """FMU law + Python plant (exact/RK4 step) over the whole run = ``simulate``: states and inputs to 1e-12 and
    the same controller state (path index / latched k, switching times) at every sample."""
    law = python_model(name)
    plant = plant_for(law)
    q0, t_final = CLOSED_LOOP[name]
    dt = EXPORTS[name]["dt"]
    res = simulate(plant, law, q0, t_final, dt)
    inst = FmuInstance(fmus[name, version])
    locals_ = list(law.state_names)  # the FMU's local variables are the law's controller state
    q = np.asarray(q0, dtype=float)[None]  # the plant stepped as simulate steps a single run: a batch of one
    states, inputs, cstates = [], [], []
    for i in range(len(res.time)):
        t = i * dt
        inst.set_many(fmu_inputs(law), plant.output(q)[0])
        states.append(q[0])
        cstates.append(inst.get(*locals_))
        u = inst.get(*fmu_outputs(law))
        inputs.append(u)
        if i == len(res.time) - 1:
            break
        inst.step()
        q = plant.step(t, q, u[None], dt)
    states, inputs, cstates = np.array(states), np.array(inputs), np.array(cstates)
    # The symbolic parts are one program for numpy and C (nonholo_ctrl.straight_line), tan is sin/cos and the
    # root of (6.57) is glibc's pow on both sides: the FMU follows simulate's run, switching at the same samples.
    tol = 1e-12
    np.testing.assert_allclose(states, res.states, rtol=0, atol=tol)
    np.testing.assert_allclose(inputs, res.inputs, rtol=0, atol=tol)
    np.testing.assert_allclose(cstates, res.controller_states, rtol=0, atol=tol)
    q, xc, single = np.asarray(q0, dtype=float)[None], law.initial_state(np.asarray(q0, dtype=float)), [q0]
    for i in range(len(res.time) - 1):
        y = plant.output(q)[0]
        u = law.output(i * dt, xc, y)
        xc = law.update(i * dt, xc, y)
        q = plant.step(i * dt, q, u[None], dt)
        single.append(q[0])
    np.testing.assert_allclose(states, np.array(single), rtol=0, atol=1e-12)
    switches = np.flatnonzero(np.diff(cstates[:, 0]) != 0)
    assert len(switches) >= (1 if name == "circle" else 2)
    assert np.array_equal(switches, np.flatnonzero(np.diff(res.controller_states[:, 0]) != 0))
    if "terminal" in locals_:  # the terminal mode (hysteresis) was entered during the run
        assert cstates[-1, locals_.index("terminal")] == 1.0
    inst.free()


def _default_plant(name, law):
    from nonholo_ctrl.models import ChainedSystem, Unicycle

    if name == "path_follower":
        return Unicycle()
    if name == "chained":
        return ChainedSystem(law.n)
    return law.plant


@pytest.mark.parametrize("version", VERSIONS)
def test_path_follower_fmu_bounds_the_turn_rate_as_python(fmus, version):
    """Measurement noise (sigma = 1e-3) puts samples millimetres from points of the Reeds-Shepp path, where
    b2 ~ 1 / |q - p_I|: the FMU, fed simulate's noisy measurements, gives simulate's inputs and
    controller states to 1e-12, with |omega| at max_turn_rate on some samples."""
    law = python_model("path_follower")
    dt = EXPORTS["path_follower"]["dt"]
    res = simulate(_default_plant("path_follower", law), law, (0.0, 0.0, 0.0), 20.0, dt, noise=1e-3, seed=0)
    inst = FmuInstance(fmus["path_follower", version])
    inputs, cstates = [], []
    for y in res.measurements[:-1]:
        inst.set_many(fmu_inputs(law), y)
        cstates.append(inst.get(*law.state_names))
        inputs.append(inst.get(*fmu_outputs(law)))
        inst.step()
    inst.free()
    inputs = np.array(inputs)
    np.testing.assert_allclose(inputs, res.inputs[: len(inputs)], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(cstates), res.controller_states[: len(inputs)], rtol=0, atol=1e-12)
    assert np.sum(np.abs(inputs[:, 1]) == law.max_turn_rate) >= 5


def _f_libm(t):
    s = np.sin(t / 2) ** 2
    return (np.tanh(2 * s) / np.tanh(2) + (np.sqrt(1 + s) - 1) / (np.sqrt(2) - 1)) / 2


#: f of each custom-f variant in numpy, and its beta = 1 / int_0^2pi f
CUSTOM_F = {
    "chained_f": (lambda t: np.sin(t / 2) ** 4, 4 / (3 * np.pi)),
    "trailer_f": (lambda t: np.sin(t / 2) ** 4, 4 / (3 * np.pi)),
    "chained_f_libm": (_f_libm, 1 / quad(_f_libm, 0, 2 * np.pi, epsabs=1e-14)[0]),
}


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("variant", list(CUSTOM_F))
def test_custom_f_given_as_an_expression_exports_and_equals_simulate(fmus, variant, version):
    """f given as text (sin(t/2)^4; one calling tanh and sqrt): the FMU evaluates the same program of f, f', f'' in
    C (libm), beta from the export, so the closed loop equals simulate to 1e-12 with the same switching samples;
    the period it was checked with cannot be changed at initialisation."""
    from fmi_support import VARIANTS

    name, kwargs = VARIANTS[variant]
    law = registry.LAWS[name].build(**{k: v for k, v in kwargs.items() if k != "dt"})
    chained = law if name == "chained" else law.chained
    f, beta = CUSTOM_F[variant]
    assert chained.f_values(1.3)[0] == pytest.approx(f(1.3), rel=1e-15)
    assert chained.beta == pytest.approx(beta, rel=1e-12)
    plant = _default_plant(name, law) if name == "chained" else plant_for(law)
    q0 = CLOSED_LOOP[name][0]
    res = simulate(plant, law, q0, 40.0, kwargs["dt"])
    inst = FmuInstance(fmus[variant, version])
    q = np.asarray(q0, dtype=float)[None]
    states, cstates = [], []
    for i in range(len(res.time)):
        inst.set_many(fmu_inputs(law), plant.output(q)[0])
        states.append(q[0])
        cstates.append(inst.get(*law.state_names))
        u = inst.get(*fmu_outputs(law))
        if i == len(res.time) - 1:
            break
        inst.step()
        q = plant.step(i * kwargs["dt"], q, u[None], kwargs["dt"])
    inst.free()
    np.testing.assert_allclose(np.array(states), res.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(cstates), res.controller_states, rtol=0, atol=1e-12)
    assert len(np.flatnonzero(np.diff(res.controller_states[:, 0]) != 0)) >= 2
    other = FmuInstance(fmus[variant, version], initialize=False)
    with pytest.raises(RuntimeError, match="ExitInitializationMode returned Error"):
        other.initialize(period=3.0)
    assert any("invalid parameter period = 3: is fixed at export with the custom f" in m for m in other.messages)
    other.free()
