"""Diagram FMUs with measurement_noise blocks (issue 23): the noise's C (nh_noise.h with the ziggurat tables read
from the installed numpy, nh_zig_tables.h) draws numpy's normals bit for bit, so the FMU equals
ct.input_output_response of the Python diagram (bit for bit where only noise is in it, to 1e-12 with the laws and
plants), in FMI 2 and 3, through fmpy and a plain C host; the noise's sigma is tunable as python-control's params=,
its seed structural."""

import functools
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import control as ct
import fmpy
import numpy as np
import pytest
from diagram_fmu_support import DT, initial_state, reference, run_c_host, run_fmpy, starts, with_our_blocks
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from lxml import etree

from nonholo_ctrl import blocks
from nonholo_ctrl.fmi import export
from nonholo_ctrl.fmi.diagram import analyse

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not found")
N = 1000


def noisy_loop() -> ct.InterconnectedSystem:
    """The circle law on the noisy measured pose of a unicycle (seed above 2^32: two seed words), the pose and the
    commands as outputs, an additive disturbance on the commands as inputs."""
    noise = blocks.measurement_noise(DT, sigma=[0.02, 0.03, 0.01], seed=2**33 + 17, signals=["x", "y", "theta"],
                                     name="noise")
    law = blocks.circle_stabilizer(DT, k=3.0, deadband=0.05, inputs=["x_meas", "y_meas", "theta_meas"],
                                   outputs=["lv", "lw"], name="law")
    cmd = ct.summing_junction(inputs=["lv", "dv"], output="v", dt=DT, name="addv")
    cmw = ct.summing_junction(inputs=["lw", "dw"], output="omega", dt=DT, name="addw")
    cart = blocks.unicycle(DT, inputs=["v", "omega"], outputs=["x", "y", "theta"], name="cart")
    return ct.interconnect([noise, law, cmd, cmw, cart], inputs=["dv", "dw"],
                           outputs=["x", "y", "theta", "x_meas", "v", "omega"], name="noisy_loop")


def noisy_random(seed: int) -> ct.InterconnectedSystem:
    """The random diagram with our blocks (diagram_fmu_support.with_our_blocks) behind a noise block on every
    external input: a nested interconnection."""
    inner = with_our_blocks(seed)
    ins = list(inner.input_labels)
    noise = blocks.measurement_noise(DT, sigma=0.1, seed=seed, signals=[f"n_{s}" for s in ins], outputs=ins,
                                     name="inoise")
    return ct.interconnect([noise, inner], inputs=[f"n_{s}" for s in ins], outputs=list(inner.output_labels),
                           name="noisy_random")


def _case(key, n=N):
    system = noisy_loop() if key == "loop" else noisy_random(key)
    x0 = np.zeros(system.nstates)
    if key == "loop":
        x0[list(system.state_labels).index("cart_y")] = 1.0
    else:
        x0 = initial_state(with_our_blocks(key), key)  # the noise has no state: the inner diagram's states
    u = np.random.default_rng(70 if key == "loop" else 70 + key).uniform(-0.3, 0.3, (system.ninputs, n))
    return system, analyse(system), x0, u


@pytest.fixture(scope="module")
def noisy_fmus(tmp_path_factory):
    folder, paths = tmp_path_factory.mktemp("noisy_fmus"), {}

    def get(key, version):
        if (key, version) not in paths:
            system = noisy_loop() if key == "loop" else noisy_random(key)
            paths[key, version] = export(system, folder / f"{key}-fmi{version}.fmu", fmi_version=version)
        return paths[key, version]
    return get


@functools.cache
def _response(key):
    """_case(key) and its ct.input_output_response outputs, once a session."""
    system, d, x0, u = _case(key)
    return system, d, x0, u, reference(system, u, x0)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("key", ["loop", 0])
