"""Feedback laws following the controller protocol of :mod:`nonholo_ctrl.laws.protocol`."""

from nonholo_ctrl.laws.circle import CircleStabilizer, circle_law
from nonholo_ctrl.laws.protocol import Controller, StatelessLaw

__all__ = ["CircleStabilizer", "Controller", "StatelessLaw", "circle_law"]
