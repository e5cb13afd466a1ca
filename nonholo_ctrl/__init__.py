"""nonholo_ctrl: exponentially convergent feedback for nonholonomic mobile robots (Sørdalen 1993)."""

from importlib import metadata as _metadata

from nonholo_ctrl.geometry import arc_coordinates, wrap_angle
from nonholo_ctrl.laws import (
    ChainedStabilizer,
    CircleStabilizer,
    PathFollower,
    PolarStabilizer,
    PometStabilizer,
    TeelMurrayWalsh,
    TrailerStabilizer,
    design_gains,
)
from nonholo_ctrl.loop import ClosedLoop
from nonholo_ctrl.models import CarTrailers, ChainedSystem, DynamicUnicycle, Unicycle
from nonholo_ctrl.protocol import Controller, Plant
from nonholo_ctrl.simulate import SimulationResult, simulate

try:
    __version__ = _metadata.version("nonholo-ctrl")
except _metadata.PackageNotFoundError:  # pragma: no cover - running from a source tree without installing
    __version__ = "0+unknown"

__all__ = [
    "CarTrailers",
    "ChainedStabilizer",
    "ChainedSystem",
    "CircleStabilizer",
    "ClosedLoop",
    "Controller",
    "DynamicUnicycle",
    "PathFollower",
    "Plant",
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
