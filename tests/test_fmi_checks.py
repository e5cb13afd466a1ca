"""FMU conformance and robustness: fmpy validation, fmutool, libcosim, a plain C host, fmpy compile,
simulate_fmu, bad inputs and parameters, independent instances, structural constants, FMU state."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmi_support import EXPORTS, LAWS, PLANTS, VERSIONS, fmu_inputs, fmu_outputs, python_model
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu, validate_model_description

from nonholo_ctrl import registry
from nonholo_ctrl.fmi.host import FmuInstance
from nonholo_ctrl.simulate import simulate

ALL = LAWS + PLANTS


def _law(name):
    return python_model(name)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", ALL)
def test_fmpy_validation_is_clean(fmus, name, version):
    """validate_fmu and the stricter model-structure / variable-name checks report nothing; XML facts hold."""
    path = fmus[name, version]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert validate_model_description(md, validate_variable_names=True, validate_model_structure=True) == []
    assert md.defaultExperiment.stepSize == str(EXPORTS[name]["dt"]) or float(md.defaultExperiment.stepSize) == \
        EXPORTS[name]["dt"]
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    platform = "linux64" if version == 2 else "x86_64-linux"
    assert f"binaries/{platform}/{name}.so" in names
    assert "sources/cosim.c" in names and f"sources/{name}.c" in names
    assert ("sources/buildDescription.xml" in names) == (version == 3)


@pytest.mark.parametrize(("name", "version"), [(n, 2) for n in ALL] + [("circle", 3), ("trailer", 3),
                                                                         ("car_trailers", 3)])
def test_fmutool_check_passes(fmus, name, version):
    """The independent checker of fmu-manipulation-toolbox accepts each FMI 2.0 FMU (and FMI 3.0 ones)."""
    tool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    proc = subprocess.run([tool, "-input", str(fmus[name, version]), "-check"], capture_output=True, text=True,
                          timeout=120)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert f"compliant with FMI-{version}.0" in log and "No semantic error" in log, log


@pytest.mark.parametrize("version", VERSIONS)
def test_exported_symbols_are_the_fmi_api_only(fmus, version):
    """Hidden visibility: every dynamic symbol the binary defines is an fmi2*/fmi3* function."""
    with zipfile.ZipFile(fmus["circle", version]) as zf:
        so = next(n for n in zf.namelist() if n.endswith(".so"))
        data = zf.read(so)
    tmp = Path(fmus.folder) / f"symbols{version}.so"
    tmp.write_bytes(data)
    out = subprocess.run(["nm", "-D", "--defined-only", str(tmp)], capture_output=True, text=True, check=True)
    symbols = [line.split()[-1] for line in out.stdout.splitlines() if line.split()[1] in "TtDdBbRr"]
    assert symbols and all(s.startswith(f"fmi{version}") for s in symbols), symbols
    needed = subprocess.run(["readelf", "-d", str(tmp)], capture_output=True, text=True, check=True).stdout
    libs = sorted(part.split("[")[1].split("]")[0] for part in needed.splitlines() if "(NEEDED)" in part)
    assert set(libs) <= {"libc.so.6", "libm.so.6"}, libs


@pytest.mark.parametrize("name", ALL)
def test_libcosim_loads_fmi2_fmus_and_agrees(fmus, name):
    """libcosim (FMI Library) runs each FMI 2.0 FMU for 20 steps with inputs (and a plant's start) given as its
    initial values: the outputs equal the Python law (its state advanced 20 times) or 20 plant steps to 1e-12."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    dt, n = EXPORTS[name]["dt"], 20
    model = python_model(name)
    names_in, names_out = fmu_inputs(model), fmu_outputs(model)
    execution = CosimExecution.from_step_size(step_size=round(dt * 1e9))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmus[name, 2]), instance_name=name))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    vr = {v.name: v.valueReference for v in read_model_description(str(fmus[name, 2])).modelVariables}
    rng = np.random.default_rng(3)
    u = rng.uniform(-0.5, 0.5, len(names_in))
    for label, value in zip(names_in, u, strict=True):
        execution.real_initial_value(index, vr[label], float(value))
    if name in registry.PLANTS:
        q0 = rng.uniform(-0.5, 0.5, len(tuple(model.state_names)))
        for label, value in zip(tuple(model.state_names), q0, strict=True):
            execution.real_initial_value(index, vr[f"{label}_start"], float(value))
    assert execution.step(n)
    got = np.array(observer.last_real_values(index, [vr[label] for label in names_out]))
    if name in registry.PLANTS:
        ref = q0
        for i in range(n):
            ref = model.step(i * dt, ref, u, dt)
        ref = model.output(ref)
    else:
        xc = model.initial_state(u)
        for i in range(n):
            xc = model.update(i * dt, xc, u)
        ref = model.output(n * dt, xc, u)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_libcosim_coupled_loop_is_jacobi(fmus):
    """Circle law and unicycle FMUs (FMI 2.0) connected in libcosim: libcosim steps both from the values exchanged
    at the previous communication point (Jacobi), so the cart receives the law's output for the state one sample
    earlier (for the first step, the initial exchange). That replica matches to 1e-12; ``simulate`` (the law
    sees the current state) differs measurably."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    dt, n = EXPORTS["circle"]["dt"], 400
    law, cart = python_model("circle"), python_model("unicycle")
    execution = CosimExecution.from_step_size(step_size=round(dt * 1e9))
    li = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["circle", 2]), instance_name="law"))
    ci = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["unicycle", 2]), instance_name="cart"))
    lv = {v.name: v.valueReference for v in read_model_description(str(fmus["circle", 2])).modelVariables}
    cv = {v.name: v.valueReference for v in read_model_description(str(fmus["unicycle", 2])).modelVariables}
    q0 = np.array([-0.05, 1.0, np.pi / 2]) + np.array(EXPORTS["circle"]["goal"])
    for label, value in zip(("x", "y", "theta"), q0, strict=True):
        execution.real_initial_value(ci, cv[f"{label}_start"], float(value))
        execution.connect_real_variables(ci, cv[label], li, lv[label])
    for label in ("v", "omega"):
        execution.connect_real_variables(li, lv[label], ci, cv[label])
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    for label in ("x", "y", "theta"):
        observer.start_time_series(ci, cv[label], CosimVariableType.REAL)
    assert execution.step(n)
    got = np.stack([observer.time_series_real_samples(ci, cv[label], from_step=0, sample_count=n + 1)[2]
                    for label in ("x", "y", "theta")], axis=-1)
    q, u_held, jacobi = q0, law.output(0.0, law.initial_state(q0), q0), [q0]
    for i in range(len(got) - 1):
        q_next = cart.step(i * dt, q, u_held, dt)
        u_held = law.output(i * dt, law.initial_state(q), q)  # what the exchange after this step delivers
        jacobi.append(q_next)
        q = q_next
    np.testing.assert_allclose(got, np.array(jacobi), rtol=0, atol=1e-12)
    sampled = simulate(cart, law, q0, (len(got) - 1) * dt, dt).states
    assert np.max(np.abs(got - sampled)) > 1e-3


C_HOST = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String name, fmi2Status s, fmi2String cat, fmi2String msg, ...) {
    (void)e; (void)cat; fprintf(stderr, "[%s %d] %s\n", name, (int)s, msg);
}
#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(lib, #f); if (!f) { fprintf(stderr, "no %s\n", #f); return 2; }
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference in[3], out[2];
    fmi2Real q[3], u[2], dt = atof(argv[3]);
    int i, steps = atoi(argv[4]);
    if (!lib || argc < 11) { fprintf(stderr, "usage\n"); return 2; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep) LOAD(fmi2FreeInstance)
    for (i = 0; i < 3; i++) { in[i] = (fmi2ValueReference)atoi(argv[5 + i]); q[i] = 0.5 * (i + 1) - 0.8; }
    for (i = 0; i < 2; i++) out[i] = (fmi2ValueReference)atoi(argv[8 + i]);
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2True);
    if (!c || fmi2SetupExperiment(c, fmi2False, 0, 0.0, fmi2False, 0) || fmi2EnterInitializationMode(c) ||
        fmi2ExitInitializationMode(c)) return 3;
    for (i = 0; i < steps; i++) {
        if (fmi2SetReal(c, in, 3, q) || fmi2GetReal(c, out, 2, u) || fmi2DoStep(c, i * dt, dt, fmi2True)) return 4;
        printf("%.17g %.17g\n", u[0], u[1]);
        q[0] += 0.01 * u[0]; q[2] += 0.01 * u[1];  /* a crude plant: Euler in x and theta only */
    }
    fmi2FreeInstance(c);
    (void)argv[10];
    return 0;
}
"""


