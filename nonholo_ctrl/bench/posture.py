"""Posture benchmark: the circle law against Pomet's law and the polar-coordinate law on a fixed suite of starts."""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from nonholo_ctrl.laws.baselines import PolarStabilizer, PometStabilizer
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.metrics import CHATTER_WINDOW, TOLERANCE, posture_metrics, sign_change_counts
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.simulate import SimulationResult, simulate

if TYPE_CHECKING:
    from nonholo_ctrl.protocol import Controller

HORIZON = 60.0
DT = 0.001


def suite() -> dict[str, tuple[float, float, float]]:
    """The fixed starts: 8 on the unit circle with theta0 = pi/2, parallel parking, the thesis start, pure rotation and
    a start facing away from the goal.

    Returns
    -------
    dict of str to tuple of float
        Name -> (x, y, theta) in (m, m, rad).
    """
    starts = {}
    for j in range(8):
        phi = 2.0 * np.pi * j / 8
        starts[f"circle {45 * j} deg"] = (float(np.cos(phi)), float(np.sin(phi)), np.pi / 2)
    starts["parallel (0, 1, 0)"] = (0.0, 1.0, 0.0)
    starts["thesis (-0.05, 1, pi/2)"] = (-0.05, 1.0, np.pi / 2)
    starts["rotation (0, 0, pi/2)"] = (0.0, 0.0, np.pi / 2)
    starts["facing away (1, 0, pi)"] = (1.0, 0.0, np.pi)
    return starts


def laws() -> dict[str, Controller]:
    """The compared laws. "circle, speed-matched" raises the circle law's gains until its peak speed from (0, 1, 0) is
    just below the polar law's (9 m/s; gamma 3.9 gives 8.87): the polar defaults are far more aggressive than the
    thesis's gains.

    Returns
    -------
    dict of str to Controller
        Label (with the gains) -> law.
    """
    # the circle law without its terminal mode (its 1e-9 m deadband kept): the benchmark's 1e-3 criterion needs the
    # exponential convergence of (3.26), which the terminal mode stops at an eighth of its tolerance
    thesis, matched = CircleStabilizer(terminal_tolerance=0.0), CircleStabilizer(3.9, 15.0, terminal_tolerance=0.0)
    pomet = PometStabilizer()
    flip, reflect = PolarStabilizer(reverse="flip"), PolarStabilizer(reverse="reflect")
    polar = f"polar ({flip.k_rho:g}, {flip.k_alpha:g}, {flip.k_beta:g})"
    return {
        f"circle (gamma {thesis.gamma:g}, k {thesis.k:g})": thesis,
        f"circle, speed-matched (gamma {matched.gamma:g}, k {matched.k:g})": matched,
        f"Pomet (lambda {pomet.lam:g}, a {pomet.a:g})": pomet,
        f"{polar}, flip": flip,
        f"{polar}, reflect": reflect,
    }


@dataclass
class PostureMetrics:
    """One row of the benchmark table.

    Parameters
    ----------
    law, start : str
        The law's label and the start's name.
    settle_time : float
        First time after which ||(x, y)|| and |wrap(theta)| stay below TOLERANCE, s; nan if never.
    path_length : float
        Distance driven, m.
    cusps : int
        Sign changes of v.
    chatter : int
        Sign changes of v within CHATTER_WINDOW of a neighbour.
    effort : float
        Integral of ||u||^2 = v^2 + omega^2 over the run.
    peak_v : float
        Largest |v|, m/s.
    peak_omega : float
        Largest |omega|, rad/s.
    final_position_error : float
        ||(x, y)|| at the end, m.
    final_heading_error : float
        |wrap(theta)| at the end, rad.
    """

    law: str
    start: str
    settle_time: float  # first time after which ||(x, y)|| and |wrap(theta)| stay below TOLERANCE; nan if never
    path_length: float
    cusps: int
    chatter: int
    effort: float
    peak_v: float
    peak_omega: float
    final_position_error: float
    final_heading_error: float


