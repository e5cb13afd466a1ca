"""``nonholo-ctrl simulate``: one run of any registered law on its plant, generated from the registry.

    nonholo-ctrl simulate --law circle --start -0.05,1,1.5708 --t-final 10 --csv out.csv --plot out.png
    nonholo-ctrl simulate --law chained --param n=5 --start 0,-0.1,0.1,1,0 --t-final 60
    nonholo-ctrl simulate --list

Parameters are given as ``--param name=value`` in the grammar of every command (:mod:`nonholo_ctrl.cli.params`):
numbers, ``a,b,c`` for vectors, ``x,y,theta;x,y,theta`` for point lists (path points), an expression in t for the
chained and trailer laws' ``f``. Structural parameters that are required and not given take the registry's example.
Every ``--start`` value must be finite and within +-1e6 (MAX_START, in the state's unit: m, rad). The ``--csv``
and ``--plot`` paths are checked before the run: their folder must exist and take a new file.
"""

from __future__ import annotations

import argparse
import inspect
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from nonholo_ctrl.cli import params as cli_params
from nonholo_ctrl.cli.common import CommandError, check_output, numbers
from nonholo_ctrl.geometry import wrap_angle
from nonholo_ctrl.models.integrators import METHODS
from nonholo_ctrl.native import BACKENDS, KernelError, NoCompilerError
from nonholo_ctrl.protocol import HasReference
from nonholo_ctrl.registry import LAWS, PLANTS, law_spec, plant_for
from nonholo_ctrl.simulate import SimulationResult, simulate

if TYPE_CHECKING:
    from nonholo_ctrl.protocol import Controller, Plant

#: The command line's state range: every --start value is finite and at most this in size (m, rad).
MAX_START = 1e6
#: The defaults of :func:`nonholo_ctrl.simulate.simulate` (--method, --record-every), not restated here.
DEFAULTS = {name: q.default for name, q in inspect.signature(simulate).parameters.items()}


def check_plot_format(path: Path) -> None:
    """Check that matplotlib can write a file's format (taken from its suffix).

    Parameters
    ----------
    path : Path
        The --plot file.

    Raises
    ------
    CommandError
        Naming --plot and the supported formats otherwise.
    """
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    if path.suffix and path.suffix[1:].lower() not in formats:
        raise CommandError(f"--plot {path}: format {path.suffix[1:]!r} is not supported; use one of "
                           f"{', '.join(sorted(formats))}")


def check_start(text: str, plant: Plant) -> np.ndarray:
    """The --start values checked against the plant.

    Parameters
    ----------
    text : str
        Comma-separated numbers.
    plant : Plant
        The plant.

    Returns
    -------
    ndarray, shape (n_states,)
        The start, in the plant's state units.

    Raises
    ------
    CommandError
        Unless there are as many numbers as the plant has states, each finite and within +-MAX_START.
    """
    start = np.atleast_1d(numbers(text, "--start")).reshape(-1)
    if start.size != plant.n_states:
        raise CommandError(f"--start {text}: {type(plant).__name__} takes {plant.n_states} numbers "
                           f"{','.join(plant.state_names)}, got {start.size}")
    bad = np.flatnonzero(~(np.abs(start) <= MAX_START))  # NaN fails the comparison too
    if bad.size:
        i = int(bad[0])
        raise CommandError(f"--start {text}: {plant.state_names[i]} = {start[i]:g} is outside the accepted range "
                           f"[-{MAX_START:g}, {MAX_START:g}]")
    return start


