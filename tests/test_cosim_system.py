"""``nonholo_ctrl.fmi.System``: more than two components (controller FMU, noise block, plant FMU)."""

import numpy as np
import pytest
from fmi_support import python_model

from nonholo_ctrl.fmi import Fmu, NoiseComponent, System, cosimulate
from nonholo_ctrl.simulate import simulate

Q0 = (-0.05 + 0.3, 1.0 - 0.2, np.pi / 2 + 0.7)
DT, SIGMA, SEED = 0.005, 0.002, 7
XYT = ("x", "y", "theta")


def _three(law_path, plant_path, stack):
    law, cart = Fmu(law_path), Fmu(plant_path)
    stack += [law, cart]
    comps = [NoiseComponent(XYT, SIGMA, SEED, "noise", DT), law.instantiate("law"), cart.instantiate("cart")]
    links = {**{f"noise.{n}": f"cart.{n}" for n in XYT}, **{f"law.{n}": f"noise.{n}" for n in XYT},
             "cart.v": "law.v", "cart.omega": "law.omega"}
    return System(comps, links)


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
def test_three_components_equal_cosimulate_and_simulate(fmus, order):
    """Controller FMU, noise block and plant FMU wired by hand = cosimulate(..., noise, seed) bit for bit, and
    (Gauss-Seidel) = simulate with the same noise seed to 1e-9; the noise moved the run by more than 1e-6."""
    opened = []
    system = _three(fmus["circle", 2], fmus["unicycle", 2], opened)
    try:
        system.initialize(0.0, {"cart": dict(zip([f"{n}_start" for n in XYT], Q0, strict=True))}, order)
        out = system.run(5.0, DT, record=[f"cart.{n}" for n in XYT] + ["law.v"])
    finally:
        system.close()
        for f in opened:
            f.close()
    states = np.stack([out[f"cart.{n}"] for n in XYT], axis=-1)
    res = cosimulate(fmus["circle", 2], fmus["unicycle", 2], Q0, 5.0, DT, order=order, noise=SIGMA, seed=SEED)
    np.testing.assert_array_equal(states, res.states)
    np.testing.assert_array_equal(out["law.v"], res.inputs[:, 0])
    law, cart = python_model("circle"), python_model("unicycle")
    if order == "gauss-seidel":
        ref = simulate(cart, law, Q0, 5.0, DT, noise=SIGMA, seed=SEED)
        np.testing.assert_allclose(states, ref.states, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res.measurements, ref.measurements, rtol=0, atol=1e-9)
    clean = cosimulate(fmus["circle", 2], fmus["unicycle", 2], Q0, 5.0, DT, order=order).states
    assert np.max(np.abs(states - clean)) > 1e-6


def test_system_checks_its_wiring(fmus):
    """Unknown components or variables and unconnected inputs are refused with their names."""
    with Fmu(fmus["circle", 2]) as law, Fmu(fmus["unicycle", 2]) as cart:
        a, b = law.instantiate("law"), cart.instantiate("cart")
        try:
            with pytest.raises(ValueError, match="no component 'plant'"):
                System([a, b], {"law.x": "plant.x"})
            with pytest.raises(ValueError, match="'cart' has no output 'speed'"):
                System([a, b], {"law.x": "cart.speed"})
            with pytest.raises(ValueError, match=r"inputs \['y', 'theta'\] of 'law' are not connected"):
                System([a, b], {"law.x": "cart.x", "cart.v": "law.v", "cart.omega": "law.omega"})
        finally:
            a.close(), b.close()
