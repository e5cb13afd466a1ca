"""Per-sample cost of the trailer law and the path follower: before and after "validate once, then run kernels"
(``nonholo-ctrl bench kernels-python``; ``bench kernels`` times the native closed loops).

Three ways of computing one sample (input and next controller state), timed in the same run, each in a fresh
Python process so that neither warms the other's caches:

* **before**: the package as it was before the registry change (git revision :data:`BASELINE_REV`, extracted
  with ``git archive`` from this checkout), called as its ``simulate`` called it: ``output`` then ``update``,
  each validating and recomputing everything (the trailer law ran 5 domain-margin checks and 3 tan/sec
  evaluations per sample; the path follower computed the goal-frame terms three times);
* **public**: today's validated public entry points ``output`` then ``update``;
* **kernel**: today's ``advance``, what the closed-loop stepper runs after validating the start once.

Batches of 1 and 1,000 states; best of several repeats; the table gives microseconds per sample and the
ratios before / kernel and public / kernel. Without git or the baseline revision only today's two are timed.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tarfile
import tempfile
from collections.abc import Callable
from io import BytesIO
from pathlib import Path

BASELINE_REV = "60d9733"
ROOT = Path(__file__).resolve().parents[2]

#: Timed in a subprocess: prints {"trailer": {batch: seconds}, "path_follower": {...}} for one way.
SCRIPT = r"""
import json, sys, time
import numpy as np
from nonholo_ctrl.laws.path_follower import PathFollower
from nonholo_ctrl.laws.trailer import TrailerStabilizer

way, samples, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
rng = np.random.default_rng(0)
corridor = dict(points=[(1, 1, np.pi / 2), (1, 2, np.pi / 2), (2, 3, 0), (4, 3, 0), (5, 2, -np.pi / 2),
                        (5, 1, -np.pi / 2)], speeds=[0, 0.5, 0.5, 0.5, 0.5], tolerances=[0.001, 0.01, 0.01, 0.01, 0.01])
laws = {"trailer": (TrailerStabilizer([1.0, 1.0]), lambda n: np.column_stack(
            [rng.uniform(-1, 1, (n, 2)), rng.uniform(-0.4, 0.4, (n, 3))])),
        "path_follower": (PathFollower(**corridor), lambda n: rng.uniform([0, 0, -3], [2, 3, 3], (n, 3)))}
out = {}
for name, (law, states) in laws.items():
    out[name] = {}
    for batch in (1, 1000):
        q = states(batch)
        xc0 = law.initial_state(q)
        if way == "kernel":
            step = lambda t, xc: law.advance(t, xc, q)[1]
        else:
            step = lambda t, xc: (law.output(t, xc, q), law.update(t, xc, q))[1]
        n = samples if batch == 1 else max(20, samples // 50)
        best = float("inf")
        for _ in range(repeats):
            xc = xc0
            t0 = time.perf_counter()
            for i in range(n):
                xc = step(i * 0.05, xc)
            best = min(best, (time.perf_counter() - t0) / n)
        out[name][batch] = best
print(json.dumps(out))
"""


def baseline_tree(rev: str = BASELINE_REV) -> Path | None:
    """The package at ``rev`` extracted into a temporary folder, or None without git or that revision.

    Parameters
    ----------
    rev : str, default BASELINE_REV
        A git revision of this checkout (``"60d9733"``).

    Returns
    -------
    Path or None
        The temporary folder holding ``nonholo_ctrl`` at ``rev`` (the caller removes it).
    """
    try:
        data = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "nonholo_ctrl"], capture_output=True,
                              check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    folder = Path(tempfile.mkdtemp(prefix="nonholo-baseline-"))
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(folder, filter="data")
    return folder


def time_way(way: str, path: Path, samples: int, repeats: int) -> dict:
    """Seconds per sample of ``way`` with the package found at ``path``.

    Parameters
    ----------
    way : {"public", "kernel"}
        ``output`` then ``update``, or ``advance``.
    path : Path
        The folder holding the ``nonholo_ctrl`` to time (put on PYTHONPATH).
    samples : int
        Samples timed per repeat at batch 1 (batch 1000: samples // 50, at least 20).
    repeats : int
        Repeats; the best is kept.

    Returns
    -------
    dict
        {law: {batch: seconds per sample}} for "trailer" and "path_follower", batches "1" and "1000".
    """
    proc = subprocess.run([sys.executable, "-c", SCRIPT, way, str(samples), str(repeats)], capture_output=True,
                          text=True, timeout=1800, env={"PYTHONPATH": str(path), "PATH": "/usr/bin:/bin"},
                          check=True)
    return json.loads(proc.stdout)


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Time the three ways, write ``kernels.md`` into ``outdir`` and return the table.

    Parameters
    ----------
    outdir : Path
        Existing folder for ``kernels.md``.
    quick : bool, default False
        300 samples and 2 repeats instead of 3000 and 5.
    progress : callable, optional
        ``progress(message)`` before each way; default: nothing.

    Returns
    -------
    str
        The Markdown table, microseconds per sample and the ratios before / kernel and public / kernel.
    """
    import shutil

    samples, repeats = (300, 2) if quick else (3000, 5)
    old = baseline_tree()
    ways = {}
    try:
        if old is not None:
            progress(f"[kernels] before: revision {BASELINE_REV}")
            ways["before"] = time_way("public", old, samples, repeats)
        progress("[kernels] public output + update")
        ways["public"] = time_way("public", ROOT, samples, repeats)
        progress("[kernels] kernel (advance)")
        ways["kernel"] = time_way("kernel", ROOT, samples, repeats)
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    lines = ["| law | batch | " + " | ".join(f"{w} [µs/sample]" for w in ways) + " | before / kernel | "
             "public / kernel |", "|---|---|" + "---|" * (len(ways) + 2)]
    for law in ways["kernel"]:
        for batch in ways["kernel"][law]:
            cost = {w: ways[w][law][batch] for w in ways}
            ratio = f"{cost['before'] / cost['kernel']:.2f}" if "before" in cost else "n/a"
            lines.append(f"| {law} | {batch} | " + " | ".join(f"{c * 1e6:.1f}" for c in cost.values())
                         + f" | {ratio} | {cost['public'] / cost['kernel']:.2f} |")
    lines.append("")
    lines.append(f"One sample = input and next controller state. before: revision {BASELINE_REV} (output + update, "
                 "as its simulate called them); public: today's validated output + update; kernel: today's advance, "
                 "what ClosedLoop runs. Best of repeats, each way in its own process, measured in one run.")
    table = "\n".join(lines)
    (Path(outdir) / "kernels.md").write_text(table + "\n")
    return table
