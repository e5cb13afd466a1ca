"""A campaign directory: the recorded spec, its lock, one Parquet file per task (written atomically, stamped with
its provenance and checked before it is reused) and the summary."""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import re
import signal
import socket
import threading
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from nonholo_ctrl import __version__
from nonholo_ctrl.campaign import provenance
from nonholo_ctrl.campaign.definition import CampaignSpec
from nonholo_ctrl.campaign.errors import FolderError, Interrupted, WriteError
from nonholo_ctrl.campaign.tasks import Task

logger = logging.getLogger(__name__)

SPEC_FILE = "campaign.json"
TASK_DIR = "tasks"
LOCK_FILE = ".campaign.lock"
_TASK_FILE = re.compile(r"^c(\d{5})-k(\d{5})\.parquet$")
#: What reading a damaged Parquet file raises (pyarrow's errors are ValueError or OSError subclasses).
_UNREADABLE = (pa.ArrowException, OSError, ValueError, KeyError, IndexError, TypeError)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def write_error(exc: OSError, path: Path) -> WriteError:
    """The one-line :class:`~nonholo_ctrl.campaign.errors.WriteError` of an ``OSError`` met writing ``path``.

    Parameters
    ----------
    exc : OSError
        The error met.
    path : Path
        The file (or folder) being written.

    Returns
    -------
    WriteError
        The error to raise (with ``exc``'s errno).
    """
    return WriteError(f"cannot write {path}: {exc.strerror or exc}", exc.errno)


def make_folder(outdir: Path) -> Path:
    """Create ``outdir`` and its task folder.

    Parameters
    ----------
    outdir : Path
        The campaign folder.

    Returns
    -------
    Path
        ``outdir``.

    Raises
    ------
    WriteError
        One line, if the folders cannot be created.
    """
    outdir = Path(outdir)
    try:
        (outdir / TASK_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_error(exc, outdir) from None
    return outdir


@contextlib.contextmanager
def _signals_raise() -> Iterator[None]:
    """While held (main thread only): SIGTERM and SIGHUP, where they still have their default action, raise
    :class:`Interrupted` so every ``finally`` runs (the lock is released, the cluster closed)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame) -> None:
        raise Interrupted(signum)

    saved = {}
    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) is signal.SIG_DFL:
            saved[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in saved.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def locked(outdir: Path) -> Iterator[Path]:
    """Hold ``outdir``'s lock file (an exclusive ``flock``) while the campaign runs.

    The kernel drops the lock when its process ends however it ends, so a lock file left by a dead process is simply
    taken over; on any exit of the block the file is removed. While held (main thread only), SIGTERM and SIGHUP
    raise :class:`~nonholo_ctrl.campaign.errors.Interrupted` so every ``finally`` runs.

    Parameters
    ----------
    outdir : Path
        The campaign folder.

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    FolderError
        Naming the holder's pid, if another run holds the lock.
    WriteError
        If the lock file cannot be created.
    """
    path = Path(outdir) / LOCK_FILE
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise write_error(exc, path) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise FolderError(f"{outdir} is in use by another campaign (pid {holder} holds {path}): wait for it "
                              f"to end or use another folder") from None
        try:  # the previous holder may have removed the file between our open and flock: lock the new one
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} on {socket.gethostname()}\n".encode(), 0)
        with _signals_raise():
            yield path
    finally:
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)


def _record(spec: CampaignSpec, digest: str) -> dict:
    return {"spec": json.loads(spec.to_json()), "result_entries": provenance.result_entries(spec),
            "spec_hash": digest, "version": __version__}


def _read_record(path: Path) -> dict | None:
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        logger.warning("%s is unreadable (%s): judging the folder by its task files", path, _one_line(exc))
        return None
    if not isinstance(record, dict) or not isinstance(record.get("result_entries"), dict) \
            or "spec_hash" not in record:
        logger.warning("%s is not a campaign record: judging the folder by its task files", path)
        return None
    return record


def task_files(outdir: Path) -> list[Path]:
    """Every task file (``tasks/c<cell>-k<chunk>.parquet``) in ``outdir``.

    Parameters
    ----------
    outdir : Path
        The campaign folder whose ``tasks/`` is listed.

    Returns
    -------
    list of Path
        Sorted; empty without a task folder.
    """
    folder = Path(outdir) / TASK_DIR
    return sorted(p for p in folder.iterdir() if _TASK_FILE.match(p.name)) if folder.is_dir() else []


def _foreign_task(outdir: Path, digest: str) -> tuple[Path, str] | None:
    """The first task file whose metadata say another spec wrote it, with that spec's hash."""
    for path in task_files(outdir):
        try:
            record = provenance.read_stamp(pq.read_schema(path).metadata)
        except _UNREADABLE:
            continue  # damaged: found and recomputed by inspect()
        if record is not None and record.get("spec_hash") != digest:
            return path, str(record.get("spec_hash"))
    return None


def prepare(outdir: Path, spec: CampaignSpec, digest: str, force: bool = False) -> None:
    """Check that ``outdir`` (created, locked) may take ``spec`` and record it there.

    A folder whose ``campaign.json`` holds another spec, or (without a readable ``campaign.json``) a task file made
    by another spec, is refused unless ``force``; stale temporary files are removed.

    Parameters
    ----------
    outdir : Path
        The campaign folder.
    spec : CampaignSpec
        The spec to run.
    digest : str
        Its hash (:func:`~nonholo_ctrl.campaign.provenance.spec_hash`).
    force : bool, default False
        Take a folder holding another campaign (its task files are then checked one by one).

    Raises
    ------
    FolderError
        If the folder holds another campaign and not ``force``.
    WriteError
        If ``campaign.json`` cannot be written.
    """
    recorded = Path(outdir) / SPEC_FILE
    old = _read_record(recorded) if recorded.exists() else None
    if old is not None and old["spec_hash"] != digest:
        new, before = provenance.result_entries(spec), old["result_entries"]
        changed = sorted(k for k in set(before) | set(new) if before.get(k) != new.get(k)) or ["the starts"]
        if not force:
            raise FolderError(f"{outdir} holds a different campaign ({', '.join(changed)} differ from its "
                              f"{SPEC_FILE}): use a new folder, or --force to recompute it")
        logger.warning("%s held a different campaign (%s differ): --force, its task files are checked one by one",
                       outdir, ", ".join(changed))
    if old is None:
        foreign = _foreign_task(outdir, digest)
        if foreign is not None and not force:
            raise FolderError(f"{outdir} has no {SPEC_FILE} and holds another campaign's results "
                              f"({foreign[0].relative_to(outdir)} was made by spec {foreign[1][:12]}, this spec is "
                              f"{digest[:12]}): use a new folder, or --force to recompute them")
    if old is None or old["spec_hash"] != digest:
        write_atomic(recorded, (json.dumps(_record(spec, digest), sort_keys=True, indent=1) + "\n").encode())
    for folder in (Path(outdir), Path(outdir) / TASK_DIR):
        for tmp in folder.glob(".*.tmp"):
            tmp.unlink(missing_ok=True)


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, fsync and a rename.

    Parameters
    ----------
    path : Path
        The file.
    data : bytes
        Its content.

    Raises
    ------
    WriteError
        One line, on any OSError (full disk, unwritable folder); the temporary file is removed.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise write_error(exc, path) from None


def to_table(columns: dict[str, np.ndarray]) -> pa.Table:
    """A task's columns as an Arrow table.

    Parameters
    ----------
    columns : dict of str to ndarray
        Equal-length columns.

    Returns
    -------
    pyarrow.Table
        The table.
    """
    return pa.table({name: pa.array(values) for name, values in columns.items()})


def table_bytes(table: pa.Table) -> bytes:
    """A table as Parquet.

    Parameters
    ----------
    table : pyarrow.Table
        A task's stamped rows.

    Returns
    -------
    bytes
        The Parquet file (with page checksums).
    """
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, write_page_checksum=True)
    return sink.getvalue().to_pybytes()


