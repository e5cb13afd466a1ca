"""``nonholo-ctrl drive`` (the MAVLink bridge: a law drives a rover) and ``nonholo-ctrl plot-log`` (its figure).

    nonholo-ctrl drive --connect udpout:127.0.0.1:14550 --law circle --goal 0,0,0 --param k=3 --log drive-out
    nonholo-ctrl drive --connect udpin:127.0.0.1:14551 --reeds-shepp 0,0.5,0 --turning-radius 0.5
    nonholo-ctrl drive --dry-run --start 0,1,0 --goal 0,0,0      # against the simulated rover, in this process
    nonholo-ctrl plot-log drive-out

Once the vehicle is in GUIDED / OFFBOARD every way out is a safe stop: zero setpoints, then HOLD (retried until
the vehicle's HEARTBEAT shows it; after the bridge's own faults only with --on-exit hold), except when a pilot
took over (the vehicle left the mode or was disarmed by someone else): then nothing more is sent. Every error is
one line on stderr. Exit status:
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from nonholo_ctrl.cli.common import CommandError, numbers
from nonholo_ctrl.cli.params import parse_params
from nonholo_ctrl.laws.bounds import BoundedController
from nonholo_ctrl.protocol import Law
from nonholo_ctrl.registry import law_spec

logger = logging.getLogger(__name__)

#: Cart laws the bridge can run (their first plant is the unicycle: they measure (x, y, theta), command (v, omega)).
PATH_LAW = "path_follower"


def _pose(text: str, what: str) -> tuple[float, float, float]:
    value = np.atleast_1d(numbers(text, what))
    if value.shape != (3,):
        raise CommandError(f"{what}: expected x,y,theta, got {text!r}")
    return tuple(float(v) for v in value)  # type: ignore[return-value]  # the shape (3,) is checked above


def _positive(value: float | None, what: str) -> float | None:
    if value is not None and not (np.isfinite(value) and value > 0):
        raise CommandError(f"{what} must be a positive number, got {value!r}")
    return value


def read_path_file(path: str) -> dict:
    """A path file: JSON {"points": [[x, y, theta], ...], "speeds": [...], "tolerances": [...]}.

    Parameters
    ----------
    path : str
        The JSON file (``--path FILE``).

    Returns
    -------
    dict of str to ndarray
        "points" (N, 3) in (m, m, rad), "speeds" (m/s) and "tolerances" (m), as float arrays
        (:class:`~nonholo_ctrl.cli.common.CommandError` naming ``--path`` when unreadable).
    """
    try:
        data = json.loads(Path(path).read_text())
        return {k: np.asarray(data[k], dtype=float) for k in ("points", "speeds", "tolerances")}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CommandError(f"--path {path}: expected JSON with points, speeds and tolerances ({exc})") from None


def law_factory(args: argparse.Namespace, meta: dict) -> Law | Callable[[Any], Law]:
    """The law of the parsed options, or a callable q0 -> law when it depends on the start (a path planned from
    the vehicle's first pose); it records the law's name and parameters in ``meta`` (written to drive.json, read
    by ``plot-log``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``drive`` options (``--law``, ``--param``, ``--goal``, ``--path``, ``--reeds-shepp``, ...).
    meta : dict
        Filled with the law's name and parameters (``law``, ``law_params``).

    Returns
    -------
    Law or callable
        A law that does not depend on the start, built (and checked) now; else ``build(q0)`` -> the law, q0 =
        (x, y, theta) the vehicle's first pose in (m, m, rad).
    """
    pathy = args.path is not None or args.reeds_shepp is not None
    name = args.law or (PATH_LAW if pathy else "circle")
    if pathy and name != PATH_LAW:
        raise CommandError(f"--path / --reeds-shepp drive the path follower, not --law {name}")
    if args.path is not None and args.reeds_shepp is not None:
        raise CommandError("give --path or --reeds-shepp, not both")
    try:
        spec = law_spec(name)
    except ValueError as exc:
        raise CommandError(f"--law: {exc}") from None
    if "unicycle" not in spec.plants:
        raise CommandError(f"--law {name}: the bridge drives cart laws (on the unicycle), {name} drives "
                           f"{', '.join(spec.plants)}")
    params = parse_params(args.param, spec.params, name)
    if "deadband" in spec.params and "deadband" not in params:
        from nonholo_ctrl.mavlink.bridge import WIRE_DEADBAND

        params["deadband"] = max(float(spec.params["deadband"].default),  # type: ignore[arg-type]  # a float Param
                                 WIRE_DEADBAND)
    if args.goal is not None:
        if not spec.has_goal:
            raise CommandError(f"--goal: law {name!r} takes no goal")
        params["goal"] = _pose(args.goal, "--goal")
    if name == PATH_LAW and not pathy and "points" not in params:
        raise CommandError("the path follower needs --path FILE, --reeds-shepp x,y,theta or --param points=...")
    if args.reeds_shepp is not None:
        rs_goal = _pose(args.reeds_shepp, "--reeds-shepp")
        radius = _positive(args.turning_radius, "--turning-radius")
        if radius is None:
            raise CommandError("--reeds-shepp needs --turning-radius R")
    elif args.path is not None:
        params.update(read_path_file(args.path))

    def build(q0: Any) -> Law:
        p = dict(params)
        if args.reeds_shepp is not None:
            from nonholo_ctrl.paths import reeds_shepp

            planned = reeds_shepp(np.asarray(q0, dtype=float), rs_goal,
                                  radius,  # type: ignore[arg-type]  # not None with --reeds-shepp (checked above)
                                  args.path_speed,
                                  args.path_tolerance)
            p.update(points=planned.points, speeds=planned.speeds, tolerances=planned.tolerances)
        law = spec.build(**p)
        meta["law_params"] = {k: np.asarray(v).tolist() if isinstance(v, np.ndarray | tuple) else v
                              for k, v in p.items()}
        return law

    try:  # a law without a start-dependent path is built (and checked) now
        if args.reeds_shepp is None:
            return build(None)
    except (TypeError, ValueError) as exc:
        raise CommandError(f"--param: {exc}") from None
    return build


def _check_log(folder: str | None) -> None:
    """--log DIR must be a folder we can create and write in (blamed on --log, before anything connects)."""
    if folder is None:
        return
    path = Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".nonholo-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise CommandError(f"--log {folder}: cannot write there ({exc.strerror or exc})") from None


def _start_sim(args: argparse.Namespace):
    from nonholo_ctrl.mavlink.sim_rover import SimRover

    start = _pose(args.start, "--start")
    sim = SimRover("udpin:127.0.0.1:0", start=start, autopilot=args.autopilot, rate=50.0,
                   signing_key=_key(args))
    sim.start()
    return sim, f"udpout:127.0.0.1:{sim.address[1]}"  # type: ignore[index]  # set by start()


def _key(args: argparse.Namespace) -> bytes | None:
    from nonholo_ctrl.mavlink.link import read_signing_key

    return read_signing_key(args.signing_key) if args.signing_key else None


def _check_options(args: argparse.Namespace) -> None:
    """Every option's value, each error naming its option (exit 2 before anything connects)."""
    from nonholo_ctrl.mavlink.link import check_url

    if args.connect is None and not args.dry_run:
        raise CommandError("--connect URL is required (or --dry-run for the simulator in this process)")
    if args.connect is not None and args.dry_run:
        raise CommandError("give --connect URL or --dry-run, not both")
    if args.dry_run and args.start is None:
        raise CommandError("--dry-run needs --start X,Y,THETA: where the simulated rover starts")
    if args.start is not None and not args.dry_run:
        raise CommandError("--start is the --dry-run simulator's start; a real vehicle starts where it is")
    if args.connect is not None:
        try:
            check_url(args.connect)
        except ValueError as exc:
            raise CommandError(f"--connect: {exc}") from None
    from nonholo_ctrl.mavlink.options import BRIDGE_OPTIONS, option_flag

    for o in BRIDGE_OPTIONS:
        value, flag = getattr(args, o.name), option_flag(o.name)
        if o.kind is float:
            _positive(value, flag)
        elif o.kind is int and value is not None and not o.minimum <= value <= o.maximum:
            raise CommandError(f"{flag} must be in {o.minimum:g}..{o.maximum:g}, got {value}")
    for what in ("path_speed", "path_tolerance"):
        _positive(getattr(args, what), "--" + what.replace("_", "-"))
    _check_log(args.log)


def run_drive(args: argparse.Namespace) -> int:
    """Execute ``nonholo-ctrl drive``; the exit status of :data:`nonholo_ctrl.mavlink.safety.EXIT_CODES`.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``drive`` options.

    Returns
    -------
    int
        The exit status: 0 at the goal, a code of ``EXIT_CODES`` on failure, 128 + N after signal N.
    """
    from nonholo_ctrl.mavlink.bridge import Bridge, BridgeError
    from nonholo_ctrl.mavlink.options import BRIDGE_OPTIONS

    _check_options(args)
    logging.getLogger("pymavlink").setLevel(logging.WARNING)  # its per-packet "sig mismatch" lines
    meta: dict = {"command": sys.argv[1:]}
    law = law_factory(args, meta)
    key = _key(args)
    sim = None
    url = args.connect
    if args.dry_run:
        sim, url = _start_sim(args)
    try:
        bridge = Bridge(url, law, log_dir=args.log, signing_key=key, meta=meta,
                        **{o.name: getattr(args, o.name) for o in BRIDGE_OPTIONS})
    except (OSError, ValueError, RuntimeError) as exc:
        if sim is not None:
            sim.stop()
        if isinstance(exc, RuntimeError):  # backend "c": no compiler, or the law's C step failed to build
            raise CommandError(f"--backend {args.backend}: {str(exc).splitlines()[0]}") from None
        raise CommandError(f"--connect {url!r} cannot be opened: {exc}") from None
    previous = {s: signal.signal(s, lambda signum, frame: bridge.request_stop(signal.Signals(signum).name))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        result = bridge.run()
    except BridgeError as exc:
        prefix = f"--signing-key {args.signing_key}: " if exc.cause == "bad_option" and args.signing_key else ""
        print(f"nonholo-ctrl drive: error: {prefix}{exc}", file=sys.stderr, flush=True)
        return exc.code
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if sim is not None:
            sim.stop()
    x, y, th = result.pose
    print(f"drive stopped ({result.reason}) after {result.samples} samples at ({x:.4f}, {y:.4f}, {th:.4f}): "
          f"position error {result.position_error:.3e} m, heading error {result.heading_error:.3e} rad; "
          f"ignored {result.ignored}", flush=True)
    return result.code


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise CommandError(f"{path}: no rows")
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0] if k != "kind"}


def run_plot_log(args: argparse.Namespace) -> int:
    """Execute ``nonholo-ctrl plot-log``: the driven path against ``simulate``'s from the same start, and the
    setpoints over time, as ``drive.png`` in the folder (or ``--out``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``plot-log`` options (``dir``, ``--out``).

    Returns
    -------
    int
        0 (errors raise :class:`~nonholo_ctrl.cli.common.CommandError`).
    """
    from nonholo_ctrl import plots
    from nonholo_ctrl.registry import plant_for
    from nonholo_ctrl.simulate import simulate

    folder = Path(args.dir)
    try:
        meta = json.loads((folder / "drive.json").read_text())
    except (OSError, ValueError) as exc:
        raise CommandError(f"{folder}: no readable drive.json ({exc})") from None
    sp = _read_csv(folder / "setpoints.csv")
    law = law_spec(meta["law"]).build(**meta.get("law_params", {}))
    plant = plant_for(law, "unicycle")
    t = sp["wall_s"] - sp["wall_s"][0]
    q0 = np.array([sp["x"][0], sp["y"][0], sp["theta"][0]])
    horizon = max(float(sp["t"][-1]), 1.0 / meta["rate"])
    limits = [math.inf if x is None else float(x) for x in meta.get("limits", [None, None])]
    if not all(math.isinf(x) for x in limits):  # the vehicle's limits were in force: simulate with them
        law = BoundedController(law, *limits)
    sim = simulate(plant, law, q0, horizon, 1.0 / meta["rate"])
    fig, axes = plots.new_figure(1, 2, width=11.0, height=4.5)
    axes[0].plot(sp["x"], sp["y"], label="driven (poses received)")
    axes[0].plot(sim.states[:, 0], sim.states[:, 1], "--", label=f"simulate, dt = {1.0 / meta['rate']:g} s")
    axes[0].plot([q0[0]], [q0[1]], "o", label="start")
    axes[0].plot([meta["goal"][0]], [meta["goal"][1]], "x", label="goal")
    axes[0].set_xlabel("x (east) [m]")
    axes[0].set_ylabel("y (north) [m]")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].legend(fontsize=8)
    axes[1].step(t, sp["v"], where="post", label="v sent [m/s]")
    axes[1].step(t, sp["omega"], where="post", label="omega sent [rad/s]")
    axes[1].set_xlabel("t (wall clock since the first sample) [s]")
    axes[1].set_ylabel("setpoint [m/s, rad/s]")
    axes[1].legend(fontsize=8)
    fig.suptitle(f"{meta['law']} over MAVLink at {meta['rate']:g} Hz ({meta['autopilot']})")
    out = Path(args.out) if args.out else folder / "drive.png"
    plots.save(fig, out.parent, out.name)
    driven = np.column_stack([sp["x"], sp["y"]])
    dist = np.min(np.linalg.norm(driven[:, None, :] - sim.states[None, :, :2], axis=-1), axis=1)
    bounded = "" if all(math.isinf(x) for x in limits) else (
        f", with the drive's limits |v| <= {limits[0]:g} m/s, |omega| <= {limits[1]:g} rad/s")
    print(f"{out}: {len(t)} samples; driven path within {float(dist.max()):.3e} m of simulate's path{bounded}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register ``drive`` and ``plot-log`` on the CLI's subparsers.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        What ``ArgumentParser.add_subparsers`` returned.
    """
    from nonholo_ctrl.mavlink.options import add_arguments
    from nonholo_ctrl.mavlink.safety import exit_code_table

    p = sub.add_parser("drive", help="the MAVLink bridge: a registered cart law drives an ArduPilot / PX4 rover",
                       description=__doc__ + exit_code_table(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--connect", metavar="URL", help="pymavlink connection: udpout:HOST:PORT, udpin:127.0.0.1:PORT "
                   "(0.0.0.0: every interface), tcp:HOST:PORT, /dev/ttyUSB0,57600")
    p.add_argument("--law", help="registry name of a cart law (default circle; path_follower with --path)")
    p.add_argument("--goal", metavar="X,Y,THETA", help="goal of the law (our frame: x east, y north, theta ccw)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="a law parameter (repeatable)")
    p.add_argument("--path", metavar="FILE", help="follow a path: JSON with points, speeds, tolerances")
    p.add_argument("--reeds-shepp", metavar="X,Y,THETA", help="follow the Reeds-Shepp path from the vehicle's "
                   "first pose to this goal")
    p.add_argument("--turning-radius", type=float, metavar="R", help="turning radius of --reeds-shepp (m)")
    p.add_argument("--path-speed", type=float, default=0.5, help="speed along --reeds-shepp (m/s, default 0.5)")
    p.add_argument("--path-tolerance", type=float, default=0.01, help="segment tolerance eps of --reeds-shepp "
                   "(m, default 0.01)")
    add_arguments(p)  # the bridge's options: nonholo_ctrl.mavlink.options.BRIDGE_OPTIONS
    p.add_argument("--log", metavar="DIR", help="write poses.csv, setpoints.csv, drive.tlog, drive.json here")
    p.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key (32 bytes or 64 hex characters)")
    p.add_argument("--dry-run", action="store_true", help="drive the simulated rover in this process instead")
    p.add_argument("--start", metavar="X,Y,THETA", help="start of the --dry-run simulator (required with it)")
    p.set_defaults(func=run_drive)
    q = sub.add_parser("plot-log", help="figure of a drive: driven vs simulated path, setpoints over time")
    q.add_argument("dir", help="a drive's --log folder")
    q.add_argument("--out", help="PNG to write (default DIR/drive.png)")
    q.set_defaults(func=run_plot_log)
