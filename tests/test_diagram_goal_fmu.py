"""Diagram FMUs of the blocks exported since issue 23's follow-up: every law with its goal on inputs
(goal_inputs=True: circle, polar, pomet, trailer), every plant integrated by "euler" and by "rk4" (unicycle,
dynamic_unicycle, car_trailers, chained_system), and the path follower in an FMU started at t0 != 0. Each equals
ct.input_output_response of the same diagram to 1e-12 (here: bit for bit) in FMI 2 and 3, loaded by fmpy."""

import shutil

import control as ct
import numpy as np
import pytest
from diagram_goal_support import DT, INTEGRATED, LOOPS, goal_case, goal_diagram, restricted
from fmpy import read_model_description
from fmpy.validation import validate_fmu, validate_model_description

from nonholo_ctrl.fmi import export
from nonholo_ctrl.fmi.diagram import analyse
from nonholo_ctrl.fmi.host import FmuInstance

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not found")
N = 500
T0 = 1.25


@pytest.fixture(scope="session")
def goal_fmus(tmp_path_factory):
    """goal_fmus(version) -> the FMU of the whole goal_diagram(), compiled once a session per version."""
    folder, paths = tmp_path_factory.mktemp("goal_fmus"), {}

    def get(version):
        if version not in paths:
            paths[version] = export(goal_diagram(), folder / f"goals-fmi{version}.fmu", fmi_version=version)
        return paths[version]
    return get


@pytest.fixture(scope="session")
def goal_reference():
    """(x0, u, ct.input_output_response outputs) of the whole diagram from t = 0 over N steps, once a session."""
    system = goal_diagram()
    x0, u = goal_case(N)
    resp = ct.input_output_response(system, DT * np.arange(N), u, initial_state=x0)
    return x0, u, np.asarray(resp.outputs).reshape(system.noutputs, N)


def _run(path, x0, u, t0=0.0):
    """The FMU through fmpy from ``t0``: outputs (n_outputs, n_steps) at every communication point."""
    d = analyse(goal_diagram())
    inst = FmuInstance(path, start_time=t0, init=dict(zip(d.starts, map(float, x0), strict=True)))
    try:
        got = np.zeros((len(d.outputs), u.shape[1]))
        for k in range(u.shape[1]):
            inst.set_many(list(d.inputs), u[:, k])
            got[:, k] = inst.get(*d.outputs)
            inst.step()
        return got
    finally:
        inst.free()


def test_the_diagram_holds_every_newly_exportable_kind():
    """Four goal laws with goal_inputs and the eight plant/method pairs beyond "exact"."""
    d = analyse(goal_diagram())
    leaves = {leaf.name: leaf for leaf in d.leaves}
    goal_laws = sorted(leaf.info["spec"].name for leaf in d.leaves if leaf.kind == "law" and leaf.info["goal_inputs"])
    assert goal_laws == sorted(["circle", "polar", "pomet", "trailer"]) and len(LOOPS) == 4
    pairs = sorted((leaves[name].info["spec"].name, method) for name, method in INTEGRATED)
    assert pairs == sorted((p, m) for p in ("unicycle", "dynamic_unicycle", "car_trailers", "chained_system")
                           for m in ("euler", "rk4"))


@pytest.mark.parametrize("version", [2, 3])
def test_the_fmu_validates_and_declares_the_goal_inputs(goal_fmus, version):
    """fmpy's validation (strict names and model structure) is clean; a goal law's commands depend on its three
    goal inputs (the law's direct feedthrough; its pose comes from the plant), the plants' outputs on no input; the
    goal inputs carry the units of the law's goal parameters."""
    path = goal_fmus(version)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert validate_model_description(md, validate_variable_names=True, validate_model_structure=True) == []
    declared = {u.variable.name: sorted(x.name for x in u.dependencies) for u in md.outputs}
    for law in LOOPS:
        assert declared[f"{law}_v"] == declared[f"{law}_w"] == sorted(f"{law}_g{s}" for s in ("x", "y", "th"))
    assert not any(deps for name, deps in declared.items() if not name.endswith(("_v", "_w")))
    units = {v.name: (v.declaredType.unit if v.declaredType is not None else v.unit) for v in md.modelVariables}
    assert [units[f"gp_g{s}"] for s in ("x", "y", "th")] == ["m", "m", "rad"]


