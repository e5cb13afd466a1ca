"""Chapter 6 (and 5): Figures 6.2-6.10 of section 6.7, higher chained dimensions, and trailer parking manoeuvres."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import plots
from nonholo_ctrl.laws.chained import ChainedStabilizer
from nonholo_ctrl.laws.teel_murray_walsh import TeelMurrayWalsh
from nonholo_ctrl.laws.trailer import TrailerStabilizer
from nonholo_ctrl.models.chained import ChainedSystem
from nonholo_ctrl.registry import plant_for
from nonholo_ctrl.simulate import SimulationResult, simulate

THESIS_X0 = (0.0, -0.1, 0.1, 1.0)  # section 6.7
THESIS_DT = 0.05


def envelope_rate(time: np.ndarray, values: np.ndarray, period: float = 2.0 * math.pi, t_start: float = 0.0) -> float:
    """Exponential rate of the per-period maxima of ``values`` (least squares on their log) from ``t_start`` on.

    Parameters
    ----------
    time : ndarray, shape (M,)
        Sample times, s.
    values : ndarray, shape (M,)
        The signal.
    period : float, default 2 pi
        The period whose maxima are taken, s.
    t_start : float, default 0.0
        Periods before this are skipped, s.

    Returns
    -------
    float
        The rate r, 1/s: the maxima decay as exp(-r t) (positive when they decay).

    Raises
    ------
    ValueError
        With fewer than two whole periods of data.
    """
    time = np.asarray(time)
    values = np.asarray(values)
    edges = np.arange(t_start, time[-1] + 1e-9, period)
    mids, peaks = [], []
    for a, b in itertools.pairwise(edges):
        sel = (time >= a) & (time < b)
        if sel.any() and values[sel].max() > 0.0:
            mids.append(0.5 * (a + b))
            peaks.append(values[sel].max())
    if len(mids) < 2:
        raise ValueError("envelope_rate needs at least two whole periods of data")
    return float(-np.polyfit(mids, np.log(peaks), 1)[0])


def switching_rates(time: np.ndarray, states: np.ndarray, period: float = 2.0 * math.pi,
                    t_start: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Exponential rates of ||z(t_i)||_1 and |x1(t_i)| at the switching instants t_i = i * period > t_start.

    The law latches k at the first sample at or after each t_i; that sample is used. Least squares on the
    logarithms.

    Parameters
    ----------
    time : ndarray, shape (M,)
        Sample times, s.
    states : ndarray, shape (M, ..., n)
        Chained states recorded at every step.
    period : float, default 2 pi
        The switching period, s.
    t_start : float, default 0.0
        Instants up to this are skipped, s.

    Returns
    -------
    rate_z, rate_x1 : ndarray, shape (...,)
        The rates r, 1/s: decay as exp(-r t) (positive when decaying).

    Raises
    ------
    ValueError
        With fewer than two switching instants after ``t_start``.
    """
    time = np.asarray(time)
    states = np.asarray(states)
    first = math.ceil(t_start / period - 1e-9)
    t_i = np.arange(first, math.floor(time[-1] / period + 1e-9) + 1) * period
    idx = np.searchsorted(time, t_i - 1e-9 * max(1.0, time[-1]))
    idx = idx[idx < len(time)]
    if idx.size < 2:
        raise ValueError("switching_rates needs at least two switching instants after t_start")
    z = np.abs(states[idx, ..., 1:]).sum(axis=-1)
    x1 = np.abs(states[idx, ..., 0])
    t = time[idx]

    def rate(v: np.ndarray) -> np.ndarray:
        logs = np.log(np.maximum(v, 1e-300)).reshape(len(t), -1)
        return -np.polyfit(t, logs, 1)[0].reshape(v.shape[1:])

    return rate(z), rate(x1)


def thesis_run(t_final: float = 60.0) -> SimulationResult:
    """The n = 4 run of section 6.7: K = 2, kappa = 3, lambda = 1, period 2 pi, Euler, dt = 0.05.

    Parameters
    ----------
    t_final : float, default 60.0
        Horizon, s.

    Returns
    -------
    SimulationResult
        The run.
    """
    return simulate(ChainedSystem(4), ChainedStabilizer(4), THESIS_X0, t_final, THESIS_DT, method="euler")


