"""Running a campaign: check the folder and reuse the task files made by exactly this spec, run the rest on Dask
(or serially), record the tasks that fail on every retry, write and summarise."""

from __future__ import annotations

import contextlib
import logging
import math
import os
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from nonholo_ctrl.campaign import provenance, store
from nonholo_ctrl.campaign.definition import CampaignSpec, validate
from nonholo_ctrl.campaign.errors import FolderError, SchedulerError
from nonholo_ctrl.campaign.limits import LIMITS, Limits
from nonholo_ctrl.campaign.starts import draw_starts
from nonholo_ctrl.campaign.summary import failures_table, markdown, summarize
from nonholo_ctrl.campaign.tasks import Task, build_cell, make_tasks, run_task

logger = logging.getLogger(__name__)

#: ``scheduler`` value that runs the tasks one after the other in this process, without Dask.
SERIAL = "serial"
#: Seconds a ``Client`` waits for the scheduler given as ``scheduler`` before the run gives up.
SCHEDULER_TIMEOUT = 10.0
FAILURES_FILE = "failures.parquet"


@dataclass
class CampaignResult:
    """A finished campaign (returned by :func:`run_campaign`).

    Attributes
    ----------
    spec : CampaignSpec
        The validated spec that ran.
    outdir : Path
        The campaign folder.
    results : pyarrow.Table or None
        Every simulated start's row; None if every task failed.
    summary : pyarrow.Table
        One row per cell.
    computed : int
        Tasks this run computed.
    skipped : int
        Tasks found already written and reused.
    failures : pyarrow.Table
        The tasks that failed on every retry (cell, chunk, first start, starts, error); empty by default.
    damaged : int, default 0
        Task files on disk that could not be reused and were recomputed.
    """

    spec: CampaignSpec
    outdir: Path
    results: pa.Table | None
    summary: pa.Table
    computed: int
    skipped: int
    failures: pa.Table = field(default_factory=lambda: failures_table([]))
    damaged: int = 0

    @property
    def failed(self) -> int:
        """Tasks that failed on every retry."""
        return self.failures.num_rows

    def markdown(self) -> str:
        """The summary as a markdown table."""
        return markdown(self.spec, self.summary, self.failures)


def campaign_starts(spec: CampaignSpec) -> np.ndarray:
    """The initial states of ``spec`` (the same for every cell).

    Parameters
    ----------
    spec : CampaignSpec
        A validated spec.

    Returns
    -------
    ndarray, shape (n, n_states)
        The starts, in the plant's state units (m, m, rad, ...).
    """
    _, plant = build_cell(spec, 0)
    return draw_starts(spec.starts, plant.state_names, spec.seed)


def _connect(scheduler: str, timeout: float):
    from distributed import Client

    try:
        return Client(scheduler, timeout=timeout)
    except ValueError as exc:
        raise ValueError(f"scheduler (--scheduler) {scheduler!r} is not a Dask scheduler address "
                         f"(tcp://HOST:PORT): {exc}") from None
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler {scheduler!r} within {timeout:g} s "
                             f"({type(exc).__name__})") from None


@contextlib.contextmanager
def dask_client(client: Any = None, scheduler: str | None = None, n_workers: int | None = None, *,
                dashboard: bool = False, timeout: float = SCHEDULER_TIMEOUT) -> Iterator[Any]:
    """A context manager yielding the Dask client to run on.

    Parameters
    ----------
    client : distributed.Client, optional
        Yielded as given (and left open).
    scheduler : str, optional
        The address of a running scheduler ("tcp://host:8786"): a ``Client`` connected to it within ``timeout``
        (closed after).
    n_workers : int, optional
        Without ``client`` and ``scheduler``: the single-threaded worker processes of the ``LocalCluster`` on
        127.0.0.1 this starts and closes (scheduler, workers and nannies on loopback only). None (the default):
        one per core.
    dashboard : bool, default False
        Whether the local cluster serves its dashboard (on 127.0.0.1 too).
    timeout : float, default SCHEDULER_TIMEOUT
        Seconds to reach ``scheduler`` (10 s).

    Yields
    ------
    distributed.Client
        The client.

    Raises
    ------
    SchedulerError
        If ``scheduler`` cannot be reached within ``timeout``.
    """
    from distributed import Client, LocalCluster

    if client is not None:
        yield client
        return
    if scheduler:
        with _connect(scheduler, timeout) as remote:
            yield remote
        return
    workers = n_workers or os.cpu_count() or 1
    # the scheduler's HTTP server (health and metrics; the dashboard only if asked) always listens: on loopback
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": dashboard},
                           worker_dashboard_address=None, silence_logs=logging.WARNING)
    try:
        with Client(cluster) as local:
            if dashboard:
                logger.info("Dask dashboard: %s", local.dashboard_link)
            yield local
    finally:
        cluster.close()