def task_path(outdir: Path, task: Task) -> Path:
    """Where a task's file goes.

    Parameters
    ----------
    outdir : Path
        The campaign folder.
    task : Task
        The task.

    Returns
    -------
    Path
        ``outdir/tasks/<key>.parquet``.
    """
    return Path(outdir) / TASK_DIR / f"{task.key}.parquet"


def write_task(outdir: Path, task: Task, columns: dict[str, np.ndarray], digest: str) -> Path:
    """Write one task's results, stamped with their provenance, as ``tasks/<key>.parquet``, atomically.

    Parameters
    ----------
    outdir : Path
        The campaign folder (its ``tasks/`` exists).
    task : Task
        The task.
    columns : dict of str to ndarray
        Its result columns.
    digest : str
        The spec's hash.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    WriteError
        If the file cannot be written.
    """
    path = task_path(outdir, task)
    write_atomic(path, table_bytes(provenance.stamp(to_table(columns), task, digest)))
    return path


def read_task(path: Path, task: Task, digest: str) -> tuple[pa.Table | None, str | None]:
    """Read a task file back, if it stands for ``task``.

    Parameters
    ----------
    path : Path
        The file.
    task : Task
        The task it should hold.
    digest : str
        The spec's hash.

    Returns
    -------
    tuple of (pyarrow.Table or None, str or None)
        (table, None) if ``path`` is a readable task file made by exactly ``task`` of spec ``digest`` with intact
        data, else (None, why not).
    """
    try:
        table = pq.read_table(path, page_checksum_verification=True)
    except _UNREADABLE as exc:
        return None, f"unreadable ({_one_line(exc)})"
    reason = provenance.mismatch(table, task, digest)
    return (None, reason) if reason else (table.replace_schema_metadata(None), None)


def inspect(outdir: Path, tasks: Iterable[Task], digest: str) -> tuple[set[str], list[tuple[Path, str]]]:
    """Which task files present in ``outdir`` can be reused.

    Parameters
    ----------
    outdir : Path
        The campaign folder.
    tasks : iterable of Task
        The campaign's tasks.
    digest : str
        The spec's hash.

    Returns
    -------
    usable : set of str
        Keys of the tasks whose file can be reused.
    unusable : list of (Path, str)
        The task files present that cannot, with the reason.
    """
    usable, unusable = set(), []
    for task in tasks:
        path = task_path(outdir, task)
        if not path.exists():
            continue
        _, reason = read_task(path, task, digest)
        if reason is None:
            usable.add(task.key)
        else:
            unusable.append((path, reason))
    return usable, unusable


def read_results(outdir: Path, tasks: Iterable[Task], digest: str) -> pa.Table | None:
    """The files of ``tasks`` as one table sorted by (cell, start), each checked again.

    Parameters
    ----------
    outdir : Path
        The campaign folder.
    tasks : iterable of Task
        The tasks to read.
    digest : str
        The spec's hash.

    Returns
    -------
    pyarrow.Table or None
        The rows; None if there are no tasks.

    Raises
    ------
    RuntimeError
        Naming a file that changed since it was written or checked.
    """
    tables = []
    for task in tasks:
        table, reason = read_task(task_path(outdir, task), task, digest)
        if reason is not None:
            raise RuntimeError(f"{task_path(outdir, task)} changed during the run: {reason}")
        tables.append(table)
    if not tables:
        return None
    return pa.concat_tables(tables).sort_by([("cell", "ascending"), ("start", "ascending")])
