"""Standalone FMUs (FMI 2.0 / 3.0 Co-Simulation) of the laws and plants and of python-control diagrams of our
blocks, LTI and expression blocks: :func:`export`; co-simulation of
controllers and plants, Python or FMU, any mix: :func:`cosimulate`, :class:`System`, :class:`Fmu`."""

from nonholo_ctrl.fmi.components import Fmu, FmuComponent, LawComponent, NoiseComponent, PlantComponent
from nonholo_ctrl.fmi.diagram_fmu import export
from nonholo_ctrl.fmi.exporter import find_compiler
from nonholo_ctrl.fmi.master import System, cosimulate

__all__ = ["Fmu", "FmuComponent", "LawComponent", "NoiseComponent", "PlantComponent", "System", "cosimulate", "export",
           "find_compiler"]
