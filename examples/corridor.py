"""
Corridor path following (section 4.3)
=====================================

The corridor of section 4.3 (Figures 4.4-4.6): follow six configurations with the PathFollower.

Run: ``python examples/corridor.py [OUTDIR]`` (with OUTDIR: writes corridor.png, the driven and the nominal path).
"""

import os
import sys

import numpy as np

from nonholo_ctrl import plots
from nonholo_ctrl.analysis import nominal_path
from nonholo_ctrl.experiments.chapter4 import CORRIDOR, CORRIDOR_Q0, config_error, corridor_follower
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.simulate import simulate

QUICK = os.environ.get("NONHOLO_EXAMPLES_QUICK") == "1"  # short horizons (the docs gallery sets it)
T = 20.0 if QUICK else 40.0

follower = corridor_follower(gamma=2.0, k=2.0)
result = simulate(Unicycle(), follower, CORRIDOR_Q0, T, 0.005, method="euler")
print("arc lengths d_i (4.7):", np.round(follower.arc_lengths, 6))
print(f"configuration error to p6 at t = {T:g} s:", config_error(result.states[-1], CORRIDOR[-1]))

if len(sys.argv) > 1:
    fig, ax = plots.new_figure(width=6, height=5)
    nominal = nominal_path(CORRIDOR)
    ax.plot(nominal[:, 0], nominal[:, 1], "k--", lw=1, label="nominal path (4.5)")
    ax.plot(CORRIDOR[:, 0], CORRIDOR[:, 1], "ks", ms=4, label="p_1..p_6")
    plots.plot_path(ax, result.states, label=f"driven, t <= {T:g} s")
    ax.legend(loc="lower center")
    print("wrote", plots.save(fig, sys.argv[1], "corridor.png"))
