"""``nonholo-ctrl fmu export NAME -o FILE.fmu [--fmi 2|3] [--dt S] [--param k=3 ...]`` and
``nonholo-ctrl fmu export-system --law circle [--plant unicycle] -o loop.ssp [--start x,y,theta] [--param ...]``
and ``nonholo-ctrl fmu export-diagram MODULE:FUNCTION -o F.fmu [--fmi 2|3] [--param block.name=value]`` (the
function returns a python-control diagram; MODULE is a dotted module name or a file ``path.py``).

Exit status: 0 written; 2 for bad input (one line on stderr naming the option: ``-o`` under a regular file, onto
a directory or into a place that cannot be written, ``--dt`` below 1e-6 s, a bad ``--param``) and for a machine
without a C compiler; 1 when the compiler fails on the generated C (a defect of ours: its messages follow).
"""

from __future__ import annotations

import argparse
import inspect
import logging
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import control as ct

import numpy as np

from nonholo_ctrl.cli import params as cli_params
from nonholo_ctrl.cli.common import CommandError, numbers
from nonholo_ctrl.description import Param

logger = logging.getLogger(__name__)


def check_output(text: str) -> Path:
    """Check the ``-o`` path before anything is built (nothing is created here).

    Parameters
    ----------
    text : str
        The ``-o`` argument.

    Returns
    -------
    Path
        The path.

    Raises
    ------
    ValueError
        Naming ``-o``, when it cannot be written: an existing directory, a path under a regular file, a folder this
        process may not write.
    """
    path = Path(text)
    if path.is_dir():
        raise ValueError(f"-o {text}: is an existing directory; give the file to write, e.g. {path / 'name.fmu'}")
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise ValueError(f"-o {text}: {folder} is a regular file, not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"-o {text}: the folder {folder} is not writable (read-only or no permission)")
    return path


def _dt(text: str) -> float:
    """``--dt``: a float of at least DT_MIN (argparse's one-line error otherwise)."""
    from nonholo_ctrl.fmi.exporter import check_dt

    try:
        return check_dt(float(text), "--dt")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc) if "--dt" in str(exc) else f"not a number: {text!r}") from None


def _run(command: str, output: str, write) -> int:
    """Run ``write(path)`` for ``-o output``: print the path (0); one line and 2 for a missing compiler or an
    unwritable ``-o``, 1 when compiling fails."""
    from nonholo_ctrl.cmodel.compiler import NoCompilerError

    path = check_output(output)
    try:
        written = write(path)
    except NoCompilerError as exc:
        logger.error("nonholo-ctrl %s: %s", command, exc)
        return 2
    except RuntimeError as exc:  # the compiler failed: one line, then its messages
        logger.error("nonholo-ctrl %s: %s", command, exc)
        return 1
    except OSError as exc:
        logger.error("nonholo-ctrl %s: -o %s: cannot write it: %s", command, output, exc.strerror or exc)
        return 2
    print(written)
    return 0


def export_params(name: str, items: list[str]) -> dict[str, Any]:
    """The ``--param`` items of ``fmu export NAME`` in the grammar of :mod:`nonholo_ctrl.cli.params`: the
    parameters of law or plant ``name``'s table, and for a plant also ``<state>_start``, its initial state (one
    number per state of the plant built from the structural parameters given).

    Parameters
    ----------
    name : str
        A law or plant of the registry.
    items : list of str
        The ``--param`` values.

    Returns
    -------
    dict of str to object
        NAME -> value, for the names given.

    Raises
    ------
    CommandError
        One line naming ``--param`` (see :func:`nonholo_ctrl.cli.params.parse_params`).
    """
    from nonholo_ctrl.registry import LAWS, PLANTS

    if name in LAWS:
        return cli_params.parse_params(items, LAWS[name].params, name)
    spec = PLANTS[name]
    starts = [item for item in items if cli_params.item_name(item) not in spec.params
              and cli_params.item_name(item).endswith("_start")]
    params = cli_params.parse_params([item for item in items if item not in starts], spec.params, name)
    try:
        plant = spec.build(**{k: v for k, v in params.items() if k in spec.structural()})
    except (TypeError, ValueError) as exc:
        raise CommandError(f"{cli_params.OPTION}: {exc}") from None
    table = {f"{s}_start": Param(f"{s}_start", None, "", f"the initial {s} (an FMU parameter)")
             for s in plant.state_names}
    params.update(cli_params.parse_params(starts, table, f"the {name} FMU"))
    return params