def test_plain_c_host_steps_a_law_fmu(fmus, tmp_path):
    """A C program (dlopen, no Python in the process) instantiates the circle FMU and steps it 50 times."""
    path = fmus["circle", 2]
    with zipfile.ZipFile(path) as zf:
        zf.extractall(tmp_path / "fmu")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    (tmp_path / "host.c").write_text(C_HOST)
    exe = tmp_path / "host"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path / "fmu" / "sources"),
                    str(tmp_path / "host.c"), "-o", str(exe), "-ldl"], check=True, capture_output=True)
    n, dt = 50, EXPORTS["circle"]["dt"]
    proc = subprocess.run([str(exe), str(tmp_path / "fmu" / "binaries" / "linux64" / "circle.so"), md.guid, str(dt),
                           str(n), *(str(vr[s]) for s in ("x", "y", "theta", "v", "omega")), "x"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    got = np.loadtxt(proc.stdout.splitlines())
    law = _law("circle")
    q = np.array([0.5 * (i + 1) - 0.8 for i in range(3)])
    for i in range(n):
        u = law.output(i * dt, law.initial_state(q), q)
        np.testing.assert_allclose(got[i], u, rtol=0, atol=1e-12)
        q = q + np.array([0.01 * u[0], 0.0, 0.01 * u[1]])


@pytest.mark.parametrize(("name", "version"), [("circle", 2), ("circle", 3), ("trailer", 3)])
def test_fmpy_compile_rebuilds_from_sources(fmus, tmp_path, name, version):
    """The binary removed, ``fmpy compile`` (CMake, <SourceFiles> / buildDescription.xml) rebuilds a working FMU,
    also from the sympy-generated C of the trailer law."""
    src = fmus[name, version]
    bare = tmp_path / f"bare{version}.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bare, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item.filename))
    fmpy_cli = shutil.which("fmpy") or str(Path(sys.executable).parent / "fmpy")
    proc = subprocess.run([fmpy_cli, "compile", str(bare)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    inst = FmuInstance(bare)
    law = _law(name)
    q = np.linspace(0.2, -0.4, law.n_measurements) + np.resize(getattr(law, "goal", 0.0), law.n_measurements)
    inst.set_many(fmu_inputs(law), q)
    np.testing.assert_allclose(inst.get(*fmu_outputs(law)), law.output(0.0, law.initial_state(q), q), atol=1e-12,
                               rtol=1e-12)
    inst.free()


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", LAWS)
def test_simulate_fmu_runs_each_law_with_input_signals_at_dt(fmus, name, version):
    """fmpy.simulate_fmu with an input table: output rows every dt, each the law for the input fmpy applied."""
    dt = EXPORTS[name]["dt"]
    law = _law(name)
    names_in, names_out = fmu_inputs(law), fmu_outputs(law)
    t = np.arange(0, 201) * dt

    def signal(tt):  # smooth inputs, small enough to stay in the trailer law's domain
        return np.stack([0.3 * np.cos((j + 1) * 0.5 * tt + j) for j in range(len(names_in))], axis=-1)

    signals = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in names_in])
    signals["time"] = t
    for j, n in enumerate(names_in):
        signals[n] = signal(t)[:, j]
    res = simulate_fmu(str(fmus[name, version]), stop_time=t[-1], input=signals,
                       output=list(names_out) + (["k", "t_next"] if name in ("chained", "trailer") else []))
    assert len(res) == len(t)
    np.testing.assert_allclose(np.diff(res["time"]), dt, rtol=1e-9)
    # fmpy applies the inputs of row i before doStep and reads the outputs after it: row i + 1 holds the law at
    # time t_(i+1) for the input sampled at t_i and the controller state after the step (row 0: initialisation).
    tr = res["time"]
    q = signal(tr)
    q_seen = np.concatenate([q[:1], q[:-1]])
    xc = law.initial_state(q[0])
    ref = [law.output(tr[0], xc, q[0])]
    for i in range(1, len(tr)):
        xc = law.update(tr[i - 1], xc, q_seen[i])
        ref.append(law.output(tr[i], xc, q_seen[i]))
    np.testing.assert_allclose(np.stack([res[n] for n in names_out], -1), np.array(ref), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_is_an_error_naming_the_variable(fmus, version, bad):
    """NaN/inf in an input: doStep and the output read return Error and log 'input theta is not finite'."""
    get, step = ("fmi2GetReal", "fmi2DoStep") if version == 2 else ("fmi3GetFloat64", "fmi3DoStep")
    for action in ("get", "step"):
        inst = FmuInstance(fmus["circle", version])
        inst.set(x=0.1, y=0.2, theta=bad)
        function = get if action == "get" else step
        with pytest.raises(RuntimeError, match=f"{function} returned Error at t = 0 s: .*input theta is not finite"):
            inst.get("v") if action == "get" else inst.step()
        assert any("input theta is not finite" in m for m in inst.messages), inst.messages
        inst.free()
    plant = FmuInstance(fmus["unicycle", version])
    plant.set(v=bad)
    with pytest.raises(RuntimeError, match=f"{step} returned Error"):
        plant.step()
    assert any("input v is not finite" in m for m in plant.messages)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize(("name", "param", "value"), [("circle", "k", 0.0), ("circle", "gamma", -1.0),
                                                      ("polar", "k_beta", 1.0), ("pomet", "a", 2.0),
                                                      ("unicycle", "wheel_gains[2]", 0.0),
                                                      ("trailer", "margin_guard", 1.0), ("chained", "norm", 3.0),
                                                      ("chained", "lambdas[2]", -1.0)])
def test_invalid_parameter_rejected_at_initialisation(fmus, version, name, param, value):
    """exitInitializationMode returns Error and logs 'invalid parameter <name> = <value>'."""
    inst = FmuInstance(fmus[name, version], initialize=False)
    with pytest.raises(RuntimeError, match="ExitInitializationMode returned Error"):
        inst.initialize(**{param: value})
    assert any(f"invalid parameter {param} = {value:.17g}" in m for m in inst.messages), inst.messages


@pytest.mark.parametrize("version", VERSIONS)
def test_tuning_to_an_invalid_gain_at_run_time_is_rejected(fmus, version):
    """A tunable gain set to k <= 0 during stepping: set returns Error with the message."""
    inst = FmuInstance(fmus["circle", version])
    with pytest.raises(RuntimeError, match="returned Error"):
        inst.set(k=-2.0)
    assert any("invalid parameter k = -2" in m for m in inst.messages)


@pytest.mark.parametrize("version", VERSIONS)
def test_two_instances_with_different_parameters_are_independent(fmus, version):
    """Two instances from one unzip directory (one loaded library), different k and goal: each equals its law."""
    path = fmus["circle", version]
    a = FmuInstance(path, name="a", init={"k": 2.0})
    b = FmuInstance(path, name="b", unzip_dir=a.unzip_dir, init={"k": 7.0, "goal_x": -1.0})
    q = np.array([0.4, 0.5, -0.3])
    for inst in (a, b):
        inst.set_many(("x", "y", "theta"), q)
    goal = np.array(EXPORTS["circle"]["goal"])
    la = registry.LAWS["circle"].build(k=2.0, goal=goal)
    lb = registry.LAWS["circle"].build(k=7.0, goal=(-1.0, goal[1], goal[2]))
    np.testing.assert_allclose(a.get("v", "omega"), la.output(0, la.initial_state(q), q), atol=1e-12, rtol=0)
    np.testing.assert_allclose(b.get("v", "omega"), lb.output(0, lb.initial_state(q), q), atol=1e-12, rtol=0)
    b.set(k=3.0)
    np.testing.assert_allclose(a.get("v", "omega"), la.output(0, la.initial_state(q), q), atol=1e-12, rtol=0)
    a.free()
    b.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_structural_constant_cannot_be_set(fmus, version):
    """Structural constants (polar's reverse branch, the chained n, path points) are fixed at export: setting one
    fails with a message naming it; a plant's fixed start parameters cannot be set after initialisation."""
    inst = FmuInstance(fmus["polar", version])
    with pytest.raises(RuntimeError, match="returned Error"):
        inst.set(reverse_reflect=1.0)
    assert any("reverse_reflect cannot be set: it is a structural constant" in m for m in inst.messages)
    chained = FmuInstance(fmus["chained", version])
    with pytest.raises(RuntimeError, match="returned Error"):
        chained.set(n=5.0)
    assert any("n cannot be set: it is a structural constant" in m for m in chained.messages)
    follower = FmuInstance(fmus["path_follower", version], initialize=False)  # not even before initialisation
    with pytest.raises(RuntimeError, match="returned Error"):
        follower.set(**{"points[2,1]": 0.0})
    plant = FmuInstance(fmus["unicycle", version])
    with pytest.raises(RuntimeError, match="returned Error"):
        plant.set(x_start=1.0)  # a fixed parameter: only before initialisation ends
    assert any("x_start cannot be set: it is a fixed parameter" in m for m in plant.messages)


@pytest.mark.parametrize("version", VERSIONS)
def test_fmu_state_get_set_and_serialize_restore_a_run(fmus, version):
    """Save the plant's state, run on, restore (directly and through serialize/deserialize, also into a second
    instance) with the instance's public FMU-state API: the rerun repeats bit for bit; free_state releases them."""
    inst = FmuInstance(fmus["unicycle", version], init={"x_start": 0.2, "theta_start": 0.4})
    comp = inst.component
    inst.set(v=0.8, omega=0.3)
    for _ in range(5):
        inst.step()
    state = comp.get_state()
    blob = comp.serialize_state(state)
    assert isinstance(blob, bytes) and len(blob) > 0
    saved_steps = inst.steps
    for _ in range(7):
        inst.step()
    after = inst.get("x", "y", "theta", "time")
    assert not np.array_equal(after[:3], [0.2, 0.0, 0.4])  # it moved
    other = FmuInstance(fmus["unicycle", version], name="other", unzip_dir=inst.unzip_dir)
    try:
        for target, restores in ((inst, (state, comp.deserialize_state(blob))),
                                 (other, (other.component.deserialize_state(blob),))):
            for restore in restores:
                target.component.set_state(restore)
                target.steps = saved_steps
                for _ in range(7):
                    target.step()
                np.testing.assert_array_equal(target.get("x", "y", "theta", "time"), after)
                if restore is not state:
                    target.component.free_state(restore)
        comp.free_state(state)
        comp.reset()  # back to the instantiated state: a new initialisation starts elsewhere
        comp.initialize(0.0, {"x_start": -1.0})
        np.testing.assert_array_equal(comp.outputs(), [-1.0, 0.0, 0.0])
    finally:
        other.free()
        inst.free()


def test_export_cli_takes_f_as_an_expression_and_refuses_callables(tmp_path, capsys):
    """``--param f=...`` exports the chained law with that f (named in the description, validated); f as Python
    callables is refused in one line, and a bad f names P2."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    from nonholo_ctrl.cli import main
    from nonholo_ctrl.fmi import export
    from nonholo_ctrl.laws.chained import default_f

    out = tmp_path / "chained_f.fmu"
    assert main(["fmu", "export", "chained", "-o", str(out), "--param", "n=4", "--param", "f=sin(t/2)**4"]) == 0
    assert validate_fmu(str(out)) == []
    assert read_model_description(str(out)).description.endswith("n = 4, f = sin(t/2)**4")
    with pytest.raises(SystemExit) as exc:
        main(["fmu", "export", "chained", "-o", str(out), "--param", "n=4", "--param", "f=sin(t)"])
    assert exc.value.code == 2 and "P2" in capsys.readouterr().err
    with pytest.raises(ValueError, match="f given as Python callables cannot be exported"):
        export("chained", tmp_path / "x.fmu", n=4, f=default_f())
