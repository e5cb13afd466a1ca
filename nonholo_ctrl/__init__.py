"""nonholo_ctrl: exponentially convergent feedback for nonholonomic mobile robots (Sørdalen 1993)."""

from nonholo_ctrl.geometry import arc_coordinates, wrap_angle
from nonholo_ctrl.laws import (
    ChainedStabilizer,
    CircleStabilizer,
    Controller,
    PathFollower,
    PolarStabilizer,
    PometStabilizer,
    TeelMurrayWalsh,
    TrailerStabilizer,
    design_gains,
)
from nonholo_ctrl.models import CarTrailers, ChainedSystem, DynamicUnicycle, Unicycle
from nonholo_ctrl.simulate import SimulationResult, simulate

__version__ = "0.1.0"

__all__ = [
    "CarTrailers",
    "ChainedStabilizer",
    "ChainedSystem",
    "CircleStabilizer",
    "Controller",
    "DynamicUnicycle",
    "PathFollower",
    "PolarStabilizer",
    "PometStabilizer",
    "SimulationResult",
    "TeelMurrayWalsh",
    "TrailerStabilizer",
    "Unicycle",
    "arc_coordinates",
    "design_gains",
    "simulate",
    "wrap_angle",
]