def _export(args: argparse.Namespace) -> int:
    from nonholo_ctrl.fmi.exporter import export

    params = export_params(args.name, args.param)
    return _run("fmu export", args.output,
                lambda path: export(args.name, path, fmi_version=args.fmi, dt=args.dt, **params))


def _reference(names, option: str):
    """An argparse type: a registry name among ``names`` or a ``.fmu`` file."""
    def check(text: str) -> str:
        if text in names or text.lower().endswith(".fmu"):
            return text
        raise argparse.ArgumentTypeError(f"{text!r} is neither one of {', '.join(sorted(names))} nor a .fmu file")
    check.__name__ = option
    return check


def _named_numbers(items: list[str], owner: str) -> dict[str, float]:
    """``--param NAME=VALUE`` items of an FMU file or a diagram (no parameter table here: the exporter checks the
    names against the FMU's or the diagram's tunable parameters): each VALUE one finite number, by the grammar of
    :mod:`nonholo_ctrl.cli.params`."""
    out: dict[str, float] = {}
    for item in items:
        name = cli_params.item_name(item)
        if "=" not in item or not name:
            raise CommandError(f"{cli_params.OPTION}: expected NAME=VALUE, got {item!r}")
        if name in out:
            raise CommandError(f"{cli_params.OPTION}: {name}: given twice")
        row = Param(name, 0.0, "", f"a parameter of {owner}")
        out[name] = float(cli_params.parse_value(row, item.partition("=")[2]))
    return out


def _export_system(args: argparse.Namespace) -> int:
    from nonholo_ctrl.fmi.ssp import export_system
    from nonholo_ctrl.registry import law_spec

    if args.law.lower().endswith(".fmu"):
        params = _named_numbers(args.param, f"the FMU {args.law}")
    else:
        params = cli_params.parse_params(args.param, law_spec(args.law).params, args.law)
    start = None if args.start is None else np.atleast_1d(numbers(args.start, "--start")).tolist()
    return _run("fmu export-system", args.output,
                lambda path: export_system(args.law, args.plant, path, start=start, dt=args.dt,
                                           fmi_version=args.fmi, stop_time=args.stop_time, **params))


def load_diagram(target: str) -> ct.InputOutputSystem:
    """The diagram ``MODULE:FUNCTION()`` returns; MODULE is dotted identifiers (imported) or a ``.py`` file.

    Parameters
    ----------
    target : str
        ``package.module:function`` or ``path/to/file.py:function``.

    Returns
    -------
    control.InputOutputSystem
        What the function returned.

    Raises
    ------
    ValueError
        One line: a malformed target (checked before anything is imported), a module or file that cannot be
        loaded, no such function, or a result that is not a python-control system.
    """
    import importlib
    import importlib.util
    import re
    import sys

    import control as ct

    module_text, sep, func = target.rpartition(":")
    ident = r"[A-Za-z_]\w*"
    if not sep or not re.fullmatch(ident, func):
        raise ValueError(f"export-diagram: {target!r} is not MODULE:FUNCTION (FUNCTION a Python identifier)")
    if module_text.endswith(".py"):
        file = Path(module_text)
        if not file.is_file():
            raise ValueError(f"export-diagram: {module_text}: no such file")
        spec = importlib.util.spec_from_file_location(f"_nonholo_diagram_{file.stem}", file)
        if spec is None or spec.loader is None:  # pragma: no cover - a .py file always has a loader
            raise ValueError(f"export-diagram: {module_text}: cannot be loaded")
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses and pickling look the module up
        spec.loader.exec_module(module)
    elif re.fullmatch(rf"{ident}(\.{ident})*", module_text):
        try:
            module = importlib.import_module(module_text)
        except ImportError as exc:
            raise ValueError(f"export-diagram: cannot import {module_text!r}: {exc}") from None
    else:
        raise ValueError(f"export-diagram: {module_text!r} is neither a dotted module name nor a .py file")
    fn = getattr(module, func, None)
    if not callable(fn):
        raise ValueError(f"export-diagram: {module_text} has no function {func!r}")
    try:
        system = fn()
    except Exception as exc:  # the user's function: its failure in one line
        raise ValueError(f"export-diagram: {target}() failed: {type(exc).__name__}: {exc}") from None
    if not isinstance(system, ct.InputOutputSystem):
        raise ValueError(f"export-diagram: {target}() returned a {type(system).__name__}, not a python-control "
                         "system")
    return system