def tmw_run(t_final: float = 100.0) -> SimulationResult:
    """The Teel-Murray-Walsh run of section 6.7 (c1 = c2 = 2, eps = 0.5) from the same start.

    Parameters
    ----------
    t_final : float, default 100.0
        Horizon, s.

    Returns
    -------
    SimulationResult
        The run.
    """
    return simulate(ChainedSystem(4), TeelMurrayWalsh(), THESIS_X0, t_final, THESIS_DT, method="euler")


def parking_run(lengths: Sequence[float], offset: float, t_final: float,
                dt: float = 0.05) -> tuple[SimulationResult, TrailerStabilizer]:
    """A car with trailers starting ``offset`` m beside the goal (0, 0, 0), every unit aligned.

    Parameters
    ----------
    lengths : sequence of float
        The trailers' lengths d_1..d_n, m.
    offset : float
        The start's y, m.
    t_final : float
        Horizon, s.
    dt : float, default 0.05
        Step, s (exact hold steps).

    Returns
    -------
    result : SimulationResult
        The run (``info["domain"]``: its domain report).
    stab : TrailerStabilizer
        The law.
    """
    stab = TrailerStabilizer(lengths)
    q0 = np.zeros(len(stab.lengths) + 3)
    q0[1] = offset
    return simulate(plant_for(stab), stab, q0, t_final, dt, method="exact"), stab  # info["domain"]: the report


def draw_car_trailers(ax: Any, plant: Any, q: npt.ArrayLike, alpha: float = 1.0, color: str = "C0") -> None:
    """Draw the car (unit 0) and its trailers at one configuration as rigid rectangles joined by tow bars.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    plant : CarTrailers
        The plant (its axle positions).
    q : array_like
        (x, y, theta_0..theta_n) in (m, m, rad, ...).
    alpha : float, default 1.0
        Opacity.
    color : str, default "C0"
        The units' colour.
    """
    axles = plant.axle_positions(q)
    headings = np.asarray(q)[2:]
    for i, ((x, y), th) in enumerate(zip(axles, headings, strict=True)):
        length, width = (0.7, 0.45) if i == 0 else (0.55, 0.4)
        ahead = 0.35 if i == 0 else 0.0  # the car's body lies ahead of its axle
        c, s = math.cos(th), math.sin(th)
        corners = np.array([[-length / 2, -width / 2], [length / 2, -width / 2], [length / 2, width / 2],
                            [-length / 2, width / 2], [-length / 2, -width / 2]]) + [ahead, 0.0]
        pts = corners @ np.array([[c, s], [-s, c]]) + [x, y]
        ax.plot(pts[:, 0], pts[:, 1], color=color if i else "C3", alpha=alpha, lw=1.2)
        if i:
            ax.plot([x, axles[i - 1][0]], [y, axles[i - 1][1]], color="k", alpha=alpha, lw=0.8)


def parking_figure(outdir: Path, name: str, result: SimulationResult, stab: TrailerStabilizer, title: str) -> Path:
    """Draw snapshots of the car and trailers over the rear-trailer path, and the state histories.

    Parameters
    ----------
    outdir : Path
        The folder to write into.
    name : str
        The file name.
    result : SimulationResult
        The parking run.
    stab : TrailerStabilizer
        Its law.
    title : str
        The figure's title.

    Returns
    -------
    Path
        The written figure.
    """
    plant = plant_for(stab)
    fig, axes = plots.new_figure(2, 1, width=7.5, height=8.0)
    ax = axes[0]
    frames = np.linspace(0, len(result.time) - 1, 9).astype(int)
    for j, idx in enumerate(frames):
        draw_car_trailers(ax, plant, result.states[idx], alpha=0.25 + 0.75 * j / (len(frames) - 1))
    plots.plot_path(ax, result.states, label="rear trailer")
    car = plant.axle_positions(result.states)[:, 0]
    ax.plot(car[:, 0], car[:, 1], "C3--", lw=0.8, label="car")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title)
    names = plant.state_names
    for i in range(plant.n_states):
        plots.plot_time(axes[1], result.time, result.states[:, i], "x, y [m]; theta_i [rad]", label=names[i])
    axes[1].legend(loc="best", fontsize=8, ncol=3)
    axes[1].set_title("states")
    return plots.save(fig, outdir, name)


