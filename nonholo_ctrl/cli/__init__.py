"""Command line: ``nonholo-ctrl demo`` (thesis experiments), ``simulate`` (one run of any registered law),
``bench`` (benchmarks), ``campaign`` (Monte-Carlo studies on Dask), ``fmu export``, ``sim-rover`` (the simulated
MAVLink rover), ``drive`` (the MAVLink bridge) and ``plot-log`` (a drive's figure). Every error is reported as one
line on stderr with exit status 2."""

from __future__ import annotations

import argparse
import logging
import re
import sys
import time
from pathlib import Path
from typing import NoReturn

from nonholo_ctrl.cli import fmu as fmi_cli
from nonholo_ctrl.cli import sim_rover as mavlink_cli

logger = logging.getLogger("nonholo_ctrl")


def _progress(start: float):
    """A progress reporter: one line per step with the time since ``start`` and the previous step's duration."""
    last = [start]

    def report(msg: str) -> None:
        now = time.perf_counter()
        took = f" (previous step {now - last[0]:.1f} s)" if last[0] != start else ""
        last[0] = now
        print(f"[{now - start:7.1f} s] {msg}{took}", file=sys.stderr, flush=True)

    return report


def _progress_done(start: float) -> str:
    """``(in N s)``: the total time since ``start``."""
    return f"(in {time.perf_counter() - start:.1f} s)"


def _demo(args: argparse.Namespace) -> int:
    from nonholo_ctrl.experiments import run_all

    out = Path(args.outdir)
    start = time.perf_counter()
    summary = run_all(out, quick=args.quick, progress=_progress(start), only=args.only)
    print(summary)
    report = _progress_done(start)
    print(f"\nFigures and summary.md written to {out.resolve()} {report}", file=sys.stderr)
    return 0


def _bench(args: argparse.Namespace) -> int:
    from nonholo_ctrl.bench import run_benchmark

    out = Path(args.outdir)
    table = run_benchmark(args.name, out, quick=args.quick, progress=_progress(time.perf_counter()))
    print(table)
    return 0


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage block) and exit status 2."""

    def error(self, message: str) -> NoReturn:
        """Print ``<prog>: error: <message>`` and exit 2."""
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nonholo-ctrl`` (every sub-command registered).

    Returns
    -------
    argparse.ArgumentParser
        The parser (its errors are one line and exit status 2).
    """
    from nonholo_ctrl import __version__
    from nonholo_ctrl.bench import BENCHMARKS
    from nonholo_ctrl.cli import campaign as campaign_cli
    from nonholo_ctrl.cli import drive as cli_drive
    from nonholo_ctrl.cli import simulate as cli_simulate

    parser = OneLineParser(prog="nonholo-ctrl", description=__doc__)
    parser.add_argument("--version", action="version", version=f"nonholo-ctrl {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    cli_simulate.add_subcommands(sub)
    demo = sub.add_parser("demo", help="reproduce the thesis's experiments: figures (PNG) and a markdown summary")
    demo.add_argument("outdir", nargs="?", default="nonholo-out", help="output folder (default ./nonholo-out)")
    demo.add_argument("--quick", action="store_true", help="short horizons (smoke test)")
    demo.add_argument("--only", nargs="+", metavar="NAME", help="run only these experiments (e.g. chapter3)")
    demo.set_defaults(func=_demo)
    bench = sub.add_parser("bench", help="benchmarks: tables (markdown + CSV)")
    bench.add_argument("name", choices=list(BENCHMARKS), help="which benchmark")
    bench.add_argument("outdir", nargs="?", default="bench-out", help="output folder (default ./bench-out)")
    bench.add_argument("--quick", action="store_true", help="short horizon (smoke test)")
    bench.set_defaults(func=_bench)
    fmi_cli.add_subcommands(sub)
    campaign_cli.add_subcommands(sub)
    mavlink_cli.add_subcommands(sub)
    cli_drive.add_subcommands(sub)
    return parser


_NEGATIVE_VALUE = re.compile(r"^-[0-9.]")


def attach_negative_values(argv: list[str]) -> list[str]:
    """Join a value starting with '-' to its option, which argparse would otherwise read as an option:
    ``--start -0.05,1,0`` -> ``--start=-0.05,1,0``.

    Parameters
    ----------
    argv : list of str
        The command-line arguments.

    Returns
    -------
    list of str
        The arguments with negative numeric values attached.
    """
    out: list[str] = []
    for item in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE_VALUE.match(item):
            out[-1] = f"{out[-1]}={item}"
        else:
            out.append(item)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``nonholo-ctrl`` console script.

    Parameters
    ----------
    argv : list of str, optional
        The arguments; None (the default): ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: 0 on success, 2 for a bad command-line value (one line), others as the sub-command says.
    """
    parser = build_parser()
    args = parser.parse_args(attach_negative_values(sys.argv[1:] if argv is None else list(argv)))
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        return args.func(args)
    except ValueError as exc:
        parser.error(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
