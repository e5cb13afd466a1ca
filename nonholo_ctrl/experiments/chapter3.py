"""Figures 3.3-3.16 of the thesis: the circle law, its robustness studies and the comparison with Pomet's law."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.patches import Circle

from nonholo_ctrl import plots
from nonholo_ctrl.geometry import wrap_angle
from nonholo_ctrl.laws.baselines import PometStabilizer
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.models.unicycle import DynamicUnicycle, Unicycle
from nonholo_ctrl.simulate import SimulationResult, simulate

#: The start of sections 3.4.1-3.4.5, just left of the y-axis.
THESIS_START = (-0.05, 1.0, np.pi / 2)
#: Euler with the thesis's step (section 3.4).
DT = 0.005
NOISE_SIGMA = 0.05
WHEEL_GAINS = (1.2, 1.0)


def unit_circle_starts(n: int = 8, theta0: float = np.pi / 2) -> np.ndarray:
    """Starts evenly spaced on the unit circle (angles 2 pi j / n) with one heading (Figure 3.3).

    Parameters
    ----------
    n : int, default 8
        How many.
    theta0 : float, default pi/2
        Their heading, rad.

    Returns
    -------
    ndarray, shape (n, 3)
        (x, y, theta) in (m, m, rad).
    """
    phi = 2.0 * np.pi * np.arange(n) / n
    return np.stack([np.cos(phi), np.sin(phi), np.full(n, theta0)], axis=-1)


def _first_crossing(res: SimulationResult) -> float:
    x = res.states[:, 0]
    idx = np.nonzero(np.sign(x[1:]) != np.sign(x[:-1]))[0]
    return float(res.time[idx[0] + 1]) if idx.size else float("nan")


def _config_error(q: np.ndarray) -> float:
    return float(np.sqrt(q[0] ** 2 + q[1] ** 2 + wrap_angle(q[2]) ** 2))


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> list[str]:
    """Regenerate Figures 3.3-3.16 into ``outdir`` and return the summary lines.

    Parameters
    ----------
    outdir : Path
        The folder for the figures.
    quick : bool, default False
        Horizons of 2 s (Pomet's law 3 s) instead of 10 s (30 s).
    progress : callable, optional
        ``progress(message)`` for each figure group.

    Returns
    -------
    list of str
        Markdown lines with the measured numbers.
    """
    horizon = 2.0 if quick else 10.0
    pomet_horizon = 3.0 if quick else 30.0
    law = CircleStabilizer.as_printed()  # the thesis's gains are the registry's defaults
    cart = Unicycle()
    lines = [f"## Chapter 3: the circle-based posture stabiliser (k = {law.k:g}, gamma = {law.gamma:g}, Euler, "
             f"dt = {DT:g})", ""]
    lines += ["| run | figure(s) | final configuration error | notes |", "|---|---|---|---|"]

    progress("[chapter3] Figure 3.3: unit-circle starts")
    starts = unit_circle_starts()
    circ = simulate(cart, law, starts, horizon, DT, method="euler")
    fig, ax = plots.new_figure(width=6, height=6)
    plots.plot_path(ax, circ.states)
    ax.set_title("Fig. 3.3: starts on the unit circle, theta(0) = pi/2")
    plots.save(fig, outdir, "fig3_03_unit_circle.png")
    errs = [_config_error(q) for q in circ.states[-1]]
    lines.append(f"| 8 unit-circle starts | 3.3 | max {max(errs):.2e} at t = {horizon:g} | |")

    progress("[chapter3] Figure 3.4: parallel start (0, 1, 0)")
    par = simulate(cart, law, [0.0, 1.0, 0.0], horizon, DT, method="euler")
    fig, ax = plots.new_figure()
    plots.plot_path(ax, par.states)
    ax.set_title("Fig. 3.4: q(0) = (0, 1, 0), on the discontinuity surface")
    plots.save(fig, outdir, "fig3_04_parallel_start.png")
    lines.append(f"| q0 = (0, 1, 0) | 3.4 | {_config_error(par.states[-1]):.2e} | |")

    progress("[chapter3] Figures 3.5-3.7: nominal run crossing the y-axis")
    nom = simulate(cart, law, THESIS_START, horizon, DT, method="euler")
    fig, ax = plots.new_figure()
    plots.plot_path(ax, nom.states)
    ax.axvline(0.0, color="grey", lw=0.8, ls=":")
    ax.set_title("Fig. 3.5: crossing the y-axis, q(0) = (-0.05, 1, pi/2)")
    plots.save(fig, outdir, "fig3_05_nominal_path.png")
    fig, axes = plots.new_figure(3, 1, height=6.5, sharex=True)
    for ax, j, name in zip(axes, range(3), ("x [m]", "y [m]", "theta [rad]"), strict=True):
        plots.plot_time(ax, nom.time, nom.states[:, j], name)
    axes[0].set_title("Fig. 3.6: x(t), y(t), theta(t)")
    plots.save(fig, outdir, "fig3_06_states.png")
    fig, axes = plots.new_figure(2, 1, height=5, sharex=True)
    plots.plot_time(axes[0], nom.time, nom.inputs[:, 0], "v [m/s]", drawstyle="steps-post")
    plots.plot_time(axes[1], nom.time, nom.inputs[:, 1], "omega [rad/s]", drawstyle="steps-post")
    axes[0].set_title("Fig. 3.7: inputs, discontinuous where x = 0")
    plots.save(fig, outdir, "fig3_07_inputs.png")
    i5 = int(np.argmin(np.abs(nom.time - min(5.0, horizon))))
    lines.append(
        f"| nominal | 3.5-3.7 | {_config_error(nom.states[-1]):.2e} | y-axis crossed once at t = "
        f"{_first_crossing(nom):.3f}; abs(a({nom.time[i5]:g})/a(0)) = {abs(nom.a[i5] / nom.a[0]):.2e}; "
        f"peak abs(v) = {np.abs(nom.inputs[:, 0]).max():.3f}, peak abs(omega) = {np.abs(nom.inputs[:, 1]).max():.3f} |"
    )

    progress("[chapter3] Figures 3.8-3.9: measurement noise")
    noisy = simulate(cart, law, THESIS_START, horizon, DT, method="euler", noise=NOISE_SIGMA, seed=1)
    fig, ax = plots.new_figure()
    plots.plot_path(ax, noisy.states)
    ax.add_patch(Circle((0, 0), NOISE_SIGMA, fill=False, ls="--"))
    ax.set_title("Fig. 3.8: measurement noise, sigma = 0.05")
    plots.save(fig, outdir, "fig3_08_noise_path.png")
    fig, ax = plots.new_figure()
    plots.plot_path(ax, noisy.states)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(-3 * NOISE_SIGMA, 3 * NOISE_SIGMA)
    ax.set_ylim(-3 * NOISE_SIGMA, 3 * NOISE_SIGMA)
    ax.set_title("Fig. 3.9: the same run near the origin")
    plots.save(fig, outdir, "fig3_09_noise_zoom.png")
    tail = noisy.time >= 0.5 * horizon
    rms = float(np.sqrt(np.mean(np.sum(noisy.states[tail, :2] ** 2, axis=-1))))
    lines.append(f"| noise sigma = 0.05 | 3.8-3.9 | {_config_error(noisy.states[-1]):.2e} | "
                 f"RMS distance to the origin over the second half: {rms:.3f} |")

    progress("[chapter3] Figures 3.10-3.11: unbalanced wheels")
    unb = simulate(Unicycle(wheel_gains=WHEEL_GAINS), law, THESIS_START, horizon, DT, method="euler")
    fig, ax = plots.new_figure()
    plots.plot_path(ax, unb.states, label="unbalanced wheels")
    plots.plot_path(ax, nom.states, label="nominal", ls="--", alpha=0.6)
    ax.legend()
    ax.set_title("Fig. 3.10: unbalanced wheels, gains (1.2, 1)\napplied input [[1.1, 0.1], [0.1, 1.1]] u")
    plots.save(fig, outdir, "fig3_10_unbalanced_path.png")
    fig, ax = plots.new_figure()
    plots.plot_time(ax, unb.time, unb.alpha, "alpha [rad]", label="unbalanced")
    plots.plot_time(ax, nom.time, nom.alpha, "alpha [rad]", label="nominal", ls="--")
    ax.legend()
    ax.set_title("Fig. 3.11: orientation error alpha(t)")
    plots.save(fig, outdir, "fig3_11_unbalanced_alpha.png")
    lines.append(f"| unbalanced wheels | 3.10-3.11 | {_config_error(unb.states[-1]):.2e} | "
                 f"max alpha overshoot {max(0.0, float(-np.min(unb.alpha * np.sign(unb.alpha[0])))):.3f} rad |")

    progress("[chapter3] Figures 3.12-3.14: torque inputs")
    torque = DynamicUnicycle()
    dyn = simulate(torque, law, [*THESIS_START, 0.0, 0.0], horizon, DT, method="euler")
    fig, ax = plots.new_figure()
    plots.plot_path(ax, dyn.states)
    ax.set_title(f"Fig. 3.12: torque inputs, k1 = {torque.k1:g}, k2 = {torque.k2:g}")
    plots.save(fig, outdir, "fig3_12_torque_path.png")
    fig, ax = plots.new_figure()
    plots.plot_time(ax, dyn.time, dyn.alpha, "alpha [rad]")
    ax.set_title("Fig. 3.13: alpha(t) with torque inputs")
    plots.save(fig, outdir, "fig3_13_torque_alpha.png")
    fig, axes = plots.new_figure(2, 1, height=5, sharex=True)
    plots.plot_time(axes[0], dyn.time, dyn.states[:, 3], "v_r [m/s]")
    plots.plot_time(axes[1], dyn.time, dyn.states[:, 4], "omega_r [rad/s]")
    axes[0].set_title("Fig. 3.14: actual velocities v_r(t), omega_r(t)")
    plots.save(fig, outdir, "fig3_14_torque_velocities.png")
    lines.append(f"| torque inputs | 3.12-3.14 | {_config_error(dyn.states[-1, :3]):.2e} | "
                 f"final abs(v_r), abs(omega_r) = {abs(dyn.states[-1, 3]):.1e}, {abs(dyn.states[-1, 4]):.1e} |")

    progress("[chapter3] Figures 3.15-3.16: Pomet's time-varying law")
    pomet = PometStabilizer()
    pom = simulate(cart, pomet, THESIS_START, pomet_horizon, DT, method="euler")
    ref = simulate(cart, law, THESIS_START, pomet_horizon, DT, method="euler")
    v = pom.inputs[:, 0]
    cusps = int(np.count_nonzero(np.sign(v[1:]) * np.sign(v[:-1]) < 0))
    fig, ax = plots.new_figure()
    plots.plot_path(ax, pom.states)
    ax.set_title(f"Fig. 3.15: Pomet's law (lambda = {pomet.lam:g}, a = {pomet.a:g})")
    plots.save(fig, outdir, "fig3_15_pomet_path.png")
    fig, ax = plots.new_figure()
    plots.plot_time(ax, pom.time, pom.states[:, 2], "theta [rad]", label="Pomet")
    plots.plot_time(ax, ref.time, ref.states[:, 2], "theta [rad]", label="circle law", ls="--")
    ax.legend()
    ax.set_title("Fig. 3.16: theta(t), Pomet's law vs the circle law")
    plots.save(fig, outdir, "fig3_16_pomet_theta.png")
    lines.append(f"| Pomet's law | 3.15-3.16 | {_config_error(pom.states[-1]):.2e} at t = {pomet_horizon:g} "
                 f"(circle law: {_config_error(ref.states[-1]):.2e}) | {cusps} cusps (sign changes of v) |")
    return lines
