"""The bridge's options, once: name, default, unit, help and range of each. :class:`~nonholo_ctrl.mavlink.bridge.Bridge`
takes its keyword options from :data:`BRIDGE_OPTIONS` (defaults and checks) and ``nonholo-ctrl drive`` generates its
command-line options from the same table (:func:`add_arguments`), so no default is written twice.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from nonholo_ctrl.mavlink.safety import DEFAULT_MAX_SPEED, DEFAULT_MAX_TURN_RATE
from nonholo_ctrl.mavlink.vehicles import PROFILES
from nonholo_ctrl.native import BACKENDS

__all__ = ["BRIDGE_OPTIONS", "ON_EXIT", "BridgeOptions", "Option", "add_arguments", "default_text", "help_text",
           "option_flag"]

#: What the bridge does after its own faults: HOLD, or zero setpoints only.
ON_EXIT = ("hold", "none")


@dataclass(frozen=True)
class Option:
    """One option: its name (the keyword; the flag is ``--`` + name with dashes), default, unit, help and range.

    Parameters
    ----------
    name : str
        The keyword argument of :class:`~nonholo_ctrl.mavlink.bridge.Bridge`.
    kind : type
        float, int, str or bool (a bool is a flag that defaults to False).
    default : object
        The default (None: not given).
    unit : str
        Its unit ("" for none), shown in the help.
    help : str
        What it does.
    choices : tuple of str, default ()
        The allowed values of a str option.
    minimum : float, optional
        The smallest value allowed; None: any positive finite number (for a float), none (for an int).
    maximum : float, optional
        The largest value allowed.
    metavar : str, optional
        The placeholder in ``--help``.
    """

    name: str
    kind: type
    default: Any
    unit: str
    help: str
    choices: tuple[str, ...] = ()
    minimum: float | None = None
    maximum: float | None = None
    metavar: str | None = None

    def check(self, value: Any) -> Any:
        """``value`` if allowed (None for an option without default), else ValueError naming the option.

        Parameters
        ----------
        value : object
            A candidate value.

        Returns
        -------
        object
            ``value`` (a float option's int as float).
        """
        if value is None and self.default is None:
            return None
        if self.choices:
            if value not in self.choices:
                raise ValueError(f"{self.name} must be one of {list(self.choices)}, got {value!r}")
            return value
        if self.kind is bool:
            return bool(value)
        if self.kind is int:
            if not (isinstance(value, int) and not isinstance(value, bool)) or not (
                    (self.minimum is None or value >= self.minimum)
                    and (self.maximum is None or value <= self.maximum)):
                raise ValueError(f"{self.name} must be an integer in {self.minimum:g}..{self.maximum:g}, "
                                 f"got {value!r}")
            return value
        if not (isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
                and value > 0):
            raise ValueError(f"{self.name} must be a positive number, got {value!r}")
        return float(value)


BRIDGE_OPTIONS: tuple[Option, ...] = (
    Option("rate", float, 50.0, "Hz", "control rate: the law is sampled with dt = 1 / rate"),
    Option("autopilot", str, "ardupilot", "", "the vehicle's autopilot: GUIDED (ArduPilot) or OFFBOARD (PX4)",
           choices=tuple(PROFILES)),
    Option("max_speed", float, DEFAULT_MAX_SPEED, "m/s", "|v| limit besides the vehicle's WP_SPEED / RO_SPEED_LIM; "
           "the limit when the vehicle's is unknown (0, negative, NaN or absurd)", metavar="V"),
    Option("max_turn_rate", float, DEFAULT_MAX_TURN_RATE, "rad/s", "|omega| limit besides the vehicle's "
           "ATC_STR_RAT_MAX / RO_YAW_RATE_LIM; the limit when the vehicle's is unknown", metavar="W"),
    Option("position_tolerance", float, 0.02, "m", "the goal counts as reached within this distance"),
    Option("heading_tolerance", float, 0.02, "rad", "and within this heading error"),
    Option("stale_after", float, 0.5, "s", "the oldest pose a setpoint may be computed from"),
    Option("heartbeat_timeout", float, 3.0, "s", "vehicle silence that stops the drive"),
    Option("timeout", float, 10.0, "s", "limit of each start-up step (heartbeat, parameters, a confirming "
           "HEARTBEAT)"),
    Option("max_duration", float, 600.0, "s", "give up (a failure) when the goal is not reached by then"),
    Option("command_period", float, 1.0, "s", "COMMAND_LONG retransmitted after this, with confirmation + 1"),
    Option("command_tries", int, 5, "", "COMMAND_LONG sent at most this many times", minimum=1, maximum=20),
    Option("on_exit", str, "hold", "", "after the bridge's own faults (stale pose, lost heartbeat, a fault, "
           "--max-duration, --exclusive, a signal): zero setpoints then HOLD, or zero setpoints only",
           choices=ON_EXIT),
    Option("target_system", int, None, "", "the vehicle's system id (default: the only rover heard; two heard "
           "is an error)", minimum=1, maximum=255, metavar="N"),
    Option("target_component", int, None, "", "the vehicle's component id (default 1)", minimum=1, maximum=255,
           metavar="N"),
    Option("exclusive", bool, False, "", "stop safely when someone else commands the vehicle (default: warn "
           "once)"),
    Option("predict", bool, False, "", "sample the law on the pose predicted one period ahead (the unicycle's "
           "exact step under the last command sent), compensating a vehicle that applies a setpoint at its next "
           "loop tick"),
    Option("backend", str, "auto", "", "the law's step: its FMU model's C through ctypes (c), the numpy law "
           "(numpy), or C where a C compiler is found and numpy otherwise, said in one line (auto)",
           choices=BACKENDS),
)


@dataclass(frozen=True)
class BridgeOptions:
    """The values of :data:`BRIDGE_OPTIONS` for one bridge (see each option's help); build it with
    :meth:`from_values`, which fills the defaults and checks every value.

    Parameters
    ----------
    rate, max_speed, max_turn_rate, position_tolerance, heading_tolerance : float
        As in :data:`BRIDGE_OPTIONS`.
    stale_after, heartbeat_timeout, timeout, max_duration, command_period : float
        As in :data:`BRIDGE_OPTIONS`.
    autopilot, on_exit, backend : str
        As in :data:`BRIDGE_OPTIONS`.
    command_tries : int
        As in :data:`BRIDGE_OPTIONS`.
    target_system, target_component : int or None
        As in :data:`BRIDGE_OPTIONS`.
    exclusive, predict : bool
        As in :data:`BRIDGE_OPTIONS`.
    """

    rate: float
    autopilot: str
    max_speed: float
    max_turn_rate: float
    position_tolerance: float
    heading_tolerance: float
    stale_after: float
    heartbeat_timeout: float
    timeout: float
    max_duration: float
    command_period: float
    command_tries: int
    on_exit: str
    target_system: int | None
    target_component: int | None
    exclusive: bool
    predict: bool
    backend: str

    @classmethod
    def from_values(cls, **values: Any) -> BridgeOptions:
        """The options with ``values`` given (by keyword) and the table's defaults for the others.

        Parameters
        ----------
        **values
            Option values by name; an unknown name is a TypeError, a bad value a ValueError naming it.

        Returns
        -------
        BridgeOptions
            The checked options.
        """
        unknown = set(values) - {o.name for o in BRIDGE_OPTIONS}
        if unknown:
            raise TypeError(f"unknown bridge option(s): {', '.join(sorted(unknown))}")
        return cls(**{o.name: o.check(values.get(o.name, o.default)) for o in BRIDGE_OPTIONS})


def option_flag(name: str) -> str:
    """The command-line flag of an option name: ``--`` + the name with dashes.

    Parameters
    ----------
    name : str
        The option's name ("max_speed").

    Returns
    -------
    str
        Its flag ("--max-speed").
    """
    return "--" + name.replace("_", "-")


def help_text(option: Option) -> str:
    """An option's ``--help`` line: its help, then (unit, default).

    Parameters
    ----------
    option : Option
        The option.

    Returns
    -------
    str
        The help text.
    """
    if option.kind is bool:
        return option.help
    shown = option.default if not isinstance(option.default, float | tuple) else default_text(option.default)
    default = "" if option.default is None else f"default {shown}"
    inside = ", ".join(part for part in (option.unit, default) if part)
    return f"{option.help} ({inside})" if inside else option.help


def default_text(value: float | tuple) -> str:
    """A float or a tuple of floats as a command line writes it ("0.5", "59.9139,10.7522,20").

    Parameters
    ----------
    value : float or tuple of float
        The value.

    Returns
    -------
    str
        Its text (``%g`` each, comma-separated).
    """
    return ",".join(f"{v:g}" for v in value) if isinstance(value, tuple) else f"{value:g}"


def add_arguments(parser: argparse.ArgumentParser, options: Iterable[Option] = BRIDGE_OPTIONS) -> None:
    """Add one command-line option per table entry: its flag, type, default, choices and help (unit, default).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The parser (``nonholo-ctrl drive``'s).
    options : iterable of Option, default BRIDGE_OPTIONS
        The table.
    """
    for o in options:
        if o.kind is bool:
            parser.add_argument(option_flag(o.name), action="store_true", help=help_text(o))
        elif o.choices:
            parser.add_argument(option_flag(o.name), choices=list(o.choices), default=o.default, help=help_text(o))
        else:
            parser.add_argument(option_flag(o.name), type=o.kind, default=o.default, metavar=o.metavar,
                                help=help_text(o))