def describe_registry() -> str:
    """The registry as text: every law and plant with its parameters (default, unit, range, kind).

    Returns
    -------
    str
        The text ``nonholo-ctrl simulate --list`` prints.
    """
    lines = []
    for title, table in (("Laws", LAWS), ("Plants", PLANTS)):
        lines.append(f"{title}:")
        for spec in table.values():
            # a LawSpec in the "Laws" table (mypy sees the union of both tables' specs)
            extra = f"  [drives {', '.join(spec.plants)}; dt {spec.dt:g} s]" if title == "Laws" else ""  # type: ignore[union-attr]
            lines.append(f"  {spec.name}: {spec.summary}{extra}")
            for p in spec.params.values():
                default = "required" if p.required else repr(p.default)
                if p.required and p.name in spec.example:
                    default += f" (example {spec.example[p.name]!r})"
                unit = f" [{p.unit}]" if p.unit else ""
                lines.append(f"      {p.name} = {default}{unit}  {p.kind}, {p.describe_bounds()}: {p.description}")
    return "\n".join(lines)


def final_error(result: SimulationResult, law: Controller) -> str:
    """The summary of a run's final error.

    Parameters
    ----------
    result : SimulationResult
        The run.
    law : Controller
        Its law.

    Returns
    -------
    str
        Position (m) and heading (rad) errors to the law's goal, or the final state's norm.
    """
    q = result.final()
    if isinstance(law, HasReference):
        goal = np.asarray(law.reference(result.controller_states[-1]))
        pos = float(np.hypot(q[0] - goal[0], q[1] - goal[1]))
        head = float(np.max(np.abs(wrap_angle(q[2:len(law.measurement_names)] - goal[2]))))
        where = f"to ({', '.join(f'{v:g}' for v in goal)})"
        return f"final position error {pos:.3e} m, heading error {head:.3e} rad {where}"
    return f"final state norm {float(np.linalg.norm(q)):.3e}"


def write_csv(path: Path, result: SimulationResult, plant: Plant, law: Controller) -> None:
    """Write time, states and inputs, one row per recorded sample.

    Parameters
    ----------
    path : Path
        The CSV file.
    result : SimulationResult
        The run.
    plant : Plant
        Its plant (the state names).
    law : Controller
        Its law (the command names).
    """
    header = ["time", *plant.state_names, *law.command_names]
    data = np.column_stack([result.time, result.states, result.inputs])
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt="%.17g")


def write_plot(path: Path, result: SimulationResult, plant: Plant, law: Controller, title: str) -> None:
    """Draw the path in the plane (cart-like plants) or the states over time, and the inputs over time.

    Parameters
    ----------
    path : Path
        The figure file (its format from the suffix).
    result : SimulationResult
        The run.
    plant : Plant
        Its plant.
    law : Controller
        Its law.
    title : str
        The figure's title.
    """
    from nonholo_ctrl import plots

    fig, axes = plots.new_figure(1, 2, width=11.0, height=4.5)
    if tuple(plant.state_names[:2]) == ("x", "y"):
        plots.plot_path(axes[0], result.states, label="path")
        axes[0].set_xlabel("x [m]")
        axes[0].set_ylabel("y [m]")
    else:
        for i, n in enumerate(plant.state_names):
            plots.plot_time(axes[0], result.time, result.states[:, i], "state", label=n)
        axes[0].set_xlabel("t [s]")
        axes[0].legend(fontsize=8)
    for i, n in enumerate(law.command_names):
        plots.plot_time(axes[1], result.time[:-1], result.inputs[:-1, i], "input", label=n, drawstyle="steps-post")
    axes[1].set_xlabel("t [s]")
    axes[1].legend(fontsize=8)
    fig.suptitle(title)
    plots.save(fig, path.parent, path.name)


