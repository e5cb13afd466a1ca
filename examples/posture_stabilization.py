"""
Posture stabilisation with the circle law
=========================================

Park the cart with the circle law (chapter 3) from the thesis's start and from a batch of random starts.

Run: ``python examples/posture_stabilization.py [OUTDIR]``; writes posture_stabilization.png.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import nonholo_ctrl as nc
from nonholo_ctrl import plots


def main(outdir: str = ".") -> Path:
    """Simulate, print the final errors and save the paths."""
    gains = nc.design_gains(T_a=5.0, T_alpha=1.0, n_a=0.01, n_alpha=0.01)
    law = nc.CircleStabilizer(gamma=gains.gamma, k=gains.k)
    single = nc.simulate(nc.Unicycle(), law, [-0.05, 1.0, np.pi / 2], 10.0, 0.005, method="euler")
    starts = np.random.default_rng(1).uniform([-2, -2, -np.pi], [2, 2, np.pi], size=(50, 3))
    batch = nc.simulate(nc.Unicycle(), law, starts, 10.0, 0.005)
    final = batch.states[-1]
    print(f"gains: k = {gains.k:.3f}, gamma = {gains.gamma:.3f}")
    print(f"thesis start: ||q(10)|| = {np.linalg.norm(single.states[-1]):.2e}")
    print(f"50 random starts: max position error {np.hypot(final[:, 0], final[:, 1]).max():.2e}, "
          f"max heading error {np.abs(nc.wrap_angle(final[:, 2])).max():.2e}")
    fig, ax = plots.new_figure(width=6, height=6)
    plots.plot_path(ax, batch.states, lw=0.7)
    plots.plot_path(ax, single.states, color="k", lw=2)
    ax.set_title("Circle law: 50 random starts and the thesis start")
    return plots.save(fig, outdir, "posture_stabilization.png")


if __name__ == "__main__":
    print(main(*sys.argv[1:]))
