"""The bouncing-ball test FMU (bouncing_ball.c beside this file) described for the exporter: Real, Boolean and
Integer outputs on the shared FMI layer, compiled with :func:`nonholo_ctrl.fmi.exporter.export_model`."""

from pathlib import Path

from nonholo_ctrl.cmodel._models import FmuModel
from nonholo_ctrl.cmodel._variables import FIXED, INDEPENDENT, OUTPUT, TUNABLE, Variable
from nonholo_ctrl.fmi.exporter import export_model

SOURCE = Path(__file__).with_name("bouncing_ball.c")
DT = 0.01
H0, V0, G, E, V_MIN = 1.0, 0.0, 9.81, 0.7, 0.1


def model() -> FmuModel:
    """time; outputs h, v, contact (Boolean), bounces (Integer); starts h_start, v_start; tunable g, e, v_min."""
    variables = [Variable("time", INDEPENDENT, None, "s", "simulation time"),
                 Variable("h", OUTPUT, None, "m", "height above the floor"),
                 Variable("v", OUTPUT, None, "m/s", "vertical velocity"),
                 Variable("contact", OUTPUT, None, "", "an impact happened in the last step", type="Boolean"),
                 Variable("bounces", OUTPUT, None, "", "impacts so far", type="Integer"),
                 Variable("h_start", FIXED, H0, "m", "initial h", 0.0),
                 Variable("v_start", FIXED, V0, "m/s", "initial v"),
                 Variable("g", TUNABLE, G, "", "gravity (m/s2)", 0.0),
                 Variable("e", TUNABLE, E, "", "coefficient of restitution", 0.0, 1.0),
                 Variable("v_min", TUNABLE, V_MIN, "m/s", "rebound speed below which the ball rests", 0.0)]
    return FmuModel("bouncing_ball", False, variables, (), generated={"bouncing_ball.c": SOURCE.read_text()},
                    description="bouncing ball (test FMU): Real, Boolean and Integer outputs")


def build(path, fmi_version: int) -> Path:
    """Compile the FMU into ``path``."""
    return export_model(model(), path, fmi_version, DT, stop_time=3.0)
