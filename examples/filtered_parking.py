"""
A filtered, rate-limited parking diagram
========================================

A user's diagram around the circle law: low-pass on the measured pose, saturation and rate limit after the law.

    unicycle (x, y, theta) -> filter (first-order low-pass from ct.c2d, x_f, y_f, theta_f)
    -> circle law (v_cmd, omega_cmd) -> saturation (v_sat, omega_sat) -> rate limiter (v, omega) -> unicycle

Simulated with python-control here; :mod:`nonholo_ctrl.fmi.diagram` flattens the same diagram for export
(``controller()`` is the part an FMU would hold, ``closed_loop()`` adds the plant).
Run: ``python examples/filtered_parking.py [OUTDIR]``; writes filtered_parking.png.
"""

from __future__ import annotations

import sys
from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from nonholo_ctrl import blocks, plots
from nonholo_ctrl.experiments.chapter3 import THESIS_START

DT = 0.01
POSE = ("x", "y", "theta")


def low_pass(dt: float = DT, tau: float = 0.03) -> ct.StateSpace:
    """1 / (tau s + 1) on each of x, y, theta, discretised by ct.c2d (zero-order hold)."""
    lag = ct.c2d(ct.tf([1.0], [tau, 1.0]), dt)
    per_signal = ct.ss(lag)
    eye = np.eye(3)
    return ct.ss(np.kron(eye, per_signal.A), np.kron(eye, per_signal.B), np.kron(eye, per_signal.C),
                 np.kron(eye, per_signal.D), dt, inputs=list(POSE), outputs=[f"{s}_f" for s in POSE],
                 states=[f"{s}_lag" for s in POSE], name="filter")


def controller(dt: float = DT) -> ct.InterconnectedSystem:
    """filter -> circle law -> saturation -> rate limiter: inputs x, y, theta; outputs v, omega."""
    law = blocks.circle_stabilizer(dt, deadband=0.01, inputs=[f"{s}_f" for s in POSE],
                                   outputs=["v_cmd", "omega_cmd"], name="law")
    sat = blocks.saturation(dt, limits=[1.0, 2.0], signals=["v_cmd", "omega_cmd"], outputs=["v_sat", "omega_sat"])
    limit = blocks.rate_limiter(dt, rates=[2.0, 8.0], signals=["v_sat", "omega_sat"], outputs=["v", "omega"])
    return ct.interconnect([low_pass(dt), law, sat, limit], inputs=list(POSE), outputs=["v", "omega"],
                           name="controller")


def closed_loop(dt: float = DT) -> ct.InterconnectedSystem:
    """The controller closed through blocks.unicycle; outputs the pose and (v, omega)."""
    return ct.interconnect([controller(dt), blocks.unicycle(dt)], inputs=[],
                           outputs=[*POSE, "v", "omega"], name="filtered_parking")


def initial_state(dt: float = DT) -> np.ndarray:
    """The thesis start; the filter at rest on the measured pose, the law's and rate limiter's states zero."""
    loop = closed_loop(dt)
    lag = low_pass(dt)
    at_rest = float(lag.B[0, 0] / (1.0 - lag.A[0, 0]))  # filter state whose output equals a constant input
    labels = list(loop.state_labels)
    x0 = np.zeros(loop.nstates)
    for s, value in zip(POSE, THESIS_START, strict=True):
        x0[labels.index(f"unicycle_{s}")] = value
        x0[labels.index(f"controller_filter_{s}_lag")] = value * at_rest
    return x0


def simulate(t_final: float = 8.0, dt: float = DT) -> ct.TimeResponseData:
    """Park from :func:`initial_state` with python-control."""
    time = dt * np.arange(round(t_final / dt) + 1)
    return ct.input_output_response(closed_loop(dt), time, 0.0, initial_state=initial_state(dt))


def main(outdir: str = ".") -> Path:
    """Simulate and save the path and the inputs as filtered_parking.png."""
    resp = simulate()
    x, y, _theta, v, omega = resp.outputs
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.plot(x, y)
    ax1.set(xlabel="x [m]", ylabel="y [m]", title="path", aspect="equal")
    ax2.plot(resp.time, v, label="v [m/s]")
    ax2.plot(resp.time, omega, label="omega [rad/s]")
    ax2.set(xlabel="t [s]", title="saturated, rate-limited inputs")
    ax2.legend()
    return plots.save(fig, outdir, "filtered_parking.png")


if __name__ == "__main__":
    print(main(*sys.argv[1:]))
