"""
Parallel parking on a Reeds-Shepp path
======================================

Parallel parking: a Reeds-Shepp path (rsplan) with cusps, followed forward, stopped and reversed."""

import os

import numpy as np

from nonholo_ctrl.laws.path_follower import PathFollower
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.paths import reeds_shepp
from nonholo_ctrl.simulate import simulate

QUICK = os.environ.get("NONHOLO_EXAMPLES_QUICK") == "1"  # short horizons (the docs gallery sets it)
T = 15.0 if QUICK else 40.0

goal = np.array([0.6, -0.7, 0.0])
path = reeds_shepp((0.0, 0.0, 0.0), goal, turning_radius=1.0, speed=0.5, tolerance=0.001)
follower = PathFollower.from_path(path, gamma=2.0, k=2.0)
result = simulate(Unicycle(), follower, path.points[0], T, 0.005, method="euler")
print(f"{len(path.points)} points, cusps at {path.cusps.tolist()}, length {path.length:.4f}")
print(f"configuration at t = {T:g} s:", np.round(result.states[-1], 6), "goal:", goal)
