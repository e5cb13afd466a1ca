"""
Block diagram with python-control
=================================

A block diagram with python-control: circle law at Ts = 0.05 s, cart at 0.005 s, noise, saturation, a gust.

    cart (x, y, theta) -> noise (x_meas, ...) -> circle law (v_cmd, omega_cmd) -> hold every 10 samples
    -> saturation (v_sat, omega_sat) -> summing junction (omega = omega_sat + omega_gust) -> cart

Run: ``python examples/block_diagram.py [OUTDIR]``; writes block_diagram.png (python-control's own plot).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from nonholo_ctrl import blocks

DT = 0.005  # plant period; the controller runs at 10 * DT through the rate transition
QUICK = os.environ.get("NONHOLO_EXAMPLES_QUICK") == "1"  # short horizons (the docs gallery sets it)
T_FINAL = 5.0 if QUICK else 10.0


def build(dt: float = DT, hold: int = 10) -> ct.InterconnectedSystem:
    """The closed loop, wired by signal names; input omega_gust, outputs the pose and the applied inputs."""
    cart = blocks.unicycle(dt, inputs=["v_sat", "omega"])
    noise = blocks.measurement_noise(dt, sigma=[0.002, 0.002, 0.002], seed=7)
    law = blocks.circle_stabilizer(dt, deadband=0.01, inputs=["x_meas", "y_meas", "theta_meas"],
                                   outputs=["v_cmd", "omega_cmd"])
    held = blocks.rate_transition(dt, factor=hold, signals=["v_cmd", "omega_cmd"], outputs=["v_held", "omega_held"])
    sat = blocks.saturation(dt, limits=[1.5, 4.0], signals=["v_held", "omega_held"], outputs=["v_sat", "omega_sat"])
    gust = ct.summing_junction(inputs=["omega_sat", "omega_gust"], output="omega", dt=dt, name="gust")
    return ct.interconnect([cart, noise, law, held, sat, gust], inputs=["omega_gust"],
                           outputs=["x", "y", "theta", "v_sat", "omega"], name="closed_loop")


def simulate(t_final: float = T_FINAL, dt: float = DT) -> ct.TimeResponseData:
    """Run the diagram from the thesis start with a 0.5 rad/s gust on omega during t in [3, 3.5)."""
    loop = build(dt)
    time = np.arange(0.0, t_final + dt / 2, dt)
    gust = np.where((time >= 3.0) & (time < 3.5), 0.5, 0.0)
    x0 = np.zeros(loop.nstates)
    x0[:3] = [-0.05, 1.0, np.pi / 2]
    return ct.input_output_response(loop, time, gust, initial_state=x0)


def main(outdir: str = ".") -> Path:
    """Simulate and save python-control's time-response plot as block_diagram.png."""
    resp = simulate()
    cplt = resp.plot()
    fig = cplt.figure
    fig.set_size_inches(8, 9)
    path = Path(outdir) / "block_diagram.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(main(*sys.argv[1:]))
