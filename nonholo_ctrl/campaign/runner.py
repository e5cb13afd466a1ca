"""Running a campaign: skip the tasks already on disk, run the rest on Dask (or serially), write and summarise."""

from __future__ import annotations

import contextlib
import logging
import os
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from nonholo_ctrl.campaign import store
from nonholo_ctrl.campaign.spec import CampaignSpec, validate
from nonholo_ctrl.campaign.starts import draw_starts
from nonholo_ctrl.campaign.summary import markdown, summarize
from nonholo_ctrl.campaign.tasks import Task, build_cell, make_tasks, run_task

logger = logging.getLogger(__name__)

#: ``scheduler`` value that runs the tasks one after the other in this process, without Dask.
SERIAL = "serial"


@dataclass
class CampaignResult:
    """A finished campaign: every start's row (``results``), one row per cell (``summary``), and how many tasks
    this run computed and found already written (``skipped``)."""

    spec: CampaignSpec
    outdir: Path
    results: pa.Table
    summary: pa.Table
    computed: int
    skipped: int

    def markdown(self) -> str:
        """The summary as a markdown table."""
        return markdown(self.spec, self.summary)


def campaign_starts(spec: CampaignSpec) -> np.ndarray:
    """The (n, n_states) starts of ``spec`` (the same for every cell)."""
    _, plant = build_cell(spec, 0)
    return draw_starts(spec.starts, plant.state_names, spec.seed)


@contextlib.contextmanager
def dask_client(client=None, scheduler: str | None = None, n_workers: int | None = None) -> Iterator:
    """``client`` as given (left open), a ``Client`` connected to ``scheduler`` (closed after), or an in-process
    ``LocalCluster`` with ``n_workers`` single-threaded worker processes (default: one per core; closed after)."""
    from distributed import Client, LocalCluster

    if client is not None:
        yield client
        return
    if scheduler:
        with Client(scheduler) as remote:
            yield remote
        return
    workers = n_workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           scheduler_kwargs={"dashboard": False}, silence_logs=logging.WARNING)
    try:
        with Client(cluster) as local:
            yield local
    finally:
        cluster.close()


def _run_dask(client, todo: list[Task], outdir: Path, retries: int, report: Callable[[], None]) -> None:
    from distributed import as_completed

    run_id = uuid.uuid4().hex[:8]
    keys = [f"nonholo-campaign-{run_id}-{t.key}" for t in todo]
    by_key = dict(zip(keys, todo, strict=True))
    futures = client.map(run_task, todo, key=keys, retries=retries, pure=False)
    pending = set(futures)
    try:
        for future, columns in as_completed(futures, with_results=True):
            store.write_task(outdir, by_key[future.key].key, columns)
            pending.discard(future)
            future.release()
            report()
    finally:
        if pending:
            client.cancel(list(pending))


def run_campaign(spec: CampaignSpec, outdir, *, client=None, scheduler: str | None = None,
                 n_workers: int | None = None,
                 progress: Callable[[int, int], None] | None = None) -> CampaignResult:
    """Run ``spec`` into ``outdir`` and return its results.

    Tasks already written in ``outdir`` are skipped (resume); the others run on ``client``, on a scheduler at
    ``scheduler`` ("tcp://host:8786"), serially in this process (``scheduler="serial"``) or by default on a
    ``LocalCluster`` this call starts and closes. Each finished task is written atomically as it arrives, so an
    interrupted run keeps what it finished. ``progress(done, total)`` is called with task counts (skipped tasks
    count as done). Writes ``summary.parquet`` and ``summary.md``.
    """
    spec = validate(spec)
    outdir = store.prepare(Path(outdir), spec)
    tasks = make_tasks(spec, campaign_starts(spec))
    done = store.done_tasks(outdir)
    todo = [t for t in tasks if (t.cell, t.chunk) not in done]
    skipped = len(tasks) - len(todo)
    count = [skipped]
    progress = progress or (lambda done, total: None)

    def report() -> None:
        count[0] += 1
        progress(count[0], len(tasks))

    progress(skipped, len(tasks))
    logger.info("campaign %s: %d tasks, %d already written", spec.name, len(tasks), skipped)
    if todo and scheduler == SERIAL and client is None:
        for task in todo:
            store.write_task(outdir, task.key, run_task(task))
            report()
    elif todo:
        with dask_client(client, scheduler, n_workers) as active:
            _run_dask(active, todo, outdir, spec.retries, report)
    results = store.read_results(outdir)
    expected = len(spec.cells()) * spec.starts.n
    ids = np.stack([results.column("cell").to_numpy(), results.column("start").to_numpy()])
    if results.num_rows != expected or np.unique(ids, axis=1).shape[1] != expected:
        raise RuntimeError(f"{outdir}: {results.num_rows} result rows, expected {expected} distinct (cell, start)")
    summary = summarize(spec, results)
    sink = pa.BufferOutputStream()
    pq.write_table(summary, sink)
    store.write_atomic(outdir / "summary.parquet", sink.getvalue().to_pybytes())
    result = CampaignResult(spec, outdir, results, summary, len(todo), skipped)
    store.write_atomic(outdir / "summary.md", (result.markdown() + "\n").encode())
    return result
