"""A python-control diagram exported as one C FMU (fmi.export / fmi.diagram_fmu): equal to
ct.input_output_response to 1e-12 over 1,000 steps of random inputs in FMI 2 and 3, through fmpy and a plain C
host; tunable parameters through FMI change the run as python-control's params=; fmpy validation, fmutool, the
XML schemas and the declared dependencies; refusals in one line with nothing written; the command line."""

import shutil
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import control as ct
import numpy as np
import pytest
from diagram_fmu_support import DT, initial_state, reference, run_c_host, run_fmpy, starts, with_our_blocks
from fmpy import read_model_description
from fmpy.validation import validate_fmu, validate_model_description

from nonholo_ctrl import blocks
from nonholo_ctrl.cli import main
from nonholo_ctrl.fmi import export
from nonholo_ctrl.fmi.diagram import DiagramError, analyse

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not found")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES))
import filtered_parking  # noqa: E402

N = 1000
DEFAULT_SEEDS = (0, 1, 2)
SLOW_SEEDS = tuple(range(3, 20))


class _Exports:
    """Each diagram's FMU compiled once per session, per FMI version."""

    def __init__(self, folder: Path):
        self.folder, self.paths = folder, {}

    def system(self, key):
        return filtered_parking.controller() if key == "example" else with_our_blocks(key)

    def __getitem__(self, item):
        if item not in self.paths:
            key, version = item
            self.paths[item] = export(self.system(key), self.folder / f"{key}-fmi{version}.fmu", fmi_version=version)
        return self.paths[item]


@pytest.fixture(scope="session")
def diagram_fmus(tmp_path_factory):
    """diagram_fmus[key, version] -> the FMU of the example controller ("example") or of with_our_blocks(seed)."""
    return _Exports(tmp_path_factory.mktemp("diagram_fmus"))


def _case(key, n=N):
    system = filtered_parking.controller() if key == "example" else with_our_blocks(key)
    d = analyse(system)
    x0 = np.zeros(system.nstates) if key == "example" else initial_state(system, key)
    rng = np.random.default_rng(50 + (0 if key == "example" else key))
    scale = 2.0 if key == "example" else 1.0
    u = rng.uniform(-scale, scale, (system.ninputs, n))
    return system, d, x0, u


@pytest.fixture(scope="session")
def responses():
    """responses(key) -> (system, diagram, x0, u, ct.input_output_response outputs), computed once a session
    (python-control takes tens of seconds for 1,000 steps of these diagrams)."""
    cache = {}

    def get(key):
        if key not in cache:
            system, d, x0, u = _case(key)
            cache[key] = (system, d, x0, u, reference(system, u, x0))
        return cache[key]
    return get


