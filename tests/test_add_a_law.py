"""Adding a law touches its module, its C file and its registration: the proportional posture law of
tests/fixtures/posture_p_law.py (outside the package, registered with ``registry.register``) simulates, runs natively,
runs as a python-control block and from the command line, and exports as an FMU that fmpy runs."""

import importlib
import os
import subprocess
import sys
from pathlib import Path

import control as ct
import numpy as np
import pytest
from fmpy import simulate_fmu

from nonholo_ctrl import registry
from nonholo_ctrl.blocks import law_block
from nonholo_ctrl.fmi import export
from nonholo_ctrl.fmi.host import FmuInstance
from nonholo_ctrl.simulate import simulate

FIXTURES = Path(__file__).resolve().parent / "fixtures"
ROOT = Path(__file__).resolve().parent.parent
GOAL = (1.0, 0.5, 0.0)


@pytest.fixture
def posture_p(monkeypatch):
    """The plug-in module, registered for one test."""
    monkeypatch.syspath_prepend(str(FIXTURES))
    module = importlib.import_module("posture_p_law")
    registry.register(module.SPEC)  # again after an earlier test's unregister (the module is imported once)
    yield module
    registry.unregister("posture_p")
    assert "posture_p" not in registry.LAWS


def test_the_plug_in_is_registered_and_refuses_a_second_spec_of_its_name(posture_p):
    assert registry.law_spec("posture_p") is posture_p.SPEC
    other = registry.LAWS["circle"]
    with pytest.raises(ValueError, match="'circle' is registered already"):
        registry.register(type(other)("circle", posture_p.PostureP, posture_p.PARAMS, "clash"))
    with pytest.raises(ValueError, match="not a registered plug-in"):
        registry.unregister("circle")


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_it_simulates_on_both_backends(posture_p, backend):
    law = registry.law_spec("posture_p").build(goal=GOAL)
    plant = registry.plant_for(law)
    res = simulate(plant, law, (0.0, 0.0, 0.0), 10.0, 0.01, backend=backend)
    assert res.info["backend"] == ("numpy" if backend == "numpy" else "c")
    start, end = (np.hypot(q[0] - GOAL[0], q[1] - GOAL[1]) for q in (res.states[0], res.states[-1]))
    assert end < 1e-3 * start


def test_native_and_numpy_runs_agree(posture_p):
    law = registry.law_spec("posture_p").build(k_rho=0.7, goal=GOAL)
    plant = registry.plant_for(law)
    runs = [simulate(plant, law, (-0.5, 0.2, 1.0), 5.0, 0.01, backend=b) for b in ("numpy", "c")]
    np.testing.assert_allclose(runs[1].states, runs[0].states, rtol=0, atol=1e-12)


def test_it_runs_as_a_python_control_block(posture_p):
    law = registry.law_spec("posture_p").build(goal=GOAL)
    block = law_block("posture_p", goal=GOAL)
    assert block.dt == 0.01 and block.ninputs == 3 and block.noutputs == 2
    q = np.array([[0.2, -0.3, 0.4], [-1.0, 2.0, -3.0]])
    for row in q:
        np.testing.assert_allclose(block.output(0.0, [], row), law.output(0.0, law.initial_state(row), row),
                                   rtol=0, atol=1e-15)
    res = ct.input_output_response(block, np.arange(5) * 0.01, np.tile(q[0], (5, 1)).T)
    np.testing.assert_allclose(res.outputs[:, 0], law.output(0.0, law.initial_state(q[0]), q[0]), atol=1e-15)


def test_it_exports_an_fmu_that_fmpy_runs(posture_p, tmp_path):
    law = registry.law_spec("posture_p").build(k_rho=2.0, goal=GOAL)
    path = export("posture_p", tmp_path / "posture_p.fmu", k_rho=2.0, goal=GOAL)
    q = np.array([0.3, -0.2, 0.5])
    signals = np.array([(0.0, *q), (1.0, *q)], dtype=[("time", float), ("x", float), ("y", float), ("theta", float)])
    out = simulate_fmu(str(path), stop_time=0.05, input=signals, output=["v", "omega"])
    expected = law.output(0.0, law.initial_state(q), q)
    np.testing.assert_allclose(out["v"], expected[0], rtol=1e-14)
    np.testing.assert_allclose(out["omega"], expected[1], rtol=1e-14)
    inst = FmuInstance(path, initialize=False)  # the check generated from its Param table refuses k_rho <= 0
    with pytest.raises(RuntimeError, match="ExitInitializationMode returned Error"):
        inst.initialize(k_rho=0.0)
    assert any("invalid parameter k_rho = 0: must be > 0" in m for m in inst.messages), inst.messages
    inst.free()


def test_it_runs_from_the_command_line(posture_p, tmp_path):
    env = {**os.environ, "NONHOLO_CTRL_PLUGINS": "posture_p_law",
           "PYTHONPATH": os.pathsep.join([str(FIXTURES), str(ROOT), os.environ.get("PYTHONPATH", "")])}
    csv = tmp_path / "run.csv"
    cli = [sys.executable, "-m", "nonholo_ctrl.cli"]
    proc = subprocess.run([*cli, "simulate", "--law", "posture_p", "--param", "k_rho=2", "--goal", "1,0.5,0",
                           "--start", "0,0,0", "--t-final", "3", "--csv", str(csv)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    rows = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(rows) > 100 and np.hypot(rows["x"][-1] - 1.0, rows["y"][-1] - 0.5) < 0.01
    fmu = tmp_path / "cli.fmu"
    proc = subprocess.run([*cli, "fmu", "export", "posture_p", "-o", str(fmu), "--param", "k_alpha=4"],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert fmu.stat().st_size > 0
