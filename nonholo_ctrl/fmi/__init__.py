"""Standalone FMUs (FMI 2.0 / 3.0 Co-Simulation) of the laws and plants: :func:`export`; co-simulation of
controllers and plants, Python or FMU, any mix: :func:`cosimulate`, :class:`System`, :class:`Fmu` (instances of
the :class:`~nonholo_ctrl.protocol.Component` contract); a cart plant FMU as a Plant: :class:`FmuPlant`."""

from nonholo_ctrl.fmi.components import (
    Fmi2Component,
    Fmi3Component,
    Fmu,
    FmuComponent,
    LawComponent,
    NoiseComponent,
    PlantComponent,
)
from nonholo_ctrl.fmi.exporter import export, find_compiler
from nonholo_ctrl.fmi.master import System, all_fmus, cosimulate
from nonholo_ctrl.fmi.plant import FmuPlant

__all__ = ["Fmi2Component", "Fmi3Component", "Fmu", "FmuComponent", "FmuPlant", "LawComponent", "NoiseComponent",
           "PlantComponent", "System", "all_fmus", "cosimulate", "export", "find_compiler"]