#: Axis units of the chained system (6.10) of section 6.7: its coordinates are dimensionless, time in seconds.
CHAINED_UNIT, CHAINED_INPUT_UNIT = "[-]", "[1/s]"


def _path_and_inputs(r, outdir: Path, names: tuple[str, str, str], figures: tuple[str, str, str], law: str) -> None:
    """The (x1, x4) "parking" path and the two inputs of a chained run (Figures 6.4-6.6, 6.8-6.10)."""
    path_name, u1_name, u2_name = names
    fig, ax = plots.new_figure()
    ax.plot(r.states[:, 0], r.states[:, 3])
    plots.mark_start(ax, r.states[0, 0], r.states[0, 3])
    ax.set_xlabel(f"x1 {CHAINED_UNIT}")
    ax.set_ylabel(f"x4 {CHAINED_UNIT}")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    ax.set_title(f"Fig. {figures[0]}: {law}, path (x1, x4)")
    plots.save(fig, outdir, path_name)
    for name, c, number in ((u1_name, 0, figures[1]), (u2_name, 1, figures[2])):
        fig, ax = plots.new_figure()
        plots.plot_time(ax, r.time, r.inputs[:, c], f"u{c + 1} {CHAINED_INPUT_UNIT}")
        ax.set_title(f"Fig. {number}: {law}, input u{c + 1}")
        plots.save(fig, outdir, name)


