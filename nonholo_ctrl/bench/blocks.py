"""Cost per step of python-control's ``input_output_response`` against :func:`nonholo_ctrl.simulate`.

Both run the same loop (circle law without terminal mode + exact cart step, dt = 0.005, from the thesis start); the
figures are ratios measured in the same run, best of ``repeats``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import control as ct
import numpy as np

from nonholo_ctrl import blocks
from nonholo_ctrl.bench.timing import best_time
from nonholo_ctrl.laws.circle import CircleStabilizer
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.simulate import simulate

DT = 0.005
START = (-0.05, 1.0, np.pi / 2)


def measure(t_final: float = 5.0, batch: int = 1000, repeats: int = 3) -> dict[str, float]:
    """Seconds per closed-loop step of the circle law on the unicycle three ways: a python-control interconnection (a
    single run), ``simulate`` (a single run) and ``simulate`` on a batch (the whole batch per step).

    Parameters
    ----------
    t_final : float, default 5.0
        Length of each run, s.
    batch : int, default 1000
        Starts of the batched run.
    repeats : int, default 3
        Timings per way (the best is kept).

    Returns
    -------
    dict of str to float
        Way -> seconds per step.
    """
    steps = round(t_final / DT)
    loop = ct.interconnect([blocks.circle_stabilizer(DT, terminal_tolerance=0.0), blocks.unicycle(DT)], inputs=[],
                           outputs=["x", "y", "theta"])
    timepts = np.arange(0.0, t_final + DT / 2, DT)
    q0 = np.random.default_rng(0).uniform([-1, -1, -np.pi], [1, 1, np.pi], size=(batch, 3))
    law, cart = CircleStabilizer(terminal_tolerance=0.0), Unicycle()
    return {
        "control.input_output_response, 1 run": best_time(
            lambda: ct.input_output_response(loop, timepts, 0.0, initial_state=START), repeats) / steps,
        "nonholo_ctrl.simulate, 1 run": best_time(lambda: simulate(cart, law, START, t_final, DT), repeats) / steps,
        f"nonholo_ctrl.simulate, batch of {batch}":
            best_time(lambda: simulate(cart, law, q0, t_final, DT), repeats) / steps,
    }


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Time python-control against ``simulate``, write ``blocks.md`` into ``outdir`` and return the table.

    Parameters
    ----------
    outdir : Path
        The folder to write into.
    quick : bool, default False
        A batch of 100 starts instead of 1000.
    progress : callable, optional
        ``progress(message)`` for each stage.

    Returns
    -------
    str
        The markdown table.
    """
    progress("[blocks] timing python-control against simulate")
    batch = 100 if quick else 1000
    cost = measure(t_final=1.0 if quick else 5.0, batch=batch, repeats=1 if quick else 3)
    ct_single, sim_single, sim_batch = cost.values()
    lines = ["| loop | µs per step | per step and run, relative to python-control |", "|---|---|---|"]
    lines.append(f"| control.input_output_response, 1 run | {ct_single * 1e6:.1f} | 1 |")
    lines.append(f"| nonholo_ctrl.simulate, 1 run | {sim_single * 1e6:.1f} | {sim_single / ct_single:.3g} "
                 f"({ct_single / sim_single:.1f}x faster) |")
    lines.append(f"| nonholo_ctrl.simulate, batch of {batch} | {sim_batch * 1e6:.1f} (whole batch) | "
                 f"{sim_batch / batch / ct_single:.3g} ({ct_single * batch / sim_batch:.0f}x faster per run) |")
    lines.append("")
    lines.append("python-control has no batch axis: a batch there is that many runs, so its cost per run and step "
                 "is the single-run figure.")
    table = "\n".join(lines)
    (Path(outdir) / "blocks.md").write_text(table + "\n")
    return table
