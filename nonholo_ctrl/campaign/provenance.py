"""What produced a task file, as hashes: the spec's, the task's (its law, plant and parameters, starts, seed, the
spec's hash, the package version) and its data's; written into the Parquet metadata and checked on resume."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, fields
from typing import Any

import numpy as np
import pyarrow as pa

from nonholo_ctrl import __version__
from nonholo_ctrl.campaign.definition import CampaignSpec
from nonholo_ctrl.campaign.tasks import Task

#: The Parquet key-value metadata key of a task file's provenance (a JSON object).
KEY = b"nonholo_ctrl.provenance"
#: Spec entries that do not change any result: a resumed run may change them.
NOT_RESULTS = frozenset({"name", "retries", "figure_axes"})


def _sha256(*parts: bytes) -> str:
    h = hashlib.sha256()
    for part in parts:
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.hexdigest()


def _plain(value):
    """JSON form of what json does not know: numpy scalars and arrays, tuples inside dataclasses, sets."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (set, frozenset)):
        return sorted(value, key=repr)
    return list(value) if isinstance(value, tuple) else repr(value)


def _canonical(obj) -> bytes:
    return json.dumps(obj, sort_keys=True, default=_plain, allow_nan=True).encode()


def _array(a: np.ndarray) -> bytes:
    a = np.ascontiguousarray(a)
    return f"{a.dtype.str}{a.shape}".encode() + a.tobytes()


def result_entries(spec: CampaignSpec) -> dict[str, Any]:
    """The spec's entries that change results, as plain JSON values.

    Parameters
    ----------
    spec : CampaignSpec
        The spec.

    Returns
    -------
    dict
        Every entry but ``name``, ``retries``, ``figure_axes`` and the path of a start file (whose content counts
        instead).
    """
    entries = {k: v for k, v in asdict(spec).items() if k not in NOT_RESULTS}
    if entries.get("backend") == "numpy":  # the default: the hashes of campaigns from before the option stand
        del entries["backend"]
    entries["starts"] = {k: v for k, v in entries["starts"].items() if k != "path"}
    return json.loads(_canonical(entries))


def spec_hash(spec: CampaignSpec, starts: np.ndarray) -> str:
    """The hash of a spec's results.

    Parameters
    ----------
    spec : CampaignSpec
        The spec.
    starts : ndarray, shape (n, n_states)
        The starts it draws (a start file's content, not its path).

    Returns
    -------
    str
        SHA-256 (hex) of the spec's result entries and of ``starts``.
    """
    return _sha256(_canonical(result_entries(spec)), _array(np.asarray(starts, dtype=float)))


def task_hash(task: Task, spec_digest: str) -> str:
    """The hash of exactly what produces a task's rows.

    Parameters
    ----------
    task : Task
        The task: its cell and chunk, law, plant and their parameters, noise, seed, horizon, dt, method, tolerance,
        record_every and starts are hashed.
    spec_digest : str
        The spec's hash (:func:`spec_hash`), hashed with the package version.

    Returns
    -------
    str
        SHA-256 (hex).
    """
    described = {f.name: getattr(task, f.name) for f in fields(task) if f.name != "q0"}
    if described["backend"] == "numpy":  # the default: the hashes of tasks from before the option stand
        del described["backend"]
    described.update(spec=spec_digest, version=__version__)
    return _sha256(_canonical(described), _array(np.asarray(task.q0, dtype=float)))


def data_hash(table: pa.Table) -> str:
    """The hash of a table's column names, types and values (independent of its metadata and file layout).

    Parameters
    ----------
    table : pyarrow.Table
        The table.

    Returns
    -------
    str
        SHA-256 (hex).
    """
    parts = []
    for name, column in zip(table.column_names, table.columns, strict=True):
        parts += [name.encode(), str(column.type).encode(), _array(column.to_numpy(zero_copy_only=False))]
    return _sha256(*parts)


def stamp(table: pa.Table, task: Task, spec_digest: str) -> pa.Table:
    """``table`` with its provenance in its schema metadata.

    Parameters
    ----------
    table : pyarrow.Table
        A task's rows.
    task : Task
        The task that produced them.
    spec_digest : str
        The spec's hash.

    Returns
    -------
    pyarrow.Table
        ``table`` with the record (task key, task, spec and data hashes, version) under :data:`KEY`.
    """
    record = {"key": task.key, "task_hash": task_hash(task, spec_digest), "spec_hash": spec_digest,
              "version": __version__, "data_sha256": data_hash(table)}
    return table.replace_schema_metadata({KEY: json.dumps(record, sort_keys=True).encode()})


def read_stamp(metadata: dict[bytes, bytes] | None) -> dict[str, Any] | None:
    """The provenance record of a file's schema metadata.

    Parameters
    ----------
    metadata : dict or None
        The schema metadata (bytes keys and values).

    Returns
    -------
    dict or None
        The record; None if there is none or it is not valid JSON of an object.
    """
    raw = (metadata or {}).get(KEY)
    try:
        record = json.loads(raw) if raw is not None else None
    except ValueError:
        return None
    return record if isinstance(record, dict) else None


def mismatch(table: pa.Table, task: Task, spec_digest: str) -> str | None:
    """Why ``table`` (read from ``task``'s file) cannot stand for ``task`` of the spec hashed ``spec_digest``.

    Parameters
    ----------
    table : pyarrow.Table
        The table read back.
    task : Task
        The task it should hold.
    spec_digest : str
        This spec's hash.

    Returns
    -------
    str or None
        None if it can stand for it; else the reason: no provenance, made by another spec, task or version, or data
        that fail their checksum.
    """
    record = read_stamp(table.schema.metadata)
    if record is None:
        return "no provenance in its metadata"
    if record.get("spec_hash") != spec_digest:
        return f"made by another spec ({str(record.get('spec_hash'))[:12]}, this one is {spec_digest[:12]})"
    if record.get("version") != __version__:
        return f"made by nonholo_ctrl {record.get('version')}, this is {__version__}"
    if record.get("task_hash") != task_hash(task, spec_digest) or record.get("key") != task.key:
        return f"made for another task ({record.get('key')})"
    if record.get("data_sha256") != data_hash(table):
        return "its data fail their checksum"
    return None
