"""
Chained system of dimension 4 (section 6.7)
===========================================

Section 6.7: the K-exponential law on the chained system of dimension 4, against Teel-Murray-Walsh.

Run: python examples/chained_n4.py [outdir]   (writes chained_n4.png into outdir if given)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from nonholo_ctrl import plots
from nonholo_ctrl.laws.chained import ChainedStabilizer
from nonholo_ctrl.laws.chained_symbolic import chained_law
from nonholo_ctrl.laws.teel_murray_walsh import TeelMurrayWalsh
from nonholo_ctrl.models.chained import ChainedSystem
from nonholo_ctrl.simulate import simulate

QUICK = os.environ.get("NONHOLO_EXAMPLES_QUICK") == "1"  # short horizons (the docs gallery sets it)
T = 20.0 if QUICK else 60.0


def main(outdir: Path | None = None) -> None:
    x0 = [0.0, -0.1, 0.1, 1.0]
    plant = ChainedSystem(4)
    law = ChainedStabilizer(4, lambdas=1.0, K=2.0, kappa=3.0)
    print("generated u2 (s_j = x_j / k^(j-2)):", chained_law(4).u2_expr())
    exp_run = simulate(plant, law, x0, T, 0.05, method="euler")
    tmw_run = simulate(plant, TeelMurrayWalsh(), x0, T, 0.05, method="euler")
    for name, r in (("K-exponential", exp_run), ("Teel-Murray-Walsh", tmw_run)):
        print(f"{name:>18}: ||x({T:g})|| = {np.linalg.norm(r.final()):.3g}, x({T:g}) = {np.round(r.final(), 6)}")
    print("latched k at the switching times:", np.round(exp_run.controller_states[::126, 0], 4))
    if outdir is not None:
        fig, axes = plots.new_figure(2, 1, height=6.0)
        for c in range(4):
            plots.plot_time(axes[0], exp_run.time, exp_run.states[:, c], "x (K-exponential)", label=f"x{c + 1}")
            plots.plot_time(axes[1], tmw_run.time, tmw_run.states[:, c], "x (TMW)", label=f"x{c + 1}")
        axes[0].legend()
        print("wrote", plots.save(fig, Path(outdir), "chained_n4.png"))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