def _check_equal(diagram_fmus, responses, key, version, tmp_path):
    system, d, x0, u, ref = responses(key)
    path = diagram_fmus[key, version]
    init = starts(d, system, x0)
    assert np.max(np.abs(ref)) > 1e-2 and np.ptp(ref[-1]) > 1e-3  # the run moves
    for host in ("fmpy", "c"):
        if host == "fmpy":
            got = run_fmpy(path, list(d.inputs), list(d.outputs), u, init)
        else:
            got = run_c_host(path, tmp_path, list(d.inputs), list(d.outputs), u, init)
        assert got.shape == ref.shape
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12, err_msg=host)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key", ["example", *DEFAULT_SEEDS])
def test_fmu_equals_input_output_response(diagram_fmus, responses, key, version, tmp_path):
    """1,000 steps of random inputs from a random initial state: every output to 1e-12 (python-control's BLAS
    products in LTI blocks differ from the C sums in the last bit), in fmpy and in a plain C host, FMI 2.0 and
    3.0."""
    _check_equal(diagram_fmus, responses, key, version, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key", SLOW_SEEDS)
def test_fmu_equals_input_output_response_20_random_diagrams(diagram_fmus, responses, key, version, tmp_path):
    """The same for the other 17 of the 20 random diagrams."""
    _check_equal(diagram_fmus, responses, key, version, tmp_path)


@pytest.mark.parametrize("version", [2, 3])
def test_tunable_parameters_change_the_run_as_params(diagram_fmus, version):
    """The law's gains, an expression block's parameter and the rate limiter's rates set through FMI give the
    run of python-control's params= (300 steps); an LTI entry (ignored by python-control) gives the reference
    stepper's run."""
    key = 0
    system, d, x0, u = _case(key, 300)
    n = u.shape[1]
    expr = next(leaf for leaf in d.leaves if leaf.kind == "expression")
    lti = next(leaf for leaf in d.leaves if leaf.kind == "lti" and leaf.states)
    params = {"law.k": 2.5, "law.gamma": 0.7, "rl.rates": np.array([1.5, 6.0]), expr.tunable[0]: 1.3}
    fmi = {"law.k": 2.5, "law.gamma": 0.7, "rl.rates[0]": 1.5, "rl.rates[1]": 6.0, expr.tunable[0]: 1.3}
    path = diagram_fmus[key, version]
    init = starts(d, system, x0)
    ref = reference(system, u, x0, params)
    got = run_fmpy(path, list(d.inputs), list(d.outputs), u, {**init, **fmi})
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    assert np.max(np.abs(ref - reference(system, u, x0))) > 1e-3  # the parameters matter
    entry = f"{lti.name}.A[0][0]"
    tuned = {**params, entry: 0.5 * lti.params[entry]}
    ys, _ = d.simulate(n, u, x0, tuned)
    got = run_fmpy(path, list(d.inputs), list(d.outputs), u, {**init, **fmi, entry: tuned[entry]})
    np.testing.assert_allclose(got, ys, rtol=0, atol=1e-12)
    assert np.max(np.abs(ys - ref)) > 1e-6


def test_tuning_during_the_run_takes_effect_at_the_next_point(diagram_fmus):
    """A law gain changed after 300 steps: the FMU follows python-control run piecewise (the state carried)."""
    system, d, x0, u = _case(1)
    path = diagram_fmus[1, 2]  # the reference stepper equals python-control to 1e-14 on these diagrams
    from nonholo_ctrl.fmi.host import FmuInstance

    inst = FmuInstance(path, init=starts(d, system, x0))
    got = np.zeros((len(d.outputs), N))
    for k in range(N):
        if k == 300:
            inst.set(**{"law.k": 1.5})
        inst.set_many(list(d.inputs), u[:, k])
        got[:, k] = inst.get(*d.outputs)
        inst.step()
    inst.free()
    y1, x1 = d.simulate(300, u[:, :300], x0)
    y2, _ = d.simulate(N - 300, u[:, 300:], d.step(299 * DT, x1[:, -1], u[:, 299])[1], {"law.k": 1.5}, t0=300 * DT)
    np.testing.assert_allclose(got, np.hstack([y1, y2]), rtol=0, atol=1e-12)


def _schema(version: int) -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "schema" / f"fmi{version}" / f"fmi{version}ModelDescription.xsd"


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key", ["example", 0])
def test_validation_fmutool_schema_and_dependencies(diagram_fmus, key, version):
    """fmpy.validate_fmu and the strict checks are clean, fmutool -check passes, the XML validates against the
    schema shipped with fmpy, and every output's dependencies are exactly Diagram.dependencies."""
    from lxml import etree

    path = diagram_fmus[key, version]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert validate_model_description(md, validate_variable_names=True, validate_model_structure=True) == []
    tool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    proc = subprocess.run([tool, "-input", str(path), "-check"], capture_output=True, text=True, timeout=120)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0 and f"compliant with FMI-{version}.0" in log and "No semantic error" in log, log
    with zipfile.ZipFile(path) as zf:
        xml = zf.read("modelDescription.xml")
    schema = etree.XMLSchema(etree.parse(str(_schema(version))))
    doc = etree.fromstring(xml)
    assert schema.validate(doc), schema.error_log
    d = analyse(filtered_parking.controller() if key == "example" else with_our_blocks(key))
    by_name = {v.name: v for v in md.modelVariables}
    declared = {u.variable.name: sorted(x.name for x in u.dependencies) for u in md.outputs}
    assert declared == {n: sorted(d.inputs[j] for j in deps) for n, deps in zip(d.outputs, d.dependencies,
                                                                                 strict=True)}
    if key == 0:
        assert any(declared.values()) and not all(declared.values())  # some outputs read inputs, some do not
    assert by_name["law.k"].causality == "parameter" and by_name["law.k"].variability == "tunable"
    sat = next(leaf.name for leaf in d.leaves if leaf.kind == "saturation")
    assert by_name[f"{sat}.limits[0]"].variability == "constant"
    for s in d.states:
        assert by_name[s].causality == "local" and by_name[f"{s}_start"].variability == "fixed"
    root = ET.fromstring(xml)
    assert root.get("variableNamingConvention") == "flat"


def _refusals():
    amp = blocks.saturation(DT, limits=[1.0], signals=["ea"], outputs=["ya"], name="amp")
    att = blocks.saturation(DT, limits=[1.0], signals=["eb"], outputs=["yb"], name="att")
    user = ct.nlsys(lambda t, x, u, p: -x, lambda t, x, u, p: x, states=1, inputs="u", outputs="y", dt=DT, name="mine")
    cont = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs="u", outputs="y", name="plantc")
    slow = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="y", outputs="z", name="slow")
    f1 = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="u", outputs="y", name="f")
    f2 = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="y", outputs="z", name="f")
    mixed = ct.interconnect([f1, slow], inputs=["u"], outputs=["z"], name="d")
    mixed.syslist[1].dt = 2 * DT  # python-control refuses to build this, so change it afterwards
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # python-control warns of the duplicate name
        clash = ct.interconnect([f1, ct.interconnect([f2], inputs=["y"], outputs=["z"], name="inner")],
                                inputs=["u"], outputs=["z"], name="d")
    return {
        "algebraic loop": (ct.interconnect([amp, att], connections=[["amp.ea", "att.yb"], ["att.eb", "amp.ya"]],
                                           inputs=[], outlist=["amp.ya"], outputs=["y"], name="loop"), "amp -> att"),
        "Python functions": (ct.interconnect([user], inputs=["u"], outputs=["y"], name="d"), "mine"),
        "continuous-time": (ct.interconnect([cont], inputs=["u"], outputs=["y"], name="d"), "plantc"),
        "mixed sample periods": (mixed, "slow"),
        "name clash": (clash, "'f'"),
    }


