"""Feedback laws following the controller protocol of :mod:`nonholo_ctrl.laws.protocol`."""

from nonholo_ctrl.laws.baselines import PolarStabilizer, PometStabilizer
from nonholo_ctrl.laws.circle import CircleStabilizer, circle_law
from nonholo_ctrl.laws.design import DesignedGains, design_gains
from nonholo_ctrl.laws.protocol import Controller, StatelessLaw

__all__ = [
    "CircleStabilizer",
    "Controller",
    "DesignedGains",
    "PolarStabilizer",
    "PometStabilizer",
    "StatelessLaw",
    "circle_law",
    "design_gains",
]
