"""Campaign benchmark: trajectory-steps per second serially and on 1 and 2 Dask workers, the overhead per task
against the chunk size, and the example campaign (``examples/robustness_campaign.toml``) on the numpy and the C
backend (ratios measured in one run)."""

from __future__ import annotations

import contextlib
import csv
import logging
import os
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from nonholo_ctrl.campaign import SERIAL, CampaignSpec, dask_client, from_dict, make_tasks, run_campaign, run_task
from nonholo_ctrl.campaign.runner import campaign_starts

_SPEC: dict[str, Any] = {
    "name": "bench", "law": "circle", "horizon": 10.0, "dt": 0.01, "method": "euler", "seed": 3, "chunk": 100,
    "grid": {"noise": [0.0, 0.01], "law": {"k": [2.3, 4.6]}},
    "starts": {"kind": "box", "n": 400, "low": [-1, -1, -3.14], "high": [1, 1, 3.14]},
}


#: the example campaign of the README (the robustness study of sections 3.4.1-3.4.3)
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "robustness_campaign.toml"


def _spec(n_starts: int, chunk: int, horizon: float) -> CampaignSpec:
    return from_dict({**_SPEC, "name": f"bench-{chunk}", "horizon": horizon, "chunk": chunk,
                      "starts": {**_SPEC["starts"], "n": n_starts}})


def _steps(spec) -> int:
    return len(spec.cells()) * spec.starts.n * round(spec.horizon / spec.dt)


def _timed_run(spec, repeat: int = 1, **kwargs) -> float:
    """Best wall time of ``repeat`` fresh runs of ``spec`` (each into a new directory)."""
    best = float("inf")
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_campaign(spec, Path(tmp), **kwargs)
            best = min(best, time.perf_counter() - t0)
    return best