def run(outdir: Path, quick: bool, progress: Callable[[str], None]) -> list[str]:
    """Write Figures 6.2-6.10 and the trailer parking figures into ``outdir``; return summary lines.

    Parameters
    ----------
    outdir : Path
        The folder for the figures.
    quick : bool
        2 starts instead of 8, 60 s instead of 120 s, parking runs over a quarter of their horizon.
    progress : callable
        ``progress(message)`` for each figure group.

    Returns
    -------
    list of str
        Markdown lines with the measured numbers.
    """
    outdir = Path(outdir)
    lines = ["## Chapter 6: K-exponential stabilisation of chained systems, car with trailers (chapter 5)", ""]

    progress("thesis run n = 4 (Figures 6.2-6.6)")
    r = thesis_run(60.0)
    sw_z, sw_x1 = switching_rates(r.time, r.states, t_start=20.0)
    specs = [("fig6_02_z.png", [1, 2, 3], "x2, x3, x4", "6.2"), ("fig6_03_x1.png", [0], "x1", "6.3")]
    for name, cols, label, number in specs:
        fig, ax = plots.new_figure()
        for c in cols:
            plots.plot_time(ax, r.time, r.states[:, c], f"{label} {CHAINED_UNIT}", label=f"x{c + 1}")
        ax.legend()
        ax.set_title(f"Fig. {number}: exponential law (n = 4), {label}")
        plots.save(fig, outdir, name)
    _path_and_inputs(r, outdir, ("fig6_04_path.png", "fig6_05_u1.png", "fig6_06_u2.png"), ("6.4", "6.5", "6.6"),
                     "exponential law")

    progress("Teel-Murray-Walsh baseline (Figures 6.7-6.10)")
    rt = tmw_run(100.0)
    i60 = round(60.0 / THESIS_DT)
    fig, ax = plots.new_figure()
    plots.plot_time(ax, rt.time, rt.states[:, 3], f"x4 {CHAINED_UNIT}")
    ax.set_title("Fig. 6.7: Teel-Murray-Walsh, x4")
    plots.save(fig, outdir, "fig6_07_tmw_x4.png")
    _path_and_inputs(rt, outdir, ("fig6_08_tmw_path.png", "fig6_09_tmw_u1.png", "fig6_10_tmw_u2.png"),
                     ("6.8", "6.9", "6.10"), "Teel-Murray-Walsh")
    norm_exp = float(np.linalg.norm(r.states[-1]))
    norm_tmw = float(np.linalg.norm(rt.states[i60]))
    lines += [
        f"- n = 4, x(0) = {THESIS_X0}, Euler dt = {THESIS_DT}: ||x(60)|| = {norm_exp:.3g}; rates at the switching "
        f"instants t > 20: ||z(t_i)||_1 {float(sw_z):.3f} /s, |x1(t_i)| {float(sw_x1):.3f} /s (ratio "
        f"{float(sw_z / sw_x1):.1f}; Theorem 6.2: 2(n-2) = 4).",
        f"- Teel-Murray-Walsh from the same start: ||x(60)|| = {norm_tmw:.3g} ({norm_tmw / norm_exp:.0f} x larger), "
        f"||x(100)|| = {float(np.linalg.norm(rt.states[-1])):.3g}.",
        f"- peak |u1|, |u2|: exponential law {np.abs(r.inputs).max(0).round(3).tolist()}, "
        f"TMW {np.abs(rt.inputs).max(0).round(3).tolist()}.",
    ]

    progress("chained dimensions 5 and 6")
    rng = np.random.default_rng(0)
    n_starts = 2 if quick else 8
    t_high = 60.0 if quick else 120.0
    for n in (5, 6):
        q0 = rng.uniform(-0.5, 0.5, (n_starts, n))
        rh = simulate(ChainedSystem(n), ChainedStabilizer(n), q0, t_high, 0.01, method="euler")
        zh = np.linalg.norm(rh.states[..., 1:], axis=-1)
        x1h = np.abs(rh.states[..., 0])
        rz, rx = switching_rates(rh.time, rh.states, t_start=t_high / 3)
        above = zh >= 1e-6
        t_small = [float(rh.time[np.nonzero(above[:, b])[0][-1] + 1]) for b in range(n_starts)
                   if not above[-1, b] and above[:, b].any()]
        small = (f"||z|| < 1e-6 from t = {min(t_small):.1f}-{max(t_small):.1f} s" if len(t_small) == n_starts
                 else f"||z|| < 1e-6 at the end for {len(t_small)} of {n_starts} starts")
        lines.append(
            f"- n = {n}, {n_starts} starts in [-0.5, 0.5]^{n}, Euler dt = 0.01, t = {t_high:g}: max ||z|| = "
            f"{zh[-1].max():.2g}, max |x1| = {x1h[-1].max():.2g}, {small}; rates at the switching instants "
            f"t > {t_high / 3:g}: ||z(t_i)||_1 {np.mean(rz):.3f} /s, |x1(t_i)| {np.mean(rx):.3f} /s (ratio "
            f"{np.mean(rz) / np.mean(rx):.1f}, per start {np.min(rz / rx):.1f}-{np.max(rz / rx):.1f}; "
            f"Theorem 6.2: 2(n-2) = {2 * (n - 2)})."
        )

    progress("parking a car with 1 and 2 trailers")
    for lengths, offset, t_final, name in (((1.0,), 1.0, 60.0, "fig6_11_parking_1_trailer.png"),
                                           ((1.0, 1.0), 0.5, 120.0, "fig6_12_parking_2_trailers.png")):
        t_run = t_final / 4 if quick else t_final
        rp, stab = parking_run(lengths, offset, t_run)
        qf = rp.final()
        rep = rp.info["domain"]
        parking_figure(outdir, name, rp, stab, f"car with {len(lengths)} trailer(s), start {offset} m beside the goal")
        lines.append(
            f"- parking, {len(lengths)} trailer(s) {list(lengths)}, start {offset} m beside the goal, t = {t_run:g} s: "
            f"position error {float(np.hypot(qf[0], qf[1])):.3g} m, "
            f"max angle error {float(np.abs(qf[2:]).max()):.2g} rad, smallest domain margin {rep.min_margin:.3f} "
            f"({'left the domain' if rep.left_domain else 'stayed inside'})."
        )
    return lines
