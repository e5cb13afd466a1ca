"""The circle law's terminal mode under measurement noise: final position and heading errors over many starts.

Random starts uniform in [-1, 1]^2 x [-pi, pi), 60 s, exact hold steps with dt = 0.005, Gaussian noise of standard
deviation sigma on every measured component (x, y, theta), seeded. Compared: the default law (terminal mode with
tolerance 0.05 m) and the law as printed (section 3.4.2: theta_d = 2 atan(y/x) is ill-conditioned at the goal, so
noise there turns the heading). A start counts as converged when the law ends in its terminal mode with the true
position within the tolerance and the heading within 0.05 rad. ``toggles`` counts the mode changes per run after
the first entry (hysteresis keeps noise from toggling the mode when the tolerance exceeds about 5 sigma).
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from nonholo_ctrl.geometry import wrap_angle
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.simulate import simulate

HORIZON = 60.0
DT = 0.005
HEADING_GOAL = 0.05
SIGMAS = (0.002, 0.01, 0.05)


@dataclass
class NoiseRow:
    """One row of the terminal-mode benchmark: a law, a noise level and the quantiles of its final errors.

    Parameters
    ----------
    law : str
        The law's label.
    sigma : float
        Standard deviation of the position (m) and heading (rad) noise.
    starts : int
        Random starts run.
    position_p50, position_p99, position_max : float
        Quantiles of the final position error, m.
    heading_p50, heading_p99, heading_max : float
        Quantiles of the final heading error, rad.
    converged : float
        Fraction of starts that ended within the tolerances.
    max_toggles : int
        The most times a run left and re-entered the terminal mode.
    """

    law: str
    sigma: float
    starts: int
    position_p50: float
    position_p99: float
    position_max: float
    heading_p50: float
    heading_p99: float
    heading_max: float
    converged: float
    max_toggles: int


def noise_study(law: CircleStabilizer, sigma: float, n_starts: int = 10_000, seed: int = 0,
                horizon: float = HORIZON, label: str | None = None) -> NoiseRow:
    """Final errors of a law under measurement noise from random starts (one batched run).

    Parameters
    ----------
    law : CircleStabilizer
        The law.
    sigma : float
        Noise standard deviation, m and rad.
    n_starts : int, default 10_000
        Random starts.
    seed : int, default 0
        Seed of the starts and the noise.
    horizon : float, default HORIZON
        Length of the run, s (60).
    label : str, optional
        The row's label; None (the default): from the law's terminal tolerance.

    Returns
    -------
    NoiseRow
        The row.
    """
    rng = np.random.default_rng(seed)
    q0 = rng.uniform([-1.0, -1.0, -np.pi], [1.0, 1.0, np.pi], (n_starts, 3))
    res = simulate(Unicycle(), law, q0, horizon, DT, noise=sigma, seed=seed + 1, record_every=20)
    q = res.final()
    pos = np.hypot(q[:, 0] - law.goal[0], q[:, 1] - law.goal[1])
    head = np.abs(wrap_angle(q[:, 2] - law.goal[2]))
    if law.n_states:
        flag = res.controller_states[..., 0]
        entered = np.argmax(flag > 0.5, axis=0)
        changes = np.abs(np.diff(flag, axis=0)) > 0.5
        after = np.arange(changes.shape[0])[:, None] >= entered[None, :]
        toggles = int(np.max(np.sum(changes & after, axis=0)))
        ok = (flag[-1] > 0.5) & (pos <= law.terminal_tolerance) & (head <= HEADING_GOAL)
    else:
        toggles = 0
        ok = head <= HEADING_GOAL
    name = label or ("as printed" if not law.n_states else f"terminal {law.terminal_tolerance:g} m")
    # each quantile list unpacks to two values (mypy cannot count them)
    return NoiseRow(name, sigma, n_starts, *np.quantile(pos, [0.5, 0.99]).tolist(), float(pos.max()),  # type: ignore[call-arg]
                    *np.quantile(head, [0.5, 0.99]).tolist(), float(head.max()), float(np.mean(ok)), toggles)


def markdown(rows: list[NoiseRow]) -> str:
    """The noise-study rows as a markdown table.

    Parameters
    ----------
    rows : list of NoiseRow
        The rows.

    Returns
    -------
    str
        The table.
    """
    lines = ["| law | sigma | starts | position p50 / p99 / max [m] | heading p50 / p99 / max [rad] | converged | "
             "max toggles |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.law} | {r.sigma:g} | {r.starts} | {r.position_p50:.2e} / {r.position_p99:.2e} / "
                     f"{r.position_max:.2e} | {r.heading_p50:.2e} / {r.heading_p99:.2e} / {r.heading_max:.2e} | "
                     f"{100 * r.converged:.2f} % | {r.max_toggles} |")
    lines.append("")
    lines.append(f"{HORIZON:g} s, exact hold steps, dt = {DT:g} s, noise on x, y and theta; converged: terminal mode "
                 f"at the end, position within the tolerance, heading within {HEADING_GOAL:g} rad (printed law: "
                 "heading only).")
    return "\n".join(lines)


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Every noise level of SIGMAS with the default law, the printed law at sigma = 0.01, and the tolerance raised to
    5 sigma at sigma = 0.05; writes ``terminal.md`` and ``terminal.csv`` into ``outdir``.

    Parameters
    ----------
    outdir : Path
        The folder to write into.
    quick : bool, default False
        1,000 starts per study instead of 10,000.
    progress : callable, optional
        ``progress(message)`` for each study.

    Returns
    -------
    str
        The markdown table.
    """
    n = 1000 if quick else 10_000
    rows = []
    for sigma in SIGMAS:
        progress(f"[terminal] default law, sigma = {sigma:g}")
        rows.append(noise_study(CircleStabilizer(), sigma, n))
    progress("[terminal] printed law, sigma = 0.01")
    rows.append(noise_study(CircleStabilizer.as_printed(), 0.01, n))
    progress("[terminal] tolerance 5 sigma, sigma = 0.05")
    rows.append(noise_study(CircleStabilizer(terminal_tolerance=0.25), 0.05, n))
    table = markdown(rows)
    (Path(outdir) / "terminal.md").write_text(table + "\n")
    with open(Path(outdir) / "terminal.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(asdict(rows[0])))
        writer.writeheader()
        for r in rows:
            writer.writerow(asdict(r))
    return table
