"""Chapter 4: the corridor of section 4.3 (Figures 4.4-4.6), Reeds-Shepp parallel parking, noise and wheel errors."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import geometry as geo
from nonholo_ctrl import plots
from nonholo_ctrl.analysis import distance_to_polyline, nominal_path
from nonholo_ctrl.laws.path_follower import PathFollower
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.paths import reeds_shepp
from nonholo_ctrl.simulate import SimulationResult, simulate

CORRIDOR = np.array([(1, 1, np.pi / 2), (1, 2, np.pi / 2), (2, 3, 0), (4, 3, 0), (5, 2, -np.pi / 2),
                     (5, 1, -np.pi / 2)])
CORRIDOR_SPEEDS = (0.0, 0.5, 0.5, 0.5, 0.5)
CORRIDOR_TOLERANCES = (0.001, 0.01, 0.01, 0.01, 0.01)
CORRIDOR_Q0 = (0.9, 0.9, 0.5)
PARKING_START = (0.0, 0.0, 0.0)
PARKING_GOAL = (0.6, -0.7, 0.0)
DT = 0.005


def corridor_follower(**gains: Any) -> PathFollower:
    """The follower of the corridor example of section 4.3 as printed (the registry's gains, k = gamma = 2, and no
    terminal mode) unless overridden.

    Parameters
    ----------
    **gains
        :class:`~nonholo_ctrl.laws.path_follower.PathFollower` keywords overriding those.

    Returns
    -------
    PathFollower
        The follower.
    """
    return PathFollower(CORRIDOR, CORRIDOR_SPEEDS, CORRIDOR_TOLERANCES, **{"terminal_tolerance": 0.0, **gains})


def config_error(states: np.ndarray, goal: npt.ArrayLike) -> np.ndarray:
    """The configuration error of each sample, with the heading wrapped.

    Parameters
    ----------
    states : ndarray, shape (M, >= 3)
        Recorded states (x, y, theta, ...).
    goal : array_like of 3 float
        (x, y, theta) in (m, m, rad).

    Returns
    -------
    ndarray, shape (M,)
        max |q - goal| over (x, y, theta) per sample (m and rad mixed, as the thesis's figures).
    """
    err = np.asarray(states)[..., :3] - np.asarray(goal, dtype=float)
    err[..., 2] = geo.wrap_angle(err[..., 2])
    return np.abs(err).max(axis=-1)


def _used_states(follower: PathFollower, r: SimulationResult) -> np.ndarray:
    last = follower.update(r.time[-1], r.controller_states[-1], r.measurements[-1])
    return np.concatenate([r.controller_states[1:], last[None]], axis=0)


def _path_metrics(follower: PathFollower, r: SimulationResult) -> dict:
    xc = _used_states(follower, r)
    k1 = int(np.argmax(xc[:, 0] >= 1))
    nominal = nominal_path(follower.points, step=0.002)
    alpha = geo.arc_coordinates(r.states[:, :3], follower.points[follower.index(xc)]).alpha
    v = r.inputs[:, 0]
    return {
        "t_p1": float(r.time[k1]),
        "max_dist": float(distance_to_polyline(r.states[k1:, :2], nominal[:, :2]).max()),
        "max_alpha": float(np.abs(alpha[k1:]).max()),
        "max_alpha_1s": float(np.abs(alpha[r.time >= r.time[k1] + 1.0]).max()),
        "max_dv": float(np.abs(np.diff(v)).max()),
        "final_err": float(config_error(r.states[-1], follower.points[-1])),
        "alpha": alpha,
        "nominal": nominal,
    }


def _draw_points(ax, points: np.ndarray) -> None:
    ax.quiver(points[:, 0], points[:, 1], np.cos(points[:, 2]), np.sin(points[:, 2]), angles="xy",
              scale_units="xy", scale=6.0, width=0.004, color="tab:red", zorder=3)
    ax.plot(points[:, 0], points[:, 1], "o", color="tab:red", ms=4, label="points $p_i$")
    # quiver does not enlarge the data limits: include the arrow tips so no arrow is clipped at the edge
    tips = points[:, :2] + np.stack([np.cos(points[:, 2]), np.sin(points[:, 2])], axis=-1) / 6.0
    ax.update_datalim(np.concatenate([points[:, :2], tips]))
    ax.autoscale_view()


def run(outdir: FsPath, quick: bool, progress: Callable[[str], None]) -> list[str]:
    """Write the chapter-4 figures into ``outdir`` and return markdown summary lines with the measured numbers.

    Parameters
    ----------
    outdir : Path
        The folder for the figures.
    quick : bool
        The corridor run over 30 s and the Reeds-Shepp run over 25 s instead of 100 s and 40 s.
    progress : callable
        ``progress(message)`` for each figure group.

    Returns
    -------
    list of str
        Markdown lines.
    """
    outdir = FsPath(outdir)
    t_corr = 30.0 if quick else 100.0
    lines = ["## Chapter 4: path following through a sequence of configurations (section 4.3)", ""]

    progress("corridor (Figures 4.4-4.6)")
    follower = corridor_follower()
    r = simulate(Unicycle(), follower, CORRIDOR_Q0, t_corr, DT, method="euler")
    m = _path_metrics(follower, r)
    fig, ax = plots.new_figure(width=5.5, height=5.0)
    ax.plot(m["nominal"][:, 0], m["nominal"][:, 1], "--", color="0.5", lw=1.5, label="nominal path")
    plots.plot_path(ax, r.states, label="cart", color="tab:blue")
    _draw_points(ax, CORRIDOR)
    ax.legend(loc="lower center")
    ax.set_title("Fig. 4.4: corridor, q0 = (0.9, 0.9, 0.5)")
    plots.save(fig, outdir, "fig4_04_corridor_path.png")
    fig, ax = plots.new_figure(width=6.0, height=3.5)
    plots.plot_time(ax, r.time, m["alpha"], r"$\alpha$ [rad]")
    ax.set_xlim(0, min(t_corr, 30.0))
    ax.set_title(r"Fig. 4.5: orientation error $\alpha(t)$")
    plots.save(fig, outdir, "fig4_05_alpha.png")
    fig, axes = plots.new_figure(2, 1, width=6.0, height=5.0, sharex=True)
    plots.plot_time(axes[0], r.time, r.inputs[:, 0], "v [m/s]")
    plots.plot_time(axes[1], r.time, r.inputs[:, 1], r"$\omega$ [rad/s]")
    axes[1].set_xlim(0, min(t_corr, 30.0))
    axes[0].set_title("Fig. 4.6: tangential and angular velocity")
    plots.save(fig, outdir, "fig4_06_inputs.png")
    err40 = config_error(r.states[np.searchsorted(r.time, 40.0 - 1e-9)], CORRIDOR[-1]) if t_corr >= 40 else None
    lines += [
        f"- Corridor: d = {np.round(follower.arc_lengths, 6).tolist()} (thesis: -1, -pi/2, -2, -pi/2, -1); "
        f"delta = {follower.delta:.4g}, lambda = {follower.lambda_n:.4g} of (4.20).",
        f"- Corridor (Euler, dt = {DT}): p1 reached at t = {m['t_p1']:.3f} s; afterwards max distance to the "
        f"nominal path {m['max_dist']:.2e}, max |alpha| {m['max_alpha']:.2e} ({m['max_alpha_1s']:.2e} from 1 s "
        f"later), max |v(t_k+1) - v(t_k)| {m['max_dv']:.2e}; configuration error to p6 at t = {t_corr:g} s: "
        f"{m['final_err']:.2e}" + (f", at t = 40 s: {err40:.2e}." if err40 is not None else "."),
    ]

    progress("Reeds-Shepp parallel parking")
    path = reeds_shepp(PARKING_START, PARKING_GOAL, turning_radius=1.0, speed=0.5, tolerance=0.001)
    pf = PathFollower.from_path(path, terminal_tolerance=0.0)
    t_rs = 25.0 if quick else 40.0
    rr = simulate(Unicycle(), pf, PARKING_START, t_rs, DT, method="euler")
    v = rr.inputs[:, 0]
    moving = np.abs(v) > 1e-6
    signs = np.sign(v[moving])
    reversals = int(np.sum(signs[1:] != signs[:-1]))
    cusp_dist = [float(np.linalg.norm(rr.states[:, :2] - path.points[c, :2], axis=1).min()) for c in path.cusps]
    fig, axes = plots.new_figure(1, 2, width=10.0, height=4.2)
    nom = nominal_path(path.points, 0.002)
    axes[0].plot(nom[:, 0], nom[:, 1], "--", color="0.5", lw=1.5, label="Reeds-Shepp path")
    plots.plot_path(axes[0], rr.states, label="cart", color="tab:blue")
    _draw_points(axes[0], path.points)
    axes[0].plot(path.points[path.cusps, 0], path.points[path.cusps, 1], "s", color="k", ms=6, label="cusps")
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title("Parallel parking (rsplan, turning radius 1)")
    plots.plot_time(axes[1], rr.time, v, r"v [m/s], $\omega$ [rad/s]", label="v")
    plots.plot_time(axes[1], rr.time, rr.inputs[:, 1], r"v [m/s], $\omega$ [rad/s]", label=r"$\omega$")
    axes[1].set_title("inputs")
    axes[1].legend()
    plots.save(fig, outdir, "fig4_rs_parallel_parking.png")
    lines.append(
        f"- Parallel parking {PARKING_START} -> {PARKING_GOAL} (Reeds-Shepp length {path.length:.4f}, "
        f"{len(path.points)} points, {len(path.cusps)} cusps): {reversals} speed reversals, max |dv| "
        f"{np.abs(np.diff(v)).max():.2e}, closest approach to the cusps {', '.join(f'{x:.1e}' for x in cusp_dist)}, "
        f"final configuration error {config_error(rr.states[-1], PARKING_GOAL):.2e}.")

    noise, gains = 0.002, (1.2, 1.0)
    progress(f"corridor with measurement noise sigma = {noise}")
    rn = simulate(Unicycle(), follower, CORRIDOR_Q0, t_corr, DT, method="euler", noise=noise, seed=4)
    progress(f"corridor with unbalanced wheels {gains}, from q0 and from p1")
    rw = simulate(Unicycle(wheel_gains=gains), follower, CORRIDOR_Q0, t_corr, DT, method="euler")
    rp = simulate(Unicycle(wheel_gains=gains), follower, CORRIDOR[0], t_corr, DT, method="euler")
    mn, mp = _path_metrics(follower, rn), _path_metrics(follower, rp)
    stuck_a = float(np.abs(rw.a[-len(rw.a) // 3:]).max())
    fig, axes = plots.new_figure(1, 2, width=10.0, height=4.5)
    axes[0].plot(mn["nominal"][:, 0], mn["nominal"][:, 1], "--", color="0.5", lw=1.5, label="nominal path")
    plots.plot_path(axes[0], rn.states, label=f"noise sigma = {noise}", color="tab:orange", lw=0.8)
    plots.plot_path(axes[0], rw.states, label="wheel gains (1.2, 1), q0", color="tab:red", lw=0.8)
    plots.plot_path(axes[0], rp.states, label="wheel gains (1.2, 1), from p1", color="tab:green", lw=0.8)
    axes[0].legend(loc="lower center", fontsize=8)
    axes[0].set_title("Corridor with measurement noise / unbalanced wheels")
    plots.plot_time(axes[1], rn.time, rn.inputs[:, 0], "v [m/s]", label=f"noise {noise}")
    plots.plot_time(axes[1], rp.time, rp.inputs[:, 0], "v [m/s]", label="wheel gains, from p1")
    axes[1].legend(fontsize=8)
    plots.save(fig, outdir, "fig4_corridor_noise_wheels.png")
    lines += [
        f"- Corridor with measurement noise sigma = {noise} (seed 4): max distance to the nominal path "
        f"{mn['max_dist']:.2e}, max |dv| {mn['max_dv']:.2e}, final position error "
        f"{np.abs(rn.states[-1, :2] - CORRIDOR[-1, :2]).max():.2e}; the final heading error "
        f"{abs(geo.wrap_angle(rn.states[-1, 2] - CORRIDOR[-1, 2])):.2f} rad wanders because theta_d is "
        "ill-conditioned at the goal under noise (section 3.4.2, Figure 3.9).",
        f"- Corridor with wheel gains {gains} from q0: the approach law (4.18) (like the chapter-3 circle law "
        f"alone) ends in a limit cycle straddling the y-axis of p1 with |a| up to {stuck_a:.3f} > eps_1 = 0.001, "
        f"so p1 is never reached (index {int(rw.controller_states[-1, 0])}); started at p1 the cart follows the "
        f"corridor within {mp['max_dist']:.2e} of the nominal path, final error {mp['final_err']:.2e}.",
    ]
    return lines