def _failure(task: Task, exc: BaseException) -> dict:
    text = str(exc).strip().splitlines()
    error = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
    logger.warning("task %s (cell %d) failed on every retry: %s", task.key, task.cell, error)
    return {"cell": task.cell, "chunk": task.chunk, "first_start": task.first, "starts": len(task.q0),
            "error": error}


def _run_serial(todo: list[Task], retries: int, write: Callable[[Task, dict], None],
                fail: Callable[[dict], None]) -> None:
    for task in todo:
        for attempt in range(retries + 1):
            try:
                columns = run_task(task)
            except Exception as exc:  # a task's error is recorded, the campaign goes on
                if attempt == retries:
                    fail(_failure(task, exc))
            else:
                write(task, columns)
                break


def _run_dask(client, todo: list[Task], retries: int, write: Callable[[Task, dict], None],
              fail: Callable[[dict], None]) -> None:
    from distributed import as_completed

    run_id = uuid.uuid4().hex[:8]
    keys = [f"nonholo-campaign-{run_id}-{t.key}" for t in todo]
    by_key = dict(zip(keys, todo, strict=True))
    futures = client.map(run_task, todo, key=keys, retries=retries, pure=False)
    pending = set(futures)
    try:
        for future, result in as_completed(futures, with_results=True, raise_errors=False):
            task = by_key[future.key]
            pending.discard(future)
            if future.status == "error":
                fail(_failure(task, result[1]))
            else:
                write(task, result)
            future.release()
    finally:
        if pending:
            client.cancel(list(pending))


def _check_options(n_workers, scheduler_timeout) -> None:
    if n_workers is not None and (isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1):
        raise ValueError(f"n_workers must be a positive integer, got {n_workers!r}")
    if isinstance(scheduler_timeout, bool) or not isinstance(scheduler_timeout, (int, float)) \
            or not (0 < scheduler_timeout < math.inf):
        raise ValueError(f"scheduler_timeout must be a positive number of seconds, got {scheduler_timeout!r}")


