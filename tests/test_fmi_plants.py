"""Plant FMUs: one doStep equals the Python ``step`` for random states and inputs."""

import numpy as np
import pytest
from fmi_support import EXPORTS, PLANTS, VERSIONS, fmu_inputs, python_model

from nonholo_ctrl.fmi.host import FmuInstance


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", PLANTS)
def test_plant_step_equals_python(fmus, name, version):
    """200 random (q, u): FMU state after doStep(dt) = plant.step(t, q, u, dt) to 1e-13 (the FMUs step only with
    their dt: canHandleVariableCommunicationStepSize is false, another h is an Error, test_fmi_semantics)."""
    plant = python_model(name)
    states = tuple(plant.state_names)
    inputs = fmu_inputs(plant)
    rng = np.random.default_rng(1)
    inst = FmuInstance(fmus[name, version], initialize=False)
    worst = 0.0
    for _ in range(200):
        q = rng.uniform(-1.5, 1.5, len(states))
        u = rng.uniform(-2, 2, 2)
        inst.fmu.reset()
        inst.initialize(**{f"{s}_start": v for s, v in zip(states, q, strict=True)})
        inst.set_many(inputs, u)
        assert np.array_equal(inst.get(*states), q)
        h = float(EXPORTS[name]["dt"])
        inst.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
        worst = max(worst, float(np.max(np.abs(inst.get(*states) - plant.step(0.0, q, u, h)))))
    assert worst <= 1e-13
    inst.free()
