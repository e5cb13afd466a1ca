"""
Corridor path following (section 4.3)
=====================================

The corridor of section 4.3 (Figures 4.4-4.6): follow six configurations with the PathFollower."""

import os

import numpy as np

from nonholo_ctrl.experiments.chapter4 import CORRIDOR, CORRIDOR_Q0, config_error, corridor_follower
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.simulate import simulate

QUICK = os.environ.get("NONHOLO_EXAMPLES_QUICK") == "1"  # short horizons (the docs gallery sets it)
T = 10.0 if QUICK else 40.0

follower = corridor_follower(gamma=2.0, k=2.0)
result = simulate(Unicycle(), follower, CORRIDOR_Q0, T, 0.005, method="euler")
print("arc lengths d_i (4.7):", np.round(follower.arc_lengths, 6))
print(f"configuration error to p6 at t = {T:g} s:", config_error(result.states[-1], CORRIDOR[-1]))