def run_campaign(spec: CampaignSpec, outdir: str | Path, *, client: Any = None, scheduler: str | None = None,
                 n_workers: int | None = None, progress: Callable[[int, int], None] | None = None,
                 force: bool = False, no_overwrite: bool = False, dashboard: bool = False,
                 scheduler_timeout: float = SCHEDULER_TIMEOUT, limits: Limits = LIMITS) -> CampaignResult:
    """Run ``spec`` into ``outdir`` and return its results.

    The spec is validated and its sizes checked against ``limits`` before anything is written. ``outdir`` is
    locked for the run (a second run into it raises FolderError). A folder holding another spec's results is
    refused (FolderError) unless ``force``. A task file is reused only if its metadata say it was made by exactly
    this task of this spec and package version and its data match their checksum; any other (damaged, swapped,
    another spec's) is logged in one line and recomputed, or with ``no_overwrite`` the run refuses naming it.
    The tasks run on ``client``, on a scheduler at ``scheduler`` ("tcp://host:8786", reached within
    ``scheduler_timeout`` s or SchedulerError), serially in this process (``scheduler="serial"``) or by default on
    a loopback-only ``LocalCluster`` of ``n_workers`` this call starts and closes. Each finished task is written
    atomically as it arrives; a write that fails (full disk) raises a one-line WriteError with every task written
    before kept. A task that fails on every one of its ``spec.retries`` retries is recorded in
    ``result.failures``, ``failures.parquet`` and the summary, and the others finish. ``progress(done, total)``
    is called with task counts (reused and failed tasks count as done). Writes ``summary.parquet`` and
    ``summary.md``.

    Parameters
    ----------
    spec : CampaignSpec
        The campaign (:class:`~nonholo_ctrl.campaign.definition.CampaignSpec`;
        :func:`~nonholo_ctrl.campaign.definition.load_spec` reads one from a file).
    outdir : str or Path
        The campaign folder (created if missing).
    client : distributed.Client, optional
        A Dask client to run on (left open).
    scheduler : str, optional
        "tcp://host:8786": the address of a running Dask scheduler; "serial": run in this process without Dask.
        None (the default): a loopback-only ``LocalCluster`` this call starts and closes.
    n_workers : int, optional
        Worker processes of that local cluster; > 0. None (the default): one per core.
    progress : callable, optional
        ``progress(done, total)``, called with task counts.
    force : bool, default False
        Replace another spec's results in ``outdir`` instead of refusing.
    no_overwrite : bool, default False
        Refuse (naming the file) instead of recomputing a task file that cannot be reused.
    dashboard : bool, default False
        Serve the local cluster's dashboard (on 127.0.0.1).
    scheduler_timeout : float, default SCHEDULER_TIMEOUT
        Seconds to reach ``scheduler`` (10 s); > 0.
    limits : Limits, default LIMITS
        The size limits the spec is checked against (:class:`~nonholo_ctrl.campaign.limits.Limits`).

    Returns
    -------
    CampaignResult
        The rows, the summary, the counts and the failures.

    Raises
    ------
    ValueError
        On an invalid option (naming it).
    SpecError
        On an invalid spec (naming the entry) or a spec over ``limits``.
    FolderError
        If ``outdir`` is locked by another run, holds another spec's results (without ``force``), or a task file
        cannot be reused under ``no_overwrite``.
    SchedulerError
        If ``scheduler`` cannot be reached within ``scheduler_timeout``.
    WriteError
        If writing a task file fails (every task written before is kept).
    """
    _check_options(n_workers, scheduler_timeout)
    spec = validate(spec, limits)
    starts = campaign_starts(spec)
    digest = provenance.spec_hash(spec, starts)
    tasks = make_tasks(spec, starts)
    outdir = store.make_folder(Path(outdir))
    with store.locked(outdir):
        store.prepare(outdir, spec, digest, force)
        usable, unusable = store.inspect(outdir, tasks, digest)
        if unusable and no_overwrite:
            path, why = unusable[0]
            more = f"; {len(unusable) - 1} more like it" if len(unusable) > 1 else ""
            raise FolderError(f"{path} cannot be reused ({why}) and no_overwrite forbids replacing it{more}")
        for path, why in unusable:
            logger.warning("%s: %s: recomputed", path, why)
        todo = [t for t in tasks if t.key not in usable]
        skipped = len(tasks) - len(todo)
        failures: list[dict] = []
        count = [skipped]
        progress = progress or (lambda done, total: None)

        def finished() -> None:
            count[0] += 1
            progress(count[0], len(tasks))

        def write(task: Task, columns: dict) -> None:
            store.write_task(outdir, task, columns, digest)
            finished()

        def fail(record: dict) -> None:
            failures.append(record)
            finished()

        logger.info("campaign %s: %d tasks, %d already written, %d task files recomputed", spec.name, len(tasks),
                    skipped, len(unusable))
        progress(skipped, len(tasks))
        if todo and scheduler == SERIAL and client is None:
            _run_serial(todo, spec.retries, write, fail)
        elif todo:
            with dask_client(client, scheduler, n_workers, dashboard=dashboard, timeout=scheduler_timeout) as active:
                _run_dask(active, todo, spec.retries, write, fail)
        return _finish(spec, outdir, tasks, digest, failures, len(todo), skipped, len(unusable))


def _finish(spec: CampaignSpec, outdir: Path, tasks: list[Task], digest: str, failures: list[dict],
            computed: int, skipped: int, damaged: int) -> CampaignResult:
    """Read back every finished task, check the rows, write the failures, the summary table and its markdown."""
    failed = {(f["cell"], f["chunk"]) for f in failures}
    results = store.read_results(outdir, [t for t in tasks if (t.cell, t.chunk) not in failed], digest)
    failures = sorted(failures, key=lambda f: (f["cell"], f["chunk"]))
    expected = len(spec.cells()) * spec.starts.n - sum(f["starts"] for f in failures)
    rows = distinct = 0
    if results is not None:
        ids = np.stack([results.column("cell").to_numpy(), results.column("start").to_numpy()])
        rows, distinct = results.num_rows, np.unique(ids, axis=1).shape[1]
    if rows != expected or distinct != expected:
        raise RuntimeError(f"{outdir}: {rows} result rows, expected {expected} distinct (cell, start)")
    failure_rows = failures_table(failures)
    store.write_atomic(outdir / FAILURES_FILE, store.table_bytes(failure_rows))
    summary = summarize(spec, results, failure_rows)
    store.write_atomic(outdir / "summary.parquet", store.table_bytes(summary))
    result = CampaignResult(spec, outdir, results, summary, computed, skipped, failure_rows, damaged)
    store.write_atomic(outdir / "summary.md", (result.markdown() + "\n").encode())
    return result

