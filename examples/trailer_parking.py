"""
Car with two trailers: parking beside the goal
==============================================

Park a car with two trailers 0.5 m beside its goal through the chained form of chapter 5.

Run: python examples/trailer_parking.py [outdir]   (writes the manoeuvre figure into outdir if given)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from nonholo_ctrl.laws.trailer import TrailerStabilizer
from nonholo_ctrl.registry import plant_for
from nonholo_ctrl.simulate import simulate

QUICK = os.environ.get("NONHOLO_EXAMPLES_QUICK") == "1"  # short horizons (the docs gallery sets it)
T = 40.0 if QUICK else 120.0


def main(outdir: Path | None = None) -> None:
    goal = (2.0, 1.0, 0.3)  # rear trailer's axle at (2, 1), every unit heading 0.3 rad
    stab = TrailerStabilizer(lengths=(1.0, 1.0), goal=goal, K=2.0, kappa=3.0)
    # start 0.5 m to the left of the goal, all units aligned with it
    q0 = np.array([goal[0] - 0.5 * np.sin(goal[2]), goal[1] + 0.5 * np.cos(goal[2]), goal[2], goal[2], goal[2]])
    result = simulate(plant_for(stab), stab, q0, T, 0.05, method="exact")
    q_e = stab.goal_frame(result.final())
    report = result.info["domain"]
    print(f"position error {np.hypot(q_e[0], q_e[1]):.3g} m, angle errors {np.round(q_e[2:], 6)} rad")
    print(f"smallest domain margin {report.min_margin:.3f}; left the domain: {report.left_domain}")
    if outdir is not None:
        from nonholo_ctrl.experiments.chapter6 import parking_figure

        path = parking_figure(Path(outdir), "trailer_parking.png", result, stab, "two trailers, goal (2, 1, 0.3)")
        print("wrote", path)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