def _export_diagram(args: argparse.Namespace) -> int:
    from nonholo_ctrl.fmi.diagram_fmu import export_diagram

    system = load_diagram(args.target)
    values = _named_numbers(args.param, f"the diagram of {args.target}")
    return _run("fmu export-diagram", args.output,
                lambda path: export_diagram(system, path, fmi_version=args.fmi, values=values))


def add_subcommands(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``fmu export`` on the ``nonholo-ctrl`` sub-parsers.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``nonholo-ctrl``.
    """
    from nonholo_ctrl.cmodel._models import exportable
    from nonholo_ctrl.fmi.ssp import export_system

    laws, plants = exportable()

    fmu = subparsers.add_parser("fmu", help="standalone FMUs (FMI 2.0 / 3.0 Co-Simulation) of laws and plants")
    sub = fmu.add_subparsers(dest="fmu_command", required=True)
    exp = sub.add_parser("export", help="compile one law or plant into an FMU (needs gcc)")
    exp.add_argument("name", choices=laws + plants, help="law or plant")
    exp.add_argument("-o", "--output", required=True, help="the .fmu file to write")
    exp.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    exp.add_argument("--dt", type=_dt, default=None,
                     help="sample time = defaultExperiment stepSize (s); default: the registry's period of the law")
    exp.add_argument(cli_params.OPTION, action="append", default=[], metavar="NAME=VALUE",
                     help=f"{cli_params.HELP}; a plant's initial state as <state>_start, e.g. k=3, goal=1,0,0, "
                     "x_start=0.5")
    exp.set_defaults(func=_export)
    ssp = sub.add_parser("export-system", help="an SSP archive of a law FMU driving a plant FMU (libcosim, fmpy)")
    ssp.add_argument("--law", required=True, type=_reference(laws, "--law"),
                     help=f"the controller: a law ({', '.join(sorted(laws))}) or an FMU file (e.g. a diagram's)")
    ssp.add_argument("--plant", default=None, type=_reference(plants, "--plant"),
                     help="the plant: a registry plant or an FMU file (default: the law's)")
    ssp.add_argument("-o", "--output", required=True, help="the .ssp file to write")
    ssp.add_argument("--start", default=None, metavar="X,Y,THETA", help="the plant's initial state (comma list)")
    ssp.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of both FMUs (default 2)")
    ssp.add_argument("--dt", type=_dt, default=None, help="step of both FMUs and the master (default: the law's)")
    stop_time = inspect.signature(export_system).parameters["stop_time"].default
    ssp.add_argument("--stop-time", type=float, default=stop_time,
                     help=f"the default experiment's stop time (s, default {stop_time:g})")
    ssp.add_argument(cli_params.OPTION, action="append", default=[], metavar="NAME=VALUE",
                     help=f"{cli_params.HELP} (the law's)")
    ssp.set_defaults(func=_export_system)
    dia = sub.add_parser("export-diagram", help="compile a python-control diagram of our blocks, LTI and expression "
                                                "blocks into one FMU (needs gcc)")
    dia.add_argument("target", metavar="MODULE:FUNCTION",
                     help="a function returning the diagram: package.module:function or path/file.py:function")
    dia.add_argument("-o", "--output", required=True, help="the .fmu file to write")
    dia.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    dia.add_argument(cli_params.OPTION, action="append", default=[], metavar="BLOCK.NAME=VALUE",
                     help="start value of a tunable parameter or state start (repeatable), e.g. law.k=3")
    dia.set_defaults(func=_export_diagram)
