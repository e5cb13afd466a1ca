"""Reproductions of the thesis's experiments, run by ``nonholo-ctrl demo``.

Each module listed in :data:`EXPERIMENTS` provides ``run(outdir, quick, progress) -> list[str]``: it writes
its figures as PNG files into ``outdir`` and returns markdown lines for the summary. ``quick`` shortens the
horizons (for the test suite); ``progress`` is called with a short message per step.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

EXPERIMENTS: dict[str, str] = {
    "chapter3": "nonholo_ctrl.experiments.chapter3",
    "chapter4": "nonholo_ctrl.experiments.chapter4",
    "chapter6": "nonholo_ctrl.experiments.chapter6",
}


def run_all(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None,
            only: list[str] | None = None) -> str:
    """Run the thesis experiments (``nonholo-ctrl demo``): figures into ``outdir`` and the markdown summary, also
    written as ``summary.md``.

    Parameters
    ----------
    outdir : Path
        The folder for the figures (created).
    quick : bool, default False
        Shorter horizons and fewer starts (a smoke run).
    progress : callable, optional
        ``progress(message)`` for each stage.
    only : list of str, optional
        The experiments to run (keys of :data:`EXPERIMENTS`); None (the default) for all.

    Returns
    -------
    str
        The markdown summary with the measured numbers.

    Raises
    ------
    ValueError
        If ``only`` names an unknown experiment.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    names = list(EXPERIMENTS) if only is None else only
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise ValueError(f"only names unknown experiments {unknown}; known: {list(EXPERIMENTS)}")
    lines = ["# nonholo_ctrl demo: thesis experiments reproduced", ""]
    for name in names:
        module = importlib.import_module(EXPERIMENTS[name])
        progress(f"[{name}] starting")
        lines += module.run(outdir, quick, progress)
        lines.append("")
    summary = "\n".join(lines)
    (outdir / "summary.md").write_text(summary)
    return summary
