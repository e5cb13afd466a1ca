"""Size limits of a campaign, checked before any work: grid cells, tasks, starts, steps per run, trajectory-steps
and the memory a task and the results take (estimates)."""

from __future__ import annotations

import math
from dataclasses import dataclass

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
    """The largest campaign :func:`check_sizes` lets through (the defaults are :data:`LIMITS`)."""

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


def check_counts(grid: dict, n_starts: int, chunk: int, horizon: float, dt: float,
                 limits: Limits = LIMITS) -> None:
    """Refuse (SpecError, one line naming the spec key) a grid, starts, tasks or steps over ``limits``; only
    arithmetic, so it answers at once for any size."""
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
    """Estimated peak bytes of one task: ``chunk`` starts x ``n_samples`` recorded samples x (2 n_states +
    n_inputs + :data:`TASK_TEMPORARIES`) float64 values."""
    return 8 * chunk * n_samples * (2 * n_states + n_inputs + TASK_TEMPORARIES)


def result_bytes(n_rows: int, n_states: int) -> int:
    """Bytes of the results table: one row per (cell, start) of 2 n_states + :data:`RESULT_COLUMNS` 8-byte
    values."""
    return 8 * n_rows * (2 * n_states + RESULT_COLUMNS)


def check_memory(cells: int, n_starts: int, chunk: int, n_samples: int, n_states: int, n_inputs: int,
                 limits: Limits = LIMITS) -> None:
    """Refuse (SpecError naming the spec keys) a task or a results table whose memory estimate is over
    ``limits``."""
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
