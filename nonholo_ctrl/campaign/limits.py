"""Size limits of a campaign, checked before any work: grid cells, tasks, starts, steps per run, trajectory-steps
and the memory a task and the results take (estimates)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from nonholo_ctrl.campaign.errors import SpecError
from nonholo_ctrl.simulate import MAX_STEPS

#: Values held per recorded sample and start while a task runs, beyond its states and inputs (the recorded time,
#: outputs and the metrics' temporaries; tracemalloc measured 23.5 per sample and start for the circle law with
#: 3 states and 24.6 for the trailer law with 4, at 1,001 samples x 200 starts).
TASK_TEMPORARIES = 18
#: Result columns per start beside the start and final states: ids, metrics, domain flags.
RESULT_COLUMNS = 3 + 9 + 4


@dataclass(frozen=True)
class Limits:
    """The largest campaign :func:`check_counts` and :func:`check_memory` let through (the defaults are :data:`LIMITS`).

    Parameters
    ----------
    max_cells : int, default 100_000
        Grid cells (the product of the grid axes' lengths).
    max_tasks : int, default 1_000_000
        Tasks: cells x ceil(starts.n / chunk).
    max_starts : int, default 10_000_000
        Starts (``starts.n``).
    max_steps : int, default MAX_STEPS
        horizon / dt of one run (``simulate``'s own limit, 1,000,000).
    max_trajectory_steps : float, default 1e12
        cells x starts.n x steps.
    max_task_bytes : int, default 2 GiB
        Estimated memory of one task on a worker, bytes.
    max_result_bytes : int, default 8 GiB
        The results table the client assembles, bytes.
    """

    max_cells: int = 100_000               # grid cells (the product of the grid axes' lengths)
    max_tasks: int = 1_000_000             # cells x ceil(starts.n / chunk)
    max_starts: int = 10_000_000           # starts.n
    max_steps: int = MAX_STEPS             # horizon / dt of one run (simulate's own limit)
    max_trajectory_steps: float = 1e12     # cells x starts.n x steps
    max_task_bytes: int = 2 * 2**30        # estimated memory of one task on a worker
    max_result_bytes: int = 8 * 2**30      # the results table the client assembles


LIMITS = Limits()


def _n(value: float) -> str:
    return f"{value:,.0f}" if value < 1e15 else f"{value:.3g}"


def _gib(n_bytes: float) -> str:
    return f"{n_bytes / 2**30:.3g} GiB"


def check_counts(grid: dict[str, Any], n_starts: int, chunk: int, horizon: float, dt: float,
                 limits: Limits = LIMITS) -> None:
    """Refuse a grid, starts, tasks or steps over ``limits``; only arithmetic, so it answers at once for any size.

    Parameters
    ----------
    grid : dict
        The grid {axis: values}.
    n_starts : int
        Starts per cell (``starts.n``).
    chunk : int
        Starts per task.
    horizon : float
        The horizon of one run, s.
    dt : float
        The step, s.
    limits : Limits, default LIMITS
        The limits.

    Raises
    ------
    SpecError
        One line naming the spec key over its limit.
    """
    shape = [len(v) for v in grid.values()]
    cells = math.prod(shape)
    if cells > limits.max_cells:
        axes = " x ".join(f"{a} {len(v)}" for a, v in grid.items())
        raise SpecError(f"grid has {_n(cells)} cells ({axes}), over the limit of {_n(limits.max_cells)} cells")
    if n_starts > limits.max_starts:
        raise SpecError(f"starts.n = {_n(n_starts)} is over the limit of {_n(limits.max_starts)} starts")
    tasks = cells * -(-n_starts // chunk)
    if tasks > limits.max_tasks:
        raise SpecError(f"grid cells x ceil(starts.n / chunk) = {_n(tasks)} tasks ({_n(cells)} cells, starts.n = "
                        f"{_n(n_starts)}, chunk = {chunk}), over the limit of {_n(limits.max_tasks)}: raise chunk")
    steps = horizon / dt
    if steps > limits.max_steps + 1:
        raise SpecError(f"horizon / dt = {steps:.3g} steps per run (horizon = {horizon:g} s, dt = {dt:g} s), over "
                        f"the limit of {_n(limits.max_steps)} steps")
    total = cells * n_starts * steps
    if total > limits.max_trajectory_steps:
        raise SpecError(f"grid cells x starts.n x horizon / dt = {total:.3g} trajectory-steps ({_n(cells)} cells, "
                        f"starts.n = {_n(n_starts)}, {steps:.3g} steps), over the limit of "
                        f"{limits.max_trajectory_steps:.3g}")


def task_bytes(chunk: int, n_samples: int, n_states: int, n_inputs: int) -> int:
    """Estimated peak memory of one task.

    Parameters
    ----------
    chunk : int
        Starts in the task.
    n_samples : int
        Recorded samples per run.
    n_states, n_inputs : int
        The plant's state and input sizes.

    Returns
    -------
    int
        Bytes: ``chunk`` x ``n_samples`` x (2 n_states + n_inputs + :data:`TASK_TEMPORARIES`) float64 values.
    """
    return 8 * chunk * n_samples * (2 * n_states + n_inputs + TASK_TEMPORARIES)


def result_bytes(n_rows: int, n_states: int) -> int:
    """Memory of the results table.

    Parameters
    ----------
    n_rows : int
        Rows, one per (cell, start).
    n_states : int
        The plant's state size.

    Returns
    -------
    int
        Bytes: ``n_rows`` x (2 n_states + :data:`RESULT_COLUMNS`) 8-byte values.
    """
    return 8 * n_rows * (2 * n_states + RESULT_COLUMNS)


def check_memory(cells: int, n_starts: int, chunk: int, n_samples: int, n_states: int, n_inputs: int,
                 limits: Limits = LIMITS) -> None:
    """Refuse a task or a results table whose memory estimate is over ``limits``.

    Parameters
    ----------
    cells : int
        Grid cells.
    n_starts : int
        Starts per cell.
    chunk : int
        Starts per task.
    n_samples : int
        Recorded samples per run.
    n_states, n_inputs : int
        The plant's state and input sizes.
    limits : Limits, default LIMITS
        The limits.

    Raises
    ------
    SpecError
        One line naming the spec keys to change.
    """
    per_task = task_bytes(min(chunk, n_starts), n_samples, n_states, n_inputs)
    if per_task > limits.max_task_bytes:
        raise SpecError(f"a task would hold about {_gib(per_task)} (chunk = {min(chunk, n_starts)} starts x "
                        f"{_n(n_samples)} recorded samples), over the limit of {_gib(limits.max_task_bytes)}: "
                        f"lower chunk or horizon, or raise dt or record_every")
    results = result_bytes(cells * n_starts, n_states)
    if results > limits.max_result_bytes:
        raise SpecError(f"the results would take about {_gib(results)} ({_n(cells)} cells x starts.n = "
                        f"{_n(n_starts)}), over the limit of {_gib(limits.max_result_bytes)}: fewer grid cells or "
                        f"starts")
