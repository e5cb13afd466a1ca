"""``nonholo-ctrl campaign SPEC.toml -o DIR [--scheduler URL]``: run a campaign with a progress bar, then print
the summary table and write the figures.

Exit status: 0 done; 2 bad input (spec, options, a size limit); 3 the folder refused (another campaign's results,
in use by another run, or --no-overwrite); 4 some tasks failed on every retry (the others finished); 5 a file
could not be written (full disk, unwritable folder; finished tasks kept); 6 the scheduler was not reached;
128 + the signal number when interrupted (130 Ctrl-C, 143 SIGTERM)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from nonholo_ctrl.native import BACKENDS


class ProgressBar:
    """A one-line text progress bar (tasks done / total, rate, ETA), redrawn in place; called as ``progress(done,
    total)`` by :func:`~nonholo_ctrl.campaign.runner.run_campaign`.

    Parameters
    ----------
    stream : text stream, optional
        Where to draw; None (the default): ``sys.stderr`` as it is when the bar is made, not when this module was
        imported.
    width : int, default 30
        The bar's width, characters.
    """

    def __init__(self, stream: TextIO | None = None, width: int = 30) -> None:
        self.stream, self.width = sys.stderr if stream is None else stream, width
        self.start: float | None = None
        self.first = 0
        self.clock: tuple[float, int] | None = None  # (time, done) at the first task finished in this run
        self.open = False  # a line drawn and not yet ended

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
        self.open = True
        if done >= total:
            self.end()
        self.stream.flush()

    def end(self) -> None:
        """End the bar's line (if one is drawn), so that what follows starts on a line of its own."""
        if self.open:
            self.stream.write("\n")
            self.stream.flush()
            self.open = False


#: Exit codes of ``nonholo-ctrl campaign`` (also in the README's campaign section).
EXIT_OK, EXIT_BAD_INPUT, EXIT_FOLDER, EXIT_TASKS_FAILED, EXIT_WRITE, EXIT_SCHEDULER = 0, 2, 3, 4, 5, 6


def _positive(kind: type, what: str):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not (0 < value < float("inf")):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
        return value
    return parse


def _campaign(args: argparse.Namespace) -> int:
    import logging

    from nonholo_ctrl.campaign.definition import load_spec, validate
    from nonholo_ctrl.campaign.errors import FolderError, Interrupted, SchedulerError, SpecError, WriteError
    from nonholo_ctrl.campaign.figures import write_figures
    from nonholo_ctrl.campaign.runner import run_campaign

    bar = ProgressBar()

    def fail(code: int, message: str) -> int:
        bar.end()
        print(f"nonholo-ctrl campaign: {message}", file=sys.stderr)
        return code

    try:
        spec = load_spec(args.spec)
        if args.backend is not None:  # the option overrides the spec's backend (and is validated with it)
            spec = validate(dataclasses.replace(spec, backend=args.backend))
    except SpecError as exc:
        return fail(EXIT_BAD_INPUT, f"bad spec {args.spec}: {exc}")
    out = Path(args.output)
    import distributed  # noqa: F401  (its import sets its loggers' levels; override after it)

    logging.getLogger("distributed").setLevel(logging.WARNING)

    def end_bar(record: logging.LogRecord) -> bool:  # a log line during the run starts on a line of its own
        bar.end()
        return True

    handlers = logging.getLogger().handlers
    for handler in handlers:
        handler.addFilter(end_bar)
    kept = f"; every task written before is kept in {out}"
    try:
        result = run_campaign(spec, out, scheduler=args.scheduler, n_workers=args.workers, progress=bar,
                              force=args.force, no_overwrite=args.no_overwrite, dashboard=args.dashboard,
                              scheduler_timeout=args.scheduler_timeout)
    except SpecError as exc:
        return fail(EXIT_BAD_INPUT, str(exc))
    except FolderError as exc:
        return fail(EXIT_FOLDER, f"-o {out}: {exc}")
    except WriteError as exc:
        return fail(EXIT_WRITE, f"{exc}{kept}")
    except SchedulerError as exc:
        return fail(EXIT_SCHEDULER, f"--scheduler: {exc} (--scheduler-timeout {args.scheduler_timeout:g})")
    except ValueError as exc:  # the one left: a --scheduler that is not an address
        return fail(EXIT_BAD_INPUT, str(exc))
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else 2
        bar.end()
        print(f"interrupted: finished tasks are kept in {out}; rerun the same command to resume", file=sys.stderr)
        return 128 + signum
    finally:
        for handler in handlers:
            handler.removeFilter(end_bar)
    try:
        figures = write_figures(spec, result.results, result.summary, out) if result.results is not None else []
    except WriteError as exc:
        return fail(EXIT_WRITE, f"{exc}{kept} (the summary too)")
    print(result.markdown())
    damaged = f", {result.damaged} task files could not be reused and were recomputed" if result.damaged else ""
    print(f"\n{result.computed} tasks computed, {result.skipped} already written{damaged}; results in "
          f"{out.resolve()} (tasks/*.parquet, summary.parquet, summary.md, failures.parquet"
          f"{''.join(', ' + p.name for p in figures)})", file=sys.stderr)
    if result.failed:
        return fail(EXIT_TASKS_FAILED, f"{result.failed} of {result.computed} tasks failed on every retry "
                                       f"(listed under the table and in failures.parquet); the others finished")
    return EXIT_OK


def add_subcommands(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``campaign`` on the ``nonholo-ctrl`` sub-parsers.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``nonholo-ctrl`` (``parser.add_subparsers()``).
    """
    p = subparsers.add_parser("campaign", help="Monte-Carlo campaign on Dask: a law over a parameter grid x starts",
                              description=__doc__)
    p.add_argument("spec", help="the campaign spec (TOML)")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="result folder; rerunning into it resumes (reuses the task files made by this spec)")
    p.add_argument("--backend", choices=BACKENDS, default=None,
                   help="the simulate backend of every task, overriding the spec's `backend` (c: the native kernels, "
                        "method exact, built once per worker machine)")
    p.add_argument("--scheduler", metavar="URL", default=None,
                   help="a running Dask scheduler (tcp://HOST:8786), or 'serial' for no Dask; default: a "
                        "LocalCluster on 127.0.0.1 with this machine's cores, started and closed by the run")
    p.add_argument("--scheduler-timeout", type=_positive(float, "a positive number of seconds"), default=10.0,
                   metavar="S", help="seconds to reach --scheduler before giving up (default 10)")
    p.add_argument("--workers", type=_positive(int, "a positive integer"), default=None, metavar="N",
                   help="worker processes of the default LocalCluster (default: the number of cores)")
    p.add_argument("--dashboard", action="store_true",
                   help="start the LocalCluster's Dask dashboard (on 127.0.0.1; needs bokeh)")
    p.add_argument("--force", action="store_true",
                   help="take over a folder holding another campaign's results (they are recomputed)")
    p.add_argument("--no-overwrite", action="store_true",
                   help="refuse, naming it, instead of recomputing a task file that cannot be reused")
    p.set_defaults(func=_campaign)
