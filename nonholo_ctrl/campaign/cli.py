"""``nonholo-ctrl campaign SPEC.toml -o DIR [--scheduler URL]``: run a campaign with a progress bar, then print
the summary table and write the figures."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TextIO


class ProgressBar:
    """A one-line text progress bar (tasks done / total, rate, ETA) on a stream (default: ``sys.stderr`` as it is
    when the bar is made, not when this module was imported), redrawn in place."""

    def __init__(self, stream: TextIO | None = None, width: int = 30) -> None:
        self.stream, self.width = sys.stderr if stream is None else stream, width
        self.start: float | None = None
        self.first = 0
        self.clock: tuple[float, int] | None = None  # (time, done) at the first task finished in this run

    def __call__(self, done: int, total: int) -> None:
        """Redraw for ``done`` of ``total`` tasks (the ETA uses the rate since the first task this run finished,
        so the start-up of the cluster does not count)."""
        now = time.perf_counter()
        if self.start is None:
            self.start, self.first = now, done
        elif self.clock is None and done > self.first:
            self.clock = (now, done)
        filled = self.width * done // max(total, 1)
        if done >= total:
            eta = f"done in {now - self.start:.1f} s"
        elif self.clock is not None and done > self.clock[1]:
            eta = f"ETA {(now - self.clock[0]) / (done - self.clock[1]) * (total - done):.0f} s"
        else:
            eta = "ETA --"
        resumed = f" ({self.first} already written)" if self.first else ""
        self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {done}/{total} tasks{resumed}  {eta}  ")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


def _campaign(args: argparse.Namespace) -> int:
    import logging

    from nonholo_ctrl.campaign.figures import write_figures
    from nonholo_ctrl.campaign.runner import run_campaign
    from nonholo_ctrl.campaign.spec import SpecError, load_spec

    try:
        spec = load_spec(args.spec)
    except SpecError as exc:
        print(f"nonholo-ctrl campaign: bad spec {args.spec}: {exc}", file=sys.stderr)
        return 2
    out = Path(args.output)
    import distributed  # noqa: F401  (its import sets its loggers' levels; override after it)

    logging.getLogger("distributed").setLevel(logging.WARNING)
    try:
        result = run_campaign(spec, out, scheduler=args.scheduler, n_workers=args.workers, progress=ProgressBar())
    except SpecError as exc:
        print(f"nonholo-ctrl campaign: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished tasks are kept in {out}; rerun the same command to resume", file=sys.stderr)
        return 130
    figures = write_figures(spec, result.results, result.summary, out)
    print(result.markdown())
    print(f"\n{result.computed} tasks computed, {result.skipped} already written; results in {out.resolve()} "
          f"(tasks/*.parquet, summary.parquet, summary.md, {', '.join(p.name for p in figures)})", file=sys.stderr)
    return 0


def add_subcommands(subparsers) -> None:
    """Register ``campaign`` on the ``nonholo-ctrl`` sub-parsers."""
    p = subparsers.add_parser("campaign", help="Monte-Carlo campaign on Dask: a law over a parameter grid x starts",
                              description=__doc__)
    p.add_argument("spec", help="the campaign spec (TOML)")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="result folder; rerunning into it resumes (skips the tasks already written)")
    p.add_argument("--scheduler", metavar="URL", default=None,
                   help="a running Dask scheduler (tcp://HOST:8786), or 'serial' for no Dask; default: a "
                        "LocalCluster on this machine's cores, started and closed by the run")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the default LocalCluster (default: the number of cores)")
    p.set_defaults(func=_campaign)
