"""Standalone FMUs (FMI 2.0 / 3.0 Co-Simulation) of the laws and plants: :func:`export`; co-simulation of
controllers and plants, Python or FMU, any mix: :func:`cosimulate`, :class:`System`, :class:`Fmu`."""

from nonholo_ctrl.fmi.components import Fmu, FmuComponent, LawComponent, NoiseComponent, PlantComponent
from nonholo_ctrl.fmi.exporter import export, find_compiler
from nonholo_ctrl.fmi.master import System, cosimulate

__all__ = ["Fmu", "FmuComponent", "LawComponent", "NoiseComponent", "PlantComponent", "System", "cosimulate", "export",
           "find_compiler"]
