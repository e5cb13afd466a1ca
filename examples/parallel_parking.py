"""Parallel parking: a Reeds-Shepp path (rsplan) with cusps, followed forward, stopped and reversed."""

import numpy as np

from nonholo_ctrl.laws.path_follower import PathFollower
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.paths import reeds_shepp
from nonholo_ctrl.simulate import simulate

goal = np.array([0.6, -0.7, 0.0])
path = reeds_shepp((0.0, 0.0, 0.0), goal, turning_radius=1.0, speed=0.5, tolerance=0.001)
follower = PathFollower.from_path(path, gamma=2.0, k=2.0)
result = simulate(Unicycle(), follower, path.points[0], 40.0, 0.005, method="euler")
print(f"{len(path.points)} points, cusps at {path.cusps.tolist()}, length {path.length:.4f}")
print("final configuration:", np.round(result.states[-1], 6), "goal:", goal)
