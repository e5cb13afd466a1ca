"""A third-party plant FMU (pythonfmu, other variable names) driven by our C controller FMU via connections=."""

from pathlib import Path

import numpy as np
import pytest

from nonholo_ctrl.fmi import Fmu, cosimulate

HERE = Path(__file__).resolve().parent
RENAME = {"speed": "v", "yaw_rate": "omega", "pos_x": "x", "pos_y": "y", "yaw": "theta",
          "x0": "x_start", "y0": "y_start", "yaw0": "theta_start"}
GOAL = (0.3, -0.2, 0.7)
Q0 = (-0.05 + 0.3, 1.0 - 0.2, np.pi / 2 + 0.7)


@pytest.fixture(scope="module")
def cart_fmu(tmp_path_factory):
    """The pythonfmu unicycle, built once."""
    from pythonfmu.builder import FmuBuilder

    return FmuBuilder.build_FMU(HERE / "third_party" / "pythonfmu_cart.py",
                                        dest=tmp_path_factory.mktemp("pythonfmu"))


def test_pythonfmu_plant_reaches_the_goal(fmus, cart_fmu):
    """Our circle-law FMU (as printed: no terminal mode, which would park the cart within 6 mm) drives the
    pythonfmu cart (names mapped with connections=) from the thesis start to the goal within 1e-4, and the run
    equals the same loop with our unicycle FMU to 1e-9."""
    with Fmu(cart_fmu) as probe:
        assert probe.inputs == ("speed", "yaw_rate") and probe.outputs == ("pos_x", "pos_y", "yaw")
    res = cosimulate(fmus["circle_printed", 2], cart_fmu, Q0, 20.0, 0.005, connections=RENAME)
    final = res.states[-1]
    assert np.hypot(final[0] - GOAL[0], final[1] - GOAL[1]) < 1e-4
    assert abs((final[2] - GOAL[2] + np.pi) % (2 * np.pi) - np.pi) < 1e-4
    ours = cosimulate(fmus["circle_printed", 2], fmus["unicycle_nominal", 2], Q0, 20.0, 0.005)
    np.testing.assert_allclose(res.states, ours.states, rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="does not output"):
        cosimulate(fmus["circle_printed", 2], cart_fmu, Q0, 1.0, 0.005)