def test_noisy_diagram_fmu_equals_input_output_response(noisy_fmus, key, version, tmp_path):
    """1,000 steps: every output to 1e-12 in fmpy and the plain C host; the noise is there (the measured pose is
    not the pose) and most outputs are the same bits."""
    system, d, x0, u, ref = _response(key)
    path = noisy_fmus(key, version)
    init = starts(d, system, x0)
    for host in ("fmpy", "c"):
        if host == "fmpy":
            got = run_fmpy(path, list(d.inputs), list(d.outputs), u, init)
        else:
            got = run_c_host(path, tmp_path, list(d.inputs), list(d.outputs), u, init)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12, err_msg=host)
    if key == "loop":
        names = list(d.outputs)
        assert 0.015 < np.std(ref[names.index("x_meas")] - ref[names.index("x")]) < 0.025  # sigma 0.02


@pytest.mark.parametrize("version", [2, 3])
def test_noise_alone_is_numpy_draws_to_the_bit(version, tmp_path):
    """u + sigma z of a noise block alone, 1,000 samples of 4 signals: python-control's bits, in fmpy and the plain
    C host."""
    noise = blocks.measurement_noise(DT, sigma=[0.5, 1.0, 2.0, 0.0], seed=99, signals=["a", "b", "c", "d"],
                                     name="noise")
    system = ct.interconnect([noise], inputs=["a", "b", "c", "d"], outputs=["a_meas", "b_meas", "c_meas", "d_meas"],
                             name="noise_only")
    u = np.random.default_rng(3).uniform(-1, 1, (4, N))
    ref = reference(system, u, np.zeros(0))
    path = export(system, tmp_path / "n.fmu", fmi_version=version)
    names = (list(system.input_labels), list(system.output_labels))
    for got in (run_fmpy(path, *names, u, {}), run_c_host(path, tmp_path, *names, u, {})):
        np.testing.assert_array_equal(got.view(np.uint64), ref.view(np.uint64))
    np.testing.assert_array_equal(ref[3], u[3])  # sigma 0
    assert np.all(ref[:3] != u[:3])


@pytest.mark.parametrize("version", [2, 3])
def test_noise_sigma_is_tunable_as_params_and_the_seed_structural(noisy_fmus, version):
    """noise.sigma[i] set through FMI gives python-control's params={"noise.sigma": ...} run; the seed is a
    constant; sigma has the lower bound 0; the FMU passes fmpy's validation, the XML schema and fmutool -check."""
    system, d, x0, u = _case("loop", 300)
    path = noisy_fmus("loop", version)
    assert validate_fmu(str(path)) == []
    by_name = {v.name: v for v in read_model_description(str(path)).modelVariables}
    assert by_name["noise.sigma[1]"].variability == "tunable" and float(by_name["noise.sigma[1]"].min) == 0.0
    assert by_name["noise.seed"].variability == "constant"
    with zipfile.ZipFile(path) as zf:
        assert {"sources/nh_noise.h", "sources/nh_zig_tables.h"} <= set(zf.namelist())  # they compile standalone
        xml = zf.read("modelDescription.xml")
    xsd = Path(fmpy.__file__).parent / "schema" / f"fmi{version}" / f"fmi{version}ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    assert schema.validate(etree.fromstring(xml)), schema.error_log
    tool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    check = subprocess.run([tool, "-input", str(path), "-check"], capture_output=True, text=True, timeout=120)
    assert check.returncode == 0 and "No semantic error" in check.stdout + check.stderr, check.stdout + check.stderr
    init = starts(d, system, x0)
    sigma = [0.05, 0.0, 0.2]
    ref = reference(system, u, x0, {"noise.sigma": np.array(sigma)})
    got = run_fmpy(path, list(d.inputs), list(d.outputs), u,
                   {**init, **{f"noise.sigma[{i}]": s for i, s in enumerate(sigma)}})
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    y_meas = list(d.outputs).index("x_meas")
    assert np.max(np.abs(ref - reference(system, u, x0))) > 1e-3  # the sigmas matter
    assert np.std(ref[y_meas] - ref[list(d.outputs).index("x")]) > 0.04