@pytest.mark.parametrize("what", list(_refusals()))
def test_refusals_are_one_line_and_write_nothing(tmp_path, what):
    """Each refusal: one line naming the block; nothing at the output path, no temporary file left."""
    system, named = _refusals()[what]
    out = tmp_path / "x.fmu"
    with pytest.raises(DiagramError) as err:
        export(system, out)
    assert "\n" not in str(err.value) and named in str(err.value)
    assert list(tmp_path.iterdir()) == []


def test_command_line_exports_a_diagram_from_a_file_and_a_module(tmp_path, capsys, monkeypatch):
    """``fmu export-diagram path.py:function`` and ``package.module:function`` write the FMU, --param sets a start
    value; a malformed target, a missing function and a refused diagram exit 2 with one line."""
    out = tmp_path / "c.fmu"
    assert main(["fmu", "export-diagram", f"{EXAMPLES / 'filtered_parking.py'}:controller", "-o", str(out),
                 "--fmi", "3", "--param", "law.k=3.5"]) == 0
    md = read_model_description(str(out))
    assert md.fmiVersion == "3.0"
    assert {v.name: v.start for v in md.modelVariables}["law.k"] in ("3.5", 3.5)
    monkeypatch.syspath_prepend(str(EXAMPLES))
    out2 = tmp_path / "m.fmu"
    assert main(["fmu", "export-diagram", "filtered_parking:controller", "-o", str(out2)]) == 0
    assert out2.exists()
    capsys.readouterr()
    for target in ("not a module:x", "filtered_parking:nothing", "filtered_parking:1x"):
        with pytest.raises(SystemExit) as exc:
            main(["fmu", "export-diagram", target, "-o", str(tmp_path / "bad.fmu")])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert "export-diagram" in err[-1]
    with pytest.raises(SystemExit) as exc:
        main(["fmu", "export-diagram", "filtered_parking:closed_loop", "-o", str(tmp_path / "bad.fmu"),
              "--param", "law.nope=1"])
    assert exc.value.code == 2
    assert not (tmp_path / "bad.fmu").exists()


@pytest.fixture(scope="session")
def parking(tmp_path_factory):
    """The example's python-control closed loop (pose, v, omega rows) and its FMUs of both versions."""
    folder = tmp_path_factory.mktemp("parking")
    python = np.vstack(filtered_parking.simulate().outputs).T
    return python, {v: filtered_parking.export_fmus(folder, v) for v in (2, 3)}, folder


@pytest.mark.parametrize("version", [2, 3])
def test_example_closed_loop_in_cosimulate_equals_python(parking, version):
    """Diagram FMU + unicycle FMU in cosimulate (Gauss-Seidel) over 8 s: pose and inputs equal the all-Python
    python-control loop to 1e-12; the cart parks."""
    python, fmus, _ = parking
    got = filtered_parking.cosimulated(*fmus[version])
    assert got.shape == python.shape
    np.testing.assert_allclose(got, python, rtol=0, atol=1e-12)
    assert np.hypot(*python[-1, :2]) < 0.05 < np.hypot(*python[0, :2])


def test_example_ssp_in_libcosim_equals_python(parking):
    """The SSP of the two FMI 2.0 FMUs (export_system with FMU files) run by libcosim: the pose equals the
    python-control loop to 1e-12 (the controller has no direct feedthrough, so libcosim's Jacobi master and the
    python-control loop coincide)."""
    from nonholo_ctrl.fmi.ssp import export_system

    python, fmus, folder = parking
    ssp = export_system(*fmus[2], folder / "parking.ssp", start=filtered_parking.plant_start())
    with zipfile.ZipFile(ssp) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", f"resources/{fmus[2][0].name}",
                                        f"resources/{fmus[2][1].name}"]
    poses = filtered_parking.libcosim_run(ssp, len(python) - 1)
    assert len(poses) >= len(python) - 1
    np.testing.assert_allclose(poses, python[:len(poses), :3], rtol=0, atol=1e-12)


def test_export_system_refuses_unconnectable_fmus(parking, tmp_path):
    """A controller FMU whose input the plant does not give: one line naming the signal."""
    _, fmus, _ = parking
    lp = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], DT, inputs="speed", outputs="v", name="lp")
    other = export(ct.interconnect([lp], inputs=["speed"], outputs=["v"], name="odd"), tmp_path / "odd.fmu")
    from nonholo_ctrl.fmi.ssp import export_system

    with pytest.raises(ValueError, match="the controller's input 'speed' is not an output of the plant"):
        export_system(other, fmus[2][1], tmp_path / "x.ssp")
