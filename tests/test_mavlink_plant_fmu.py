"""The simulated rover on a unicycle plant FMU gives the trajectory of the Python plant (issue 12, --plant-fmu)."""

from __future__ import annotations

import glob
import os
import tempfile

import numpy as np
import pytest
from mavlink_rig import Rig, client_for

from nonholo_ctrl.cli import main
from nonholo_ctrl.fmi import export
from nonholo_ctrl.fmi.plant import FmuPlant
from nonholo_ctrl.mavlink import SimRover


@pytest.fixture(scope="module")
def cart_fmu(tmp_path_factory):
    return export("unicycle", tmp_path_factory.mktemp("plant") / "cart.fmu", fmi_version=2, dt=0.02)


def drive(plant, start) -> np.ndarray:
    sim = SimRover("udpin:127.0.0.1:0", plant=plant, start=start)
    rig = Rig(sim, client_for(sim))
    try:
        rig.step(1)
        rig.guided_and_armed()
        poses = []
        for v, omega in [(0.8, 0.5), (1.2, -0.9), (-0.5, 0.3), (1.0, 0.0)]:
            rig.velocity(v, -omega)
            for _ in range(25):
                rig.step(1)
                poses.append(sim.pose)
        return np.array(poses)
    finally:
        rig.client.close()
        sim.stop()


def test_plant_fmu_gives_the_python_trajectory(cart_fmu):
    before = set(glob.glob(os.path.join(tempfile.gettempdir(), "tmp*")))
    start = (0.2, -0.1, 0.7)
    with_fmu = drive(FmuPlant(cart_fmu), start)
    with_python = drive("unicycle", start)
    assert np.abs(with_python[-1] - np.array(start)).max() > 0.5  # it drove
    np.testing.assert_allclose(with_fmu, with_python, rtol=0, atol=1e-12)
    assert set(glob.glob(os.path.join(tempfile.gettempdir(), "tmp*"))) <= before  # the unzipped FMU is removed


def test_plant_fmu_is_checked(cart_fmu, tmp_path, capsys):
    with pytest.raises(ValueError, match="does not exist"):
        FmuPlant(tmp_path / "none.fmu")
    law = export("circle", tmp_path / "law.fmu", fmi_version=2)
    with pytest.raises(ValueError, match="not a cart plant FMU"):
        FmuPlant(law)
    assert main(["sim-rover", "--listen", "udpin:127.0.0.1:0", "--plant-fmu", str(cart_fmu), "--rate", "25",
                 "--duration", "0.1"]) == 2
    assert "steps by 0.02 s" in capsys.readouterr().err
    plant = FmuPlant(cart_fmu)
    try:
        with pytest.raises(TypeError, match="no f"):
            plant.f(0.0, np.zeros(3), np.zeros(2))
    finally:
        plant.close()


def test_a_refused_sim_rover_frees_its_plant_fmu(cart_fmu, monkeypatch, capsys):
    """The CLI builds the FMU plant; when the rover cannot start (a busy port, a rate the FMU does not step at) the
    plant is closed there: its unzip directory is removed. A rover that starts takes it and closes it on stop."""
    from nonholo_ctrl.cosim import components as comps

    made = []
    extract = comps.extract
    monkeypatch.setattr(comps, "extract", lambda path: made.append(extract(path)) or made[-1])
    first = SimRover("udpin:127.0.0.1:0")
    try:
        port = first.address[1]
        assert main(["sim-rover", "--listen", f"udpin:127.0.0.1:{port}", "--plant-fmu", str(cart_fmu), "--rate",
                     "50", "--duration", "0.1"]) == 2
    finally:
        first.stop()
    assert "is already in use" in capsys.readouterr().err
    assert main(["sim-rover", "--listen", "udpin:127.0.0.1:0", "--plant-fmu", str(cart_fmu), "--rate", "25",
                 "--duration", "0.1"]) == 2
    assert "steps by 0.02 s" in capsys.readouterr().err
    assert main(["sim-rover", "--listen", "udpin:127.0.0.1:0", "--plant-fmu", str(cart_fmu), "--rate", "50",
                 "--duration", "0.1"]) == 0
    assert len(made) == 3 and not any(os.path.exists(d) for d in made)
