"""A campaign directory: the recorded spec, one Parquet file per task (written atomically) and the summary."""

from __future__ import annotations

import json
import os
import re
import uuid
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from nonholo_ctrl.campaign.spec import CampaignSpec, SpecError

SPEC_FILE = "campaign.json"
TASK_DIR = "tasks"
#: Spec entries that do not change any result: a resumed run may change them.
_NOT_RESULTS = frozenset({"name", "retries", "figure_axes"})
_TASK_FILE = re.compile(r"^c(\d{5})-k(\d{5})\.parquet$")


def prepare(outdir: Path, spec: CampaignSpec) -> Path:
    """Create ``outdir`` (and its task folder) for ``spec``, or check that it already holds the same campaign;
    stale temporary files of an interrupted run are removed."""
    outdir = Path(outdir)
    (outdir / TASK_DIR).mkdir(parents=True, exist_ok=True)
    recorded = outdir / SPEC_FILE
    text = spec.to_json()
    if recorded.exists():
        old, new = json.loads(recorded.read_text()), json.loads(text)
        changed = sorted(k for k in set(old) | set(new) if k not in _NOT_RESULTS and old.get(k) != new.get(k))
        if changed:
            raise SpecError(f"{outdir} holds a different campaign ({', '.join(changed)} differ from its "
                            f"{SPEC_FILE}): use a new directory")
    else:
        write_atomic(recorded, text.encode())
    for tmp in (outdir / TASK_DIR).glob(".*.tmp"):
        tmp.unlink(missing_ok=True)
    return outdir


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def to_table(columns: dict[str, np.ndarray]) -> pa.Table:
    """A task's columns as an Arrow table."""
    return pa.table({name: pa.array(values) for name, values in columns.items()})


def write_task(outdir: Path, key: str, columns: dict[str, np.ndarray]) -> Path:
    """Write one task's results as ``tasks/<key>.parquet``, atomically."""
    path = Path(outdir) / TASK_DIR / f"{key}.parquet"
    sink = pa.BufferOutputStream()
    pq.write_table(to_table(columns), sink)
    write_atomic(path, sink.getvalue().to_pybytes())
    return path


def done_tasks(outdir: Path) -> set[tuple[int, int]]:
    """(cell, chunk) of every task file already written in ``outdir``."""
    folder = Path(outdir) / TASK_DIR
    if not folder.is_dir():
        return set()
    found = set()
    for p in folder.iterdir():
        m = _TASK_FILE.match(p.name)
        if m:
            found.add((int(m.group(1)), int(m.group(2))))
    return found


def read_results(outdir: Path) -> pa.Table:
    """All task files of ``outdir`` as one table, sorted by (cell, start)."""
    files = sorted(p for p in (Path(outdir) / TASK_DIR).iterdir() if _TASK_FILE.match(p.name))
    if not files:
        raise FileNotFoundError(f"no task results in {outdir}")
    table = pa.concat_tables([pq.read_table(p) for p in files])
    return table.sort_by([("cell", "ascending"), ("start", "ascending")])
