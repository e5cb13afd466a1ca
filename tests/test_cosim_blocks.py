"""``blocks.fmu``: a plant FMU inside ``control.interconnect`` next to our controller blocks."""

import control as ct
import numpy as np
from fmi_support import EXPORTS, python_model

from nonholo_ctrl import blocks

DT = EXPORTS["unicycle"]["dt"]
Q0 = np.array([-0.05 + 0.3, 1.0 - 0.2, np.pi / 2 + 0.7])  # the thesis start in the frame of the goal
GOAL = EXPORTS["circle"]["goal"]
CART = {k: v for k, v in EXPORTS["unicycle"].items() if k != "dt"}


def _run(plant, t_final=10.0, x0=None, params=None):
    law = blocks.circle_stabilizer(DT, goal=GOAL)
    loop = ct.interconnect([law, plant], inputs=[], outputs=["x", "y", "theta", "v", "omega"])
    time = np.arange(round(t_final / DT) + 1) * DT
    x0 = np.concatenate([np.zeros(law.nstates), Q0 if x0 is None else x0])
    return ct.input_output_response(loop, time, 0.0, initial_state=x0, params=params)


def test_fmu_block_reproduces_the_python_diagram(fmus):
    """The unicycle plant FMU as a block with blocks.circle_stabilizer = the all-Python diagram to 1e-12 (10 s,
    into the law's terminal mode), started through start= and through python-control's initial state."""
    py = _run(blocks.unicycle(DT, **CART))
    started = blocks.fmu(fmus["unicycle", 2], name="unicycle", start={f"{s}_start": v for s, v in
                                                                      zip(("x", "y", "theta"), Q0, strict=True)})
    np.testing.assert_array_equal(started.x0, Q0)
    res = _run(started)
    np.testing.assert_allclose(res.states, py.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.outputs, py.outputs, rtol=0, atol=1e-12)
    reset = _run(blocks.fmu(fmus["unicycle", 2], name="unicycle"), 1.0)  # Q0 given as the initial state only
    np.testing.assert_allclose(reset.states, py.states[:, :201], rtol=0, atol=1e-12)
    assert py.states[0, -1] == 1.0  # the terminal mode was entered: the run went through the law's switch
    assert np.linalg.norm(py.outputs[:2, -1] - np.array(GOAL[:2])) < 1e-2  # parked (wheel gain errors: 6 mm)


def test_fmu_block_tunable_parameters(fmus):
    """The FMU's tunable parameters are block parameters: a wheel gain set per run equals the Python block's."""
    plant = blocks.fmu(fmus["unicycle", 2], name="unicycle")
    assert "unicycle.wheel_gains[1]" in plant.params
    py = _run(blocks.unicycle(DT, **CART), 2.0, params={"unicycle.wheel_gains": (1.2, 0.95)})
    res = _run(plant, 2.0, params={"unicycle.wheel_gains[1]": 1.2})
    np.testing.assert_allclose(res.states, py.states, rtol=0, atol=1e-12)
    assert np.max(np.abs(res.states - _run(plant, 2.0).states)) > 1e-3  # the parameter had an effect


def test_fmu_block_outputs_repeatable_and_never_advance(fmus):
    """Outputs for any (x, u), zero inputs first, are the same every time; only the update function steps."""
    plant, cart = blocks.fmu(fmus["unicycle", 2], name="unicycle"), python_model("unicycle")
    y0 = plant.output(0.0, Q0, [0.0, 0.0])
    for u in ([1.0, 2.0], [0.0, 0.0], [-3.0, 0.5]):
        np.testing.assert_array_equal(plant.output(0.0, Q0, u), y0)
    u = np.array([0.3, -0.4])
    x1 = plant.dynamics(0.0, Q0, u)
    np.testing.assert_array_equal(plant.dynamics(0.0, Q0, u), x1)  # the same step again, not a second one
    np.testing.assert_allclose(x1, cart.step(0.0, Q0, u, DT), rtol=0, atol=1e-13)
    x2 = plant.dynamics(DT, x1, u)
    np.testing.assert_array_equal(plant.output(0.0, Q0, [0.0, 0.0]), y0)  # back to an earlier state
    np.testing.assert_allclose(x2, cart.step(DT, cart.step(0.0, Q0, u, DT), u, DT), rtol=0, atol=1e-13)


def test_fmu_block_frees_its_instance(fmus):
    """Dropping the block frees the FMU instance and removes its unzip directory."""
    import gc
    import os

    plant = blocks.fmu(fmus["unicycle", 2], name="unicycle")
    live = plant.updfcn.__closure__
    folder = next(c.cell_contents for c in live if hasattr(c.cell_contents, "file")).file.unzip_dir
    assert os.path.isdir(folder)
    del plant, live
    gc.collect()
    assert not os.path.exists(folder)