def run(args: argparse.Namespace) -> int:
    """Execute ``nonholo-ctrl simulate`` for parsed arguments.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status (0).

    Raises
    ------
    CommandError
        On a bad command-line value (one line, exit status 2).
    """
    if args.list:
        print(describe_registry())
        return 0
    if args.law is None:
        raise CommandError("--law is required (see --list for the registered laws)")
    try:
        spec = law_spec(args.law)
    except ValueError as exc:
        raise CommandError(f"--law: {exc}") from None
    outputs = {option: check_output(text, option) for option, text in (("--csv", args.csv), ("--plot", args.plot))
               if text}
    if "--plot" in outputs:
        check_plot_format(outputs["--plot"])
    params = cli_params.parse_params(args.param, spec.params, spec.name)
    if args.goal is not None:
        if not spec.has_goal:
            raise CommandError(f"--goal: law {spec.name!r} takes no goal")
        params["goal"] = tuple(numbers(args.goal, "--goal").reshape(-1).tolist())
    try:
        law = spec.build(**params)
    except (TypeError, ValueError) as exc:
        raise CommandError(f"--param: {exc}") from None
    try:
        plant = plant_for(law, args.plant)
    except ValueError as exc:
        raise CommandError(f"--plant: {exc}") from None
    if args.start is None:
        raise CommandError(f"--start is required: {plant.n_states} numbers {','.join(plant.state_names)}")
    start = check_start(args.start, plant)
    dt = spec.dt if args.dt is None else args.dt
    try:
        result = simulate(plant, law, start, args.t_final, dt, method=args.method, noise=args.noise, seed=args.seed,
                          record_every=args.record_every, backend=args.backend)
    except (TypeError, ValueError, FloatingPointError, NoCompilerError, KernelError) as exc:
        raise CommandError(str(exc)) from None
    title = (f"{spec.name} on {type(plant).__name__} from ({', '.join(f'{v:g}' for v in start)}), "
             f"{args.method}, dt = {dt:g} s{', C backend' if result.info.get('backend') == 'c' else ''}")
    writers = {"--csv": lambda path: write_csv(path, result, plant, law),
               "--plot": lambda path: write_plot(path, result, plant, law, title)}
    for option, path in outputs.items():
        try:
            writers[option](path)
        except OSError as exc:  # a full disk, or the folder changed during the run
            raise CommandError(f"{option} {path}: cannot write: {exc.strerror or exc}") from None
    print(f"{title}: t = {result.time[-1]:g} s, {final_error(result, law)}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction[Any]) -> None:
    """Register ``simulate`` on the CLI's subparsers.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The sub-parsers of ``nonholo-ctrl``.
    """
    p = sub.add_parser("simulate", help="one run of any registered law on its plant (see --list)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--list", action="store_true", help="print the registered laws and plants with their parameters")
    p.add_argument("--law", help="registry name of the law (circle, path_follower, chained, trailer, ...)")
    p.add_argument("--plant", help="registry name of the plant (default: the law's first)")
    p.add_argument("--start", help="initial plant state, comma-separated (x,y,theta for a cart); each value "
                                   f"finite and within +-{MAX_START:g}")
    p.add_argument("--goal", help="goal x,y,theta for laws with a goal")
    p.add_argument(cli_params.OPTION, action="append", default=[], metavar="NAME=VALUE", help=cli_params.HELP)
    p.add_argument("--t-final", type=float, default=20.0, help="horizon in seconds (default 20)")
    p.add_argument("--dt", type=float, help="sampling period in seconds (default: the law's, see --list)")
    p.add_argument("--method", choices=tuple(METHODS), default=DEFAULTS["method"],
                   help=f"integration method (default {DEFAULTS['method']})")
    p.add_argument("--noise", type=float, help="standard deviation of the measurement noise")
    p.add_argument("--seed", type=int, help="seed of the measurement noise")
    p.add_argument("--record-every", type=int, default=DEFAULTS["record_every"],
                   help=f"keep every r-th sample (default {DEFAULTS['record_every']})")
    p.add_argument("--backend", choices=BACKENDS, default=DEFAULTS["backend"],
                   help="numpy (default), c (the native kernel: method exact, a C compiler) or auto (c where it can "
                        "run, else numpy)")
    p.add_argument("--csv", help="write time, states and inputs to this CSV file")
    p.add_argument("--plot", help="write a figure (PNG) of the run")
    p.set_defaults(func=run)

