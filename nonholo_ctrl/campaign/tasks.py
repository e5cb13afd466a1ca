"""Tasks: one grid cell × one chunk of starts, run as one batched ``simulate`` (a pure function of the task)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from nonholo_ctrl.campaign import catalogue
from nonholo_ctrl.campaign.definition import CampaignSpec, cell_parts
from nonholo_ctrl.campaign.seeds import task_seed
from nonholo_ctrl.metrics import METRIC_NAMES, posture_metrics
from nonholo_ctrl.protocol import Controller, Plant
from nonholo_ctrl.simulate import SimulationResult, simulate

#: The per-start columns a task returns besides the starts ("q0_<state>") and the metrics.
ID_COLUMNS = ("cell", "chunk", "start")
EXTRA_COLUMNS = ("converged", "in_domain", "left_domain", "min_domain_margin")


@dataclass(frozen=True)
class Task:
    """Everything one task needs: one grid cell x one chunk of starts (no reference to the campaign or its directory,
    so it is pure and retryable).

    Parameters
    ----------
    cell : int
        The grid cell's index.
    chunk : int
        The chunk's index within the cell.
    first : int
        Index of the chunk's first start in the campaign's starts.
    q0 : ndarray, shape (m, n_states)
        The chunk's starts.
    law : str
        The law's registry name.
    law_params : dict
        Its parameters (fixed and swept).
    plant : str
        The plant's registry name.
    plant_params : dict
        Its parameters.
    noise : float or tuple of float
        Measurement noise sigma (0 for none), in the measurements' units.
    seed : int
        The noise seed (:func:`~nonholo_ctrl.campaign.seeds.task_seed`).
    horizon : float
        Run duration, s.
    dt : float
        Fixed step, s.
    method : str
        The integration method.
    tolerance : float
        The convergence tolerance (m, rad).
    record_every : int
        Keep every r-th sample.
    backend : {"numpy", "c", "auto"}, default "numpy"
        The ``simulate`` backend (the campaign spec's ``backend``).
    """

    cell: int
    chunk: int
    first: int  # index of the chunk's first start in the campaign's starts
    q0: np.ndarray
    law: str
    law_params: dict[str, Any]
    plant: str
    plant_params: dict[str, Any]
    noise: float | tuple[float, ...]
    seed: int
    horizon: float
    dt: float
    method: str
    tolerance: float
    record_every: int
    backend: str = "numpy"

    @property
    def key(self) -> str:
        """The task's file stem, ``c<cell>-k<chunk>``."""
        return task_key(self.cell, self.chunk)


def task_key(cell: int, chunk: int) -> str:
    """The file stem of a task.

    Parameters
    ----------
    cell, chunk : int
        The task's cell and chunk.

    Returns
    -------
    str
        ``c<cell>-k<chunk>`` (five digits each).
    """
    return f"c{cell:05d}-k{chunk:05d}"


def make_tasks(spec: CampaignSpec, starts: np.ndarray) -> list[Task]:
    """Every task of ``spec``: cells in grid order, chunks of ``spec.chunk`` starts, seeds from
    :func:`~nonholo_ctrl.campaign.seeds.task_seed`.

    Parameters
    ----------
    spec : CampaignSpec
        A validated spec.
    starts : ndarray, shape (n, n_states)
        The campaign's starts.

    Returns
    -------
    list of Task
        The tasks.
    """
    tasks = []
    for c, cell in enumerate(spec.cells()):
        law_p, plant_p, noise, _ = cell_parts(cell)
        for k in range(spec.n_chunks()):
            lo = k * spec.chunk
            tasks.append(Task(
                c, k, lo, starts[lo: lo + spec.chunk], spec.law, {**spec.law_params, **law_p}, spec.plant,
                {**spec.plant_params, **plant_p}, noise, task_seed(spec.seed, c, k), spec.horizon, spec.dt,
                spec.method, spec.tolerance, spec.record_every, spec.backend,
            ))
    return tasks


def build(task: Task) -> tuple[Controller, Plant]:
    """The law and the plant of a task.

    Parameters
    ----------
    task : Task
        The task (its law, plant and their parameters).

    Returns
    -------
    law : Controller
        The law.
    plant : Plant
        The plant.
    """
    law = catalogue.build_law(task.law, task.law_params)
    return law, catalogue.build_plant(task.plant, task.plant_params, task.law, law)


def build_cell(spec: CampaignSpec, index: int) -> tuple[Controller, Plant]:
    """The law and the plant of one grid cell.

    Parameters
    ----------
    spec : CampaignSpec
        A validated spec.
    index : int
        The cell's index in grid order.

    Returns
    -------
    law : Controller
        The cell's law.
    plant : Plant
        The plant it drives, with the cell's parameters.
    """
    law_p, plant_p, _, _ = cell_parts(spec.cells()[index])
    law = catalogue.build_law(spec.law, {**spec.law_params, **law_p})
    return law, catalogue.build_plant(spec.plant, {**spec.plant_params, **plant_p}, spec.law, law)


def _is_zero(noise) -> bool:
    return bool(np.all(np.asarray(noise, dtype=float) == 0.0))


def simulate_task(task: Task, q0: np.ndarray | None = None) -> SimulationResult:
    """The batched ``simulate`` run of a task.

    Parameters
    ----------
    task : Task
        The task.
    q0 : ndarray, optional
        The starts to run; None (the default) for all of the task's.

    Returns
    -------
    SimulationResult
        The run.
    """
    law, plant = build(task)
    q0 = task.q0 if q0 is None else q0
    noise = None if _is_zero(task.noise) else task.noise
    return simulate(plant, law, q0, task.horizon, task.dt, method=task.method, noise=noise, seed=task.seed,
                    record_every=task.record_every, backend=task.backend)


def run_task(task: Task) -> dict[str, np.ndarray]:
    """Run one task.

    Starts outside a law's validity domain are not simulated (their metrics are NaN).

    Parameters
    ----------
    task : Task
        The task to run (pure: the same task gives the same columns).

    Returns
    -------
    dict of str to ndarray
        Its columns, one value per start: ids, starts ``q0_<state>``, final states ``qf_<state>``, the posture
        metrics, ``converged`` (settled within the horizon), and for laws with a validity domain whether the start was
        inside it, whether the run left it and its smallest margin.
    """
    law, plant = build(task)
    n = len(task.q0)
    margin_fn = getattr(law, "domain_margin", None)
    inside = np.ones(n, dtype=bool) if margin_fn is None else margin_fn(task.q0) > 0.0
    cols: dict[str, np.ndarray] = {
        "cell": np.full(n, task.cell, dtype=np.int64),
        "chunk": np.full(n, task.chunk, dtype=np.int64),
        "start": np.arange(task.first, task.first + n, dtype=np.int64),
    }
    for i, name in enumerate(plant.state_names):
        cols[f"q0_{name}"] = task.q0[:, i].astype(float)
    final = np.full((n, plant.n_states), np.nan)
    metrics = {name: np.full(n, np.nan) for name in METRIC_NAMES}
    left = np.zeros(n, dtype=bool)
    min_margin = np.full(n, np.nan)
    if np.any(inside):
        res = simulate_task(task, task.q0 if inside.all() else task.q0[inside])
        for name, values in posture_metrics(res, plant.state_names, task.tolerance,
                                            goal=getattr(law, "goal", None)).items():
            metrics[name][inside] = values
        final[inside] = res.states[-1]
        if margin_fn is not None:
            min_margin[inside] = margin_fn(res.states).min(axis=0)
            left[inside] = min_margin[inside] <= 0.0
    for i, name in enumerate(plant.state_names):
        cols[f"qf_{name}"] = final[:, i]
    cols.update(metrics)
    cols["converged"] = np.isfinite(metrics["settle_time"])
    cols["in_domain"] = inside
    cols["left_domain"] = left
    cols["min_domain_margin"] = min_margin
    return cols
