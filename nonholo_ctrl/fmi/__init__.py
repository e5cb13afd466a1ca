"""Standalone FMUs (FMI 2.0 / 3.0 Co-Simulation) of the laws and plants: :func:`export`."""

from nonholo_ctrl.fmi.exporter import export, find_compiler

__all__ = ["export", "find_compiler"]
