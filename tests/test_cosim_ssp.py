"""SSP export (``nonholo-ctrl fmu export-system``): libcosim runs the archive as ``cosimulate(order="jacobi")``
runs its FMUs; fmpy's SSP simulation runs it too."""

import zipfile

import numpy as np
import pytest

from nonholo_ctrl.cli import main
from nonholo_ctrl.fmi import cosimulate

Q0 = (-0.05 + 0.3, 1.0 - 0.2, np.pi / 2 + 0.7)
DT, N = 0.005, 400


@pytest.fixture(scope="module")
def loop_ssp(tmp_path_factory):
    """The circle loop exported through the command line, and its FMUs unpacked."""
    folder = tmp_path_factory.mktemp("ssp")
    path = folder / "loop.ssp"
    start = ",".join(repr(v) for v in Q0)
    assert main(["fmu", "export-system", "--law", "circle", "--plant", "unicycle", "-o", str(path), f"--start={start}",
                 "--param", "goal=[0.3,-0.2,0.7]", "--param", "k=3", "--dt", str(DT)]) == 0
    with zipfile.ZipFile(path) as z:
        z.extractall(folder / "unpacked")
    return path, folder / "unpacked"


def test_ssd_lists_components_connections_and_parameters(loop_ssp):
    """Both FMUs in resources/, five connections by the registry's names, start state and gains in parameter sets."""
    _, unpacked = loop_ssp
    ssd = (unpacked / "SystemStructure.ssd").read_text()
    assert sorted(p.name for p in (unpacked / "resources").iterdir()) == ["circle.fmu", "unicycle.fmu"]
    assert ssd.count("<ssd:Connection ") == 5
    for text in ('name="x_start"><ssv:Real value="0.25"', 'name="k"><ssv:Real value="3.0"', 'name="goal_y"',
                 'baseStepSize="0.005"'):
        assert text in ssd


def test_libcosim_runs_the_ssp_as_cosimulate_jacobi(loop_ssp):
    """libcosimpy's CosimExecution.from_ssp_file on the archive: the cart's trajectory over 400 steps equals
    cosimulate(order="jacobi") of the archive's FMUs to 1e-12 and differs from Gauss-Seidel by more than 1e-4."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    path, unpacked = loop_ssp
    execution = CosimExecution.from_ssp_file(str(path))
    cart = execution.slave_index_from_instance_name("plant")
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(cart)}
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    for label in ("x", "y", "theta"):
        observer.start_time_series(cart, refs[label], CosimVariableType.REAL)
    assert execution.step(N)
    got = np.stack([observer.time_series_real_samples(cart, refs[label], from_step=0, sample_count=N + 1)[2]
                    for label in ("x", "y", "theta")], axis=-1)
    law, plant = unpacked / "resources" / "circle.fmu", unpacked / "resources" / "unicycle.fmu"
    jacobi = cosimulate(law, plant, Q0, N * DT, DT, order="jacobi").states
    assert len(got) >= N  # the observer keeps the samples of steps 0..N-1
    np.testing.assert_allclose(got, jacobi[:len(got)], rtol=0, atol=1e-12)
    gauss = cosimulate(law, plant, Q0, N * DT, DT).states
    assert np.max(np.abs(got - gauss[:len(got)])) > 1e-4


def test_fmpy_runs_the_ssp(loop_ssp):
    """fmpy.ssp.simulate.simulate_ssp runs the archive (its own master: inputs start at 0, no initial
    propagation, parameter sets passed separately) for 400 steps with finite values."""
    from fmpy.ssp.simulation import simulate_ssp

    path, _ = loop_ssp
    rows = simulate_ssp(str(path), stop_time=N * DT, step_size=DT)
    assert len(rows) in (N, N + 1)
    assert all(np.all(np.isfinite(rows[name])) for name in rows.dtype.names)
    assert np.max(np.abs(rows["controller.v"])) > 0  # the law drove the cart
