"""
Parallel parking on a Reeds-Shepp path
======================================

Parallel parking: a Reeds-Shepp path (rsplan) with cusps, followed forward, stopped and reversed.

Run: ``python examples/parallel_parking.py [OUTDIR]`` (with OUTDIR: writes parallel_parking.png, path and speed).
"""

import os
import sys

import numpy as np

from nonholo_ctrl import plots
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

if len(sys.argv) > 1:
    fig, (top, bottom) = plots.new_figure(2, 1, width=6, height=7)
    top.plot(path.points[:, 0], path.points[:, 1], "k.", ms=4, label="path points")
    plots.plot_path(top, result.states, label="driven")
    top.legend()
    plots.plot_time(bottom, result.time, result.inputs[:, 0], "v [m/s]")
    print("wrote", plots.save(fig, sys.argv[1], "parallel_parking.png"))