def sign_changes(time: np.ndarray, v: np.ndarray, window: float = CHATTER_WINDOW) -> tuple[int, int]:
    """Cusps and chattering of one run (:func:`nonholo_ctrl.metrics.sign_change_counts` for a single run).

    Parameters
    ----------
    time : ndarray
        Sample times, s.
    v : ndarray
        Forward speed at those times, m/s.
    window : float, default CHATTER_WINDOW
        Sign changes within this of a neighbour chatter, s.

    Returns
    -------
    tuple of int
        (cusps, chattering): sign changes of v (zeros skipped), and those that chatter.
    """
    cusps, chatter = sign_change_counts(time, v, window)
    return int(cusps), int(chatter)


def metrics(law: str, names: list[str], res: SimulationResult) -> list[PostureMetrics]:
    """Benchmark rows for a batched run.

    Parameters
    ----------
    law : str
        The law's label.
    names : list of str
        The starts' names, in the batch's order.
    res : SimulationResult
        The batched run (batch axis = the starts in ``names``).

    Returns
    -------
    list of PostureMetrics
        One row per start.
    """
    m = posture_metrics(res, Unicycle.state_names, TOLERANCE, CHATTER_WINDOW)
    rows = []
    for j, name in enumerate(names):
        rows.append(PostureMetrics(
            law, name, float(m["settle_time"][j]), float(m["path_length"][j]), int(m["cusps"][j]),
            int(m["chatter"][j]), float(m["effort"][j]), float(m["peak_v"][j]), float(m["peak_omega"][j]),
            float(m["final_position_error"][j]), float(m["final_heading_error"][j]),
        ))
    return rows


def evaluate(horizon: float = HORIZON, dt: float = DT, starts: dict[str, tuple[float, float, float]] | None = None,
             progress: Callable[[str], None] = lambda msg: None) -> list[PostureMetrics]:
    """Run every law on every start (one batched simulation per law, exact hold steps).

    Parameters
    ----------
    horizon : float, default HORIZON
        Length of each run, s (60).
    dt : float, default DT
        Step, s (0.001).
    starts : dict, optional
        Name -> (x, y, theta); None (the default) for :func:`suite`.
    progress : callable, optional
        ``progress(message)`` for each law.

    Returns
    -------
    list of PostureMetrics
        The rows.
    """
    starts = suite() if starts is None else starts
    names = list(starts)
    q0 = np.array([starts[n] for n in names])
    rows: list[PostureMetrics] = []
    for law_name, law in laws().items():
        progress(f"[posture] {law_name}")
        res = simulate(Unicycle(), law, q0, horizon, dt, method="exact")
        rows += metrics(law_name, names, res)
    return rows


def markdown(rows: list[PostureMetrics], horizon: float) -> str:
    """The rows as a markdown table.

    Parameters
    ----------
    rows : list of PostureMetrics
        The rows.
    horizon : float
        The runs' length, s (stated under the table).

    Returns
    -------
    str
        The table.
    """
    head = ("| law | start | time to 1e-3 [s] | path length | cusps | chatter | effort | peak abs(v) | "
            "peak abs(omega) | final pos. err. | final heading err. |")
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        settle = "not reached" if np.isnan(r.settle_time) else f"{r.settle_time:.3f}"
        lines.append(
            f"| {r.law} | {r.start} | {settle} | {r.path_length:.3f} | {r.cusps} | {r.chatter} | {r.effort:.2f} | "
            f"{r.peak_v:.2f} | {r.peak_omega:.2f} | {r.final_position_error:.1e} | {r.final_heading_error:.1e} |"
        )
    lines.append("")
    lines.append(f"Horizon {horizon:g} s, exact zero-order-hold steps, dt = {DT:g} s. 'time to 1e-3': first time "
                 f"after which the position error and the wrapped heading error both stay below {TOLERANCE:g}.")
    return "\n".join(lines)


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Run the posture benchmark, write ``posture.md`` and ``posture.csv`` into ``outdir`` and return the table.

    Parameters
    ----------
    outdir : Path
        The folder to write into.
    quick : bool, default False
        Runs of 20 s instead of 60 s.
    progress : callable, optional
        ``progress(message)`` for each law.

    Returns
    -------
    str
        The markdown table.
    """
    horizon = 20.0 if quick else HORIZON
    rows = evaluate(horizon, progress=progress)
    table = markdown(rows, horizon)
    (Path(outdir) / "posture.md").write_text(table + "\n")
    with open(Path(outdir) / "posture.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(asdict(rows[0])))
        writer.writeheader()
        for r in rows:
            writer.writerow(asdict(r))
    return table
