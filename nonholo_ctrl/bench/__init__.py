"""Benchmarks run by ``nonholo-ctrl bench NAME``: each writes a markdown table and a CSV."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

BENCHMARKS: dict[str, str] = {
    "posture": "nonholo_ctrl.bench.posture",
    "blocks": "nonholo_ctrl.bench.blocks",
    "fmu": "nonholo_ctrl.bench.fmu",
    "cosim": "nonholo_ctrl.bench.cosim",
    "campaign": "nonholo_ctrl.bench.campaign",
    "kernels": "nonholo_ctrl.bench.kernels",
    "kernels-python": "nonholo_ctrl.bench.kernels_python",
    "terminal": "nonholo_ctrl.bench.terminal",
    "rover": "nonholo_ctrl.bench.rover",
    "bridge": "nonholo_ctrl.bench.bridge",
}


def run_benchmark(name: str, outdir: Path, quick: bool = False,
                  progress: Callable[[str], None] = lambda msg: None) -> str:
    """Run one benchmark of :data:`BENCHMARKS`, write its files into ``outdir`` and return its markdown table.

    Parameters
    ----------
    name : str
        The benchmark (a key of :data:`BENCHMARKS`, e.g. "posture", "cosim").
    outdir : Path
        The folder for its files (created).
    quick : bool, default False
        A short smoke run (fewer starts, steps or seconds) instead of the measured one.
    progress : callable, optional
        ``progress(message)``, called with one line per stage (default: nothing).

    Returns
    -------
    str
        The benchmark's markdown table.

    Raises
    ------
    ValueError
        For an unknown ``name``.
    """
    if name not in BENCHMARKS:
        raise ValueError(f"name must be one of {list(BENCHMARKS)}, got {name!r}")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    return importlib.import_module(BENCHMARKS[name]).run(outdir, quick, progress)