@pytest.mark.parametrize("version", [2, 3])
def test_goal_laws_and_integrated_plants_equal_input_output_response(goal_fmus, goal_reference, version):
    """500 steps with goals that jump every 1.25 s and random inputs to the open plants: every output of the FMU
    equals python-control's to 1e-12 (the C repeats numpy's operations: 0.0 measured), and every output moves."""
    x0, u, ref = goal_reference
    got = _run(goal_fmus(version), x0, u)
    assert got.shape == ref.shape
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    assert np.all(np.ptp(ref, axis=1) > 1e-5)


def test_the_fmu_reads_the_goal_inputs(goal_fmus, goal_reference):
    """The goals held at their first values give every goal law other commands (by more than 1e-3)."""
    x0, u, ref = goal_reference
    system = goal_diagram()
    goal_rows = [j for j, s in enumerate(system.input_labels) if "_g" in s]
    held = u.copy()
    held[goal_rows] = u[goal_rows, :1]
    got = _run(goal_fmus(2), x0, held)
    commands = [i for i, s in enumerate(system.output_labels) if s.endswith(("_v", "_w")) and s[:2] in LOOPS]
    assert len(commands) == 8 and np.min(np.max(np.abs(got[commands] - ref[commands]), axis=1)) > 1e-3


@pytest.mark.slow
def test_every_method_differs_from_the_exact_step_over_the_run(goal_reference):
    """Every Euler or RK4 plant's outputs differ from those of the same diagram with exact plants by more than 100
    times the tolerance above (the RK4 models' own step takes 3 pieces, the block's rk4 one; the chained system of
    dimension 6, where RK4 is not exact), so the equality tells the methods apart."""
    x0, u, ref = goal_reference
    system = goal_diagram()
    exact, _ = analyse(goal_diagram(method="exact")).simulate(N, u, x0)
    for name, _ in INTEGRATED:
        rows = [i for i, s in enumerate(system.output_labels) if s.startswith(name[:3])]
        assert np.max(np.abs(exact[rows] - ref[rows])) > 1e-10, name


def test_a_diagram_fmu_started_at_t0_runs_as_python_control_from_t0(goal_fmus):
    """From t0 = 1.25 s with the path follower started at t0 (its initial_state(q0, t0)), 300 steps: the outputs
    of the path follower loop and of the time-varying pomet loop equal python-control's run of their sub-diagram
    over t0 + k dt to 1e-12; the same FMU from t = 0 with that state runs differently (the laws read the time)."""
    n = 300
    system, part = goal_diagram(), goal_diagram(("gm", "pf"))
    x0, u = goal_case(n, T0)
    px, pu, rows = restricted(system, part, x0, u)
    resp = ct.input_output_response(part, T0 + DT * np.arange(n), pu, initial_state=px)
    ref = np.asarray(resp.outputs).reshape(part.noutputs, n)
    got = _run(goal_fmus(2), x0, u, T0)
    np.testing.assert_allclose(got[rows], ref, rtol=0, atol=1e-12)
    from_zero = _run(goal_fmus(2), x0, u)
    assert np.max(np.abs(from_zero[rows] - ref)) > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_the_whole_diagram_from_t0_equals_input_output_response_over_1000_steps(goal_fmus, version):
    """Every loop and open plant from t0 = 1.25 s over 1,000 steps, FMI 2 and 3."""
    n = 1000
    system = goal_diagram()
    x0, u = goal_case(n, T0, seed=1)
    resp = ct.input_output_response(system, T0 + DT * np.arange(n), u, initial_state=x0)
    got = _run(goal_fmus(version), x0, u, T0)
    np.testing.assert_allclose(got, np.asarray(resp.outputs), rtol=0, atol=1e-12)
