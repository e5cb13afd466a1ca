"""``nonholo-ctrl sim-rover``: run the simulated MAVLink rover on a pymavlink connection (UDP, TCP, serial)."""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Mapping
from contextlib import ExitStack
from typing import TYPE_CHECKING, Any

from nonholo_ctrl.cli.params import parse_params
from nonholo_ctrl.description import Param, param_table

if TYPE_CHECKING:
    from nonholo_ctrl.mavlink.sim_rover import SimRover

logger = logging.getLogger(__name__)


def _floats(text: str, n: int, name: str) -> tuple[float, ...]:
    """Parse ``n`` comma-separated finite numbers of option ``name``."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} must be {n} comma-separated numbers, got {text!r}")
    return values


def _number(text: str, name: str, positive: bool = False) -> float:
    """Parse a finite number >= 0 (> 0 with ``positive``) of option ``name``."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        raise ValueError(f"{name} must be a {'positive' if positive else 'non-negative'} number, got {text!r}")
    return value


def rover_params(autopilot: str) -> Mapping[str, Param]:
    """The table ``sim-rover --param`` is read by: the simulated rover's parameters for ``autopilot``
    (:mod:`nonholo_ctrl.mavlink.params`: wire name, default, unit, description and the bounds PARAM_SET accepts)
    as :class:`~nonholo_ctrl.description.Param` rows.

    Parameters
    ----------
    autopilot : str
        "ardupilot" or "px4" (the ``--autopilot`` choices).

    Returns
    -------
    Mapping of str to Param
        Wire name -> parameter, in PARAM_VALUE index order.
    """
    from nonholo_ctrl.mavlink.params import ARDUPILOT_PARAMS, PX4_PARAMS, table_names

    rows = {p.name: p for p in (*ARDUPILOT_PARAMS, *PX4_PARAMS)}
    return param_table(*(Param(p.name, p.default, p.unit, p.description, closed=True,
                               bounds=(p.low, None if math.isinf(p.high) else p.high))
                         for p in (rows[name] for name in table_names(autopilot))))


#: Where sim-rover listens unless told otherwise: loopback only.
DEFAULT_LISTEN = "udpin:127.0.0.1:14550"
_NETWORK_KINDS = ("udpin", "udpout", "udp", "udpbcast", "tcpin", "tcp")


def _check_listen(url: str) -> None:
    """A network URL's port must be an integer in [0, 65535] (a serial device or file passes through)."""
    kind, sep, rest = url.partition(":")
    if not sep or kind not in _NETWORK_KINDS:
        return
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or int(port) > 65535:
        raise ValueError(f"--listen must be {kind}:HOST:PORT with PORT in 0..65535, got {url!r}")


