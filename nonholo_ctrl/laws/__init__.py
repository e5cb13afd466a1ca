"""Feedback laws following the controller protocol of :mod:`nonholo_ctrl.protocol`."""

from nonholo_ctrl.laws.baselines import PolarStabilizer, PometStabilizer
from nonholo_ctrl.laws.chained import ChainedStabilizer
from nonholo_ctrl.laws.circle import CircleStabilizer, circle_law
from nonholo_ctrl.laws.design import DesignedGains, design_gains
from nonholo_ctrl.laws.path_follower import PathFollower
from nonholo_ctrl.laws.path_validation import split_segments, validate_sequence
from nonholo_ctrl.laws.teel_murray_walsh import TeelMurrayWalsh
from nonholo_ctrl.laws.trailer import TrailerStabilizer

__all__ = [
    "ChainedStabilizer",
    "CircleStabilizer",
    "DesignedGains",
    "PathFollower",
    "PolarStabilizer",
    "PometStabilizer",
    "TeelMurrayWalsh",
    "TrailerStabilizer",
    "circle_law",
    "design_gains",
    "split_segments",
    "validate_sequence",
]
