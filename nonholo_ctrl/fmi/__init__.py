"""Standalone FMUs (FMI 2.0 / 3.0 Co-Simulation) of the laws and plants and of python-control diagrams of our
blocks, LTI and expression blocks: :func:`export`; co-simulation of controllers and plants, Python or FMU, any mix:
:func:`cosimulate`, :class:`System`, :class:`Fmu` (instances of the :class:`~nonholo_ctrl.protocol.Component`
contract); a cart plant FMU as a Plant: :class:`FmuPlant`."""

from typing import Any

from nonholo_ctrl.cmodel.compiler import find_compiler
from nonholo_ctrl.cosim.components import (
    Fmi2Component,
    Fmi3Component,
    Fmu,
    FmuComponent,
    LawComponent,
    NoiseComponent,
    PlantComponent,
)
from nonholo_ctrl.fmi.master import System, all_fmus, cosimulate
from nonholo_ctrl.fmi.plant import FmuPlant

__all__ = ["Fmi2Component", "Fmi3Component", "Fmu", "FmuComponent", "FmuPlant", "LawComponent", "NoiseComponent",
           "PlantComponent", "System", "all_fmus", "cosimulate", "export", "find_compiler"]


def __getattr__(name: str) -> Any:
    """:func:`export` on first use: it takes python-control diagrams too, and importing python-control (with
    matplotlib) is not what every use of this package (the native kernels, an FMU plant) should pay."""
    if name == "export":
        from nonholo_ctrl.fmi.diagram_fmu import export

        return export
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