def build_rover(args: argparse.Namespace) -> SimRover:
    """The simulated rover the parsed ``sim-rover`` options describe.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``nonholo-ctrl sim-rover`` options.

    Returns
    -------
    SimRover
        The rover, its link open (not yet running).

    Raises
    ------
    ValueError
        On a bad value (naming the option), or a ``--listen`` address that cannot be opened.
    """
    from nonholo_ctrl.fmi.plant import FmuPlant
    from nonholo_ctrl.mavlink.link import read_signing_key
    from nonholo_ctrl.mavlink.params import read_param_file, table_names
    from nonholo_ctrl.mavlink.sim_rover import SimRover

    _check_listen(args.listen)
    start = _floats(args.start, 3, "--start")
    home = _floats(args.home, 3, "--home")
    noise = _number(args.noise, "--noise")
    latency = _number(args.latency, "--latency")
    rate = _number(args.rate, "--rate", positive=True)
    key = read_signing_key(args.signing_key) if args.signing_key else None
    params: dict[str, float] = {}
    if args.param_file:
        known = table_names(args.autopilot)
        from_file = read_param_file(args.param_file)
        params = {name: value for name, value in from_file.items() if name in known}
        logger.info("%s: %d of %d parameters modelled here: %s", args.param_file, len(params), len(from_file),
                    ", ".join(f"{k}={v:g}" for k, v in params.items()))
    params.update(parse_params(args.param, rover_params(args.autopilot), f"the {args.autopilot} rover"))
    with ExitStack() as owned:  # an FMU plant is closed here unless the rover takes it (it closes it on stop)
        plant: str | FmuPlant = args.plant
        if args.plant_fmu:
            plant = fmu_plant = owned.enter_context(FmuPlant(args.plant_fmu))
            if abs(fmu_plant.dt * rate - 1.0) > 1e-9:
                raise ValueError(f"--plant-fmu {args.plant_fmu}: the FMU steps by {fmu_plant.dt:g} s, --rate {rate:g} "
                                 f"needs {1.0 / rate:g} s (export it with --dt {1.0 / rate:g})")
        try:
            rover = SimRover(args.listen, plant=plant, start=start, autopilot=args.autopilot, noise=noise,
                             latency=latency, rate=rate, signing_key=key, home=home, params=params, seed=args.seed)
        except (OSError, OverflowError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            raise ValueError(f"--listen {args.listen!r} cannot be opened: {reason}") from exc
        owned.pop_all()
        return rover


def _sim_rover(args: argparse.Namespace) -> int:
    try:
        duration = None if args.duration is None else _number(args.duration, "--duration", positive=True)
        rover = build_rover(args)
    except (ValueError, TypeError) as exc:
        print(f"nonholo-ctrl sim-rover: error: {exc}", file=sys.stderr)
        return 2
    where = rover.address
    url = args.listen if where is None else f"{args.listen.split(':')[0]}:{where[0]}:{where[1]}"
    physics = f"plant FMU {args.plant_fmu}" if args.plant_fmu else args.plant
    verb = "listening on" if where is not None else "on"
    print(f"sim-rover {verb} {url} ({args.autopilot}, {physics}, {rover.rate:g} Hz)", flush=True)
    try:
        rover.run(until=duration)
    except KeyboardInterrupt:
        pass
    finally:
        rover.stop()
    return 0


def add_subcommands(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Register ``sim-rover`` on the ``nonholo-ctrl`` sub-command parsers.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The sub-parsers of ``nonholo-ctrl``.
    """
    from nonholo_ctrl.mavlink.options import default_text, help_text, option_flag
    from nonholo_ctrl.mavlink.sim_rover import ROVER_OPTIONS

    p = subparsers.add_parser("sim-rover", help="simulated MAVLink 2 ground rover (ArduPilot GUIDED / PX4 OFFBOARD)",
                              description=__doc__)
    p.add_argument("--listen", default=DEFAULT_LISTEN, metavar="URL",
                   help=f"pymavlink connection string (default {DEFAULT_LISTEN}, loopback only): "
                   "udpin:127.0.0.1:0 (an OS-assigned port), tcpin:127.0.0.1:5760, udpout:127.0.0.1:14550, "
                   "/dev/ttyUSB0,57600; give another host's or 0.0.0.0 to listen beyond this machine")
    for o in ROVER_OPTIONS:  # the rover's own table: plant, start, autopilot, noise, latency, rate, home, seed
        if o.choices:
            p.add_argument(option_flag(o.name), choices=list(o.choices), default=o.default, help=help_text(o))
        elif o.kind is int:
            p.add_argument(option_flag(o.name), type=int, default=o.default, help=help_text(o))
        else:  # numbers and tuples as text, parsed (and blamed on the option) by build_rover
            p.add_argument(option_flag(o.name), default=default_text(o.default), metavar=o.metavar, help=help_text(o))
    p.add_argument("--plant-fmu", metavar="FILE", help="physics: a cart plant FMU (inputs v, omega; outputs x, y, "
                   "theta; e.g. nonholo-ctrl fmu export unicycle -o cart.fmu --dt 0.02), stepped at 1 / --rate")
    p.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key (32 bytes or 64 hex characters); "
                   "unsigned packets are then rejected")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="parameter override, e.g. WP_SPEED=1.5 (repeatable)")
    p.add_argument("--param-file", metavar="FILE", help="parameter file (hil/*.param): the names modelled here are "
                   "applied, the others skipped")
    p.add_argument("--duration", metavar="S", help="stop after S seconds of simulated time (default: run until ^C)")
    p.set_defaults(func=_sim_rover)