@contextlib.contextmanager
def _quiet_dask() -> Iterator[None]:
    """Raise the level of Dask's loggers while the benchmark runs (its INFO lines would bury the table)."""
    import distributed  # noqa: F401  (its import sets its loggers' levels; override after it)

    log = logging.getLogger("distributed")
    level = log.level
    log.setLevel(logging.WARNING)
    try:
        yield
    finally:
        log.setLevel(level)


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Time a campaign of the circle law serially and on local Dask clusters of 1 and 2 workers, the overhead per
    task, and one task's compute time against the chunk size; write ``campaign.md`` and ``campaign.csv``.

    Parameters
    ----------
    outdir : Path
        The folder to write into.
    quick : bool, default False
        40 starts over 1 s, one repeat, instead of 400 starts over 10 s, three repeats.
    progress : callable, optional
        ``progress(message)`` for each campaign timed.

    Returns
    -------
    str
        The markdown table.
    """
    with _quiet_dask():
        return _run(Path(outdir), quick, progress)


def _task_compute_time(chunk: int, horizon: float, repeat: int) -> float:
    """Median seconds of one task of ``chunk`` starts computed directly (no scheduler, no files)."""
    spec = _spec(chunk, chunk, horizon)
    task = make_tasks(spec, campaign_starts(spec))[0]
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run_task(task)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _example(backend: str, **change: Any) -> CampaignSpec:
    """The example campaign with method "exact" (the one the native kernels run) on ``backend``, ``change`` applied
    (``starts_n``: the number of starts)."""
    data = tomllib.loads(EXAMPLE.read_text())
    data.update(name=f"bench-example-{backend}", method="exact", backend=backend)
    if "starts_n" in change:
        data["starts"] = {**data["starts"], "n": change.pop("starts_n")}
    data.update(change)
    return from_dict(data, base=EXAMPLE.parent)


def _backends(quick: bool, progress: Callable[[str], None]) -> list[str]:
    """The example campaign with method "exact" serially on the numpy and the C backend (the same spec otherwise,
    one run each after a warm-up that builds the kernels): table lines."""
    progress("[campaign] the example campaign on backend numpy and c (method exact, serial)")
    small = {"horizon": 0.1, "starts_n": 10} if quick else {}
    for b in ("numpy", "c"):  # imports, caches and every cell's kernel (built once for the machine)
        _timed_run(_example(b, horizon=0.01, starts_n=2, chunk=2), scheduler=SERIAL)
    specs = {b: _example(b, **small) for b in ("numpy", "c")}
    walls = {b: _timed_run(spec, 1, scheduler=SERIAL) for b, spec in specs.items()}
    spec = specs["numpy"]
    lines = [f"The example campaign ({EXAMPLE.name}: {len(spec.cells())} cells x {spec.starts.n} starts, "
             f"{round(spec.horizon / spec.dt)} steps each, {_steps(spec):,} trajectory-steps) with method \"exact\" "
             "(the native kernels run the plants' own step), serially, on each simulate backend, one run each:", "",
             "| backend | wall [s] | trajectory-steps/s | vs numpy |", "|---|---|---|---|"]
    for b, wall in walls.items():
        lines.append(f"| {b} | {wall:.2f} | {_steps(specs[b]) / wall:,.0f} | {walls['numpy'] / wall:.2f}x |")
    return lines


def _run(outdir: Path, quick: bool, progress: Callable[[str], None]) -> str:
    n_starts, horizon = (40, 1.0) if quick else (400, 10.0)
    repeat = 1 if quick else 3
    chunks = (10, 40) if quick else (10, 25, 50, 100, 200, 400)
    main = _spec(n_starts, 20 if quick else 100, horizon)
    warm = _spec(4, 2, 0.1)
    # tasks of one step: their wall time per task is the cost of a task beyond its simulation
    empty = from_dict({**_SPEC, "name": "bench-empty", "horizon": 0.01, "chunk": 10,
                       "starts": {**_SPEC["starts"], "n": 40 if quick else 400}})
    rows = []
    progress("[campaign] serial")
    _timed_run(warm, scheduler=SERIAL)  # imports and caches, as a worker's first task pays them
    serial = _timed_run(main, repeat, scheduler=SERIAL)
    rows.append(("serial (no Dask)", len(main.cells()) * main.n_chunks(), serial, _steps(main) / serial))
    n_empty = len(empty.cells()) * empty.n_chunks()
    per_task = {"serial": _timed_run(empty, repeat, scheduler=SERIAL) / n_empty}
    for workers in (1, 2):
        progress(f"[campaign] LocalCluster, {workers} worker(s)")
        t0 = time.perf_counter()
        with dask_client(n_workers=workers) as client:
            client.wait_for_workers(workers)
            startup = time.perf_counter() - t0
            _timed_run(warm, client=client)
            wall = _timed_run(main, repeat, client=client)
            rows.append((f"{workers} worker(s) (+{startup:.1f} s cluster start-up)",
                         len(main.cells()) * main.n_chunks(), wall, _steps(main) / wall))
            if workers == 1:
                per_task["dask"] = _timed_run(empty, repeat, client=client) / n_empty
    progress("[campaign] compute time per task against the chunk size")
    compute = {c: _task_compute_time(c, horizon, repeat) for c in chunks}
    base = rows[0][3]
    n_steps = round(horizon / main.dt)
    lines = [f"Circle law, {len(main.cells())} cells x {main.starts.n} starts, {n_steps} Euler steps each "
             f"({_steps(main):,} trajectory-steps), {main.chunk} starts per task; load average "
             f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the end.", "",
             "| run | tasks | wall [s] | trajectory-steps/s | vs serial |", "|---|---|---|---|---|"]
    for name, n_tasks, wall_s, rate in rows:
        lines.append(f"| {name} | {n_tasks} | {wall_s:.2f} | {rate:,.0f} | {rate / base:.2f}x |")
    lines += ["", f"Overhead per task (wall time per task of {n_empty} one-step tasks of 10 starts, which includes "
              f"validation, metrics and the Parquet write): serial {1e3 * per_task['serial']:.1f} ms, "
              f"1 Dask worker {1e3 * per_task['dask']:.1f} ms.", "",
              f"| starts per task | compute per task [s] ({n_steps} steps) | trajectory-steps/s in the task | "
              "Dask overhead |", "|---|---|---|---|"]
    fractions = {}
    for c, seconds in compute.items():
        fractions[c] = per_task["dask"] / seconds
        lines.append(f"| {c} | {seconds:.4f} | {c * n_steps / seconds:,.0f} | {100 * fractions[c]:.1f} % |")
    below = [c for c, frac in fractions.items() if frac < 0.05]
    lines += ["", f"Overhead under 5 % needs a task that computes at least 20 x {1e3 * per_task['dask']:.1f} ms = "
              f"{20 * per_task['dask']:.2f} s; "
              + (f"measured here for chunks of {', '.join(str(c) for c in below)} starts" if below else
                 f"no chunk measured here reached it ({chunks[-1]} starts: {100 * fractions[chunks[-1]]:.1f} %)")
              + f" at {n_steps} steps per run. The compute time per "
              "task grows slowly with the chunk (numpy's per-step cost dominates small batches), so larger chunks "
              "also give more trajectory-steps per second.",
              f"Best of {repeat} run(s) per wall time, median of {repeat} per compute time; the serial run and the "
              "workers were warmed up first (imports, caches)."]
    lines += ["", *_backends(quick, progress)]
    table = "\n".join(lines)
    (Path(outdir) / "campaign.md").write_text(table + "\n")
    with open(Path(outdir) / "campaign.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["run", "tasks", "wall_s", "steps_per_s"])
        writer.writerows(rows)
        writer.writerow([])
        writer.writerow(["chunk", "compute_per_task_s", "dask_overhead_per_task_s", "overhead_fraction"])
        writer.writerows([(c, compute[c], per_task["dask"], fractions[c]) for c in chunks])
    return table
