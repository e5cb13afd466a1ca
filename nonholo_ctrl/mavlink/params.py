"""The simulated rover's parameters: autopilot names, defaults and units, readable and settable over MAVLink.

ArduPilot names and defaults are those of Rover (``libraries/AR_WPNav/AR_WPNav.cpp``: WP_SPEED 2 m/s, WP_RADIUS
2 m; ``libraries/APM_Control/AR_AttitudeControl.cpp``: ATC_STR_RAT_MAX 120 deg/s, ATC_STR_ANG_P 2.0,
ATC_TURN_MAX_G 0.6 g; ``Rover/Parameters.cpp``: GUID_TIMEOUT 3 s). PX4 names are those of the rover modules
(RO_SPEED_LIM, RO_YAW_RATE_LIM, our defaults) and the commander's offboard-loss timeout COM_OF_LOSS_T (1 s).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

#: Standard gravity (m/s^2), the unit of ATC_TURN_MAX_G.
GRAVITY = 9.80665


@dataclass(frozen=True)
class RoverParam:
    """One autopilot parameter.

    Parameters
    ----------
    name : str
        Its wire name (PARAM_VALUE.param_id).
    default : float
        Its default, in ``unit``.
    unit : str
        Its unit.
    description : str
        What it means.
    low : float, default 0.0
        The smallest value PARAM_SET accepts.
    high : float, default inf
        The largest value PARAM_SET accepts.
    """

    name: str
    default: float
    unit: str
    description: str
    low: float = 0.0
    high: float = math.inf


ARDUPILOT_PARAMS: tuple[RoverParam, ...] = (
    RoverParam("WP_SPEED", 2.0, "m/s", "speed limit of GUIDED velocity setpoints, thrust scale of SET_ATTITUDE_TARGET"),
    RoverParam("WP_RADIUS", 2.0, "m", "a position target counts as reached within this distance"),
    RoverParam("ATC_STR_RAT_MAX", 120.0, "deg/s", "turn-rate limit (0: no limit)"),
    RoverParam("ATC_STR_ANG_P", 2.0, "1/s", "heading error to turn rate gain", 0.0, 10.0),
    RoverParam("ATC_TURN_MAX_G", 0.6, "g", "lateral-acceleration limit |v omega| (0: no limit)", 0.0, 10.0),
    RoverParam("GUID_TIMEOUT", 3.0, "s", "GUIDED stops this long after the last velocity/turn-rate target", 0.1),
)

PX4_PARAMS: tuple[RoverParam, ...] = (
    RoverParam("RO_SPEED_LIM", 2.0, "m/s", "speed limit of offboard velocity setpoints"),
    RoverParam("RO_YAW_RATE_LIM", 120.0, "deg/s", "turn-rate limit (0: no limit)"),
    RoverParam("RO_YAW_P", 2.0, "1/s", "heading error to turn rate gain", 0.0, 10.0),
    RoverParam("COM_OF_LOSS_T", 1.0, "s", "OFFBOARD is left this long after the last setpoint", 0.0, 60.0),
)


class ParamStore:
    """Name -> value for one autopilot's parameter table, in a fixed order (the PARAM_VALUE indices).

    Parameters
    ----------
    table : tuple of RoverParam
        The parameters, in PARAM_VALUE index order.
    overrides : dict of str to float, optional
        Values replacing the defaults.

    Raises
    ------
    ValueError
        For an unknown override or a value outside its bounds.
    """

    def __init__(self, table: tuple[RoverParam, ...], overrides: dict[str, float] | None = None):
        self._table = {p.name: p for p in table}
        self._order = [p.name for p in table]
        self._values = {p.name: float(p.default) for p in table}
        for name, value in (overrides or {}).items():
            self.set(name, value)

    def __contains__(self, name: object) -> bool:
        return name in self._values

    def __len__(self) -> int:
        return len(self._order)

    def __iter__(self) -> Iterator[str]:
        return iter(self._order)

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def index(self, name: str) -> int:
        """Position of ``name`` in the table (PARAM_VALUE.param_index)."""
        return self._order.index(name)

    def name_at(self, index: int) -> str | None:
        """Name at ``index`` or None when out of range."""
        return self._order[index] if 0 <= index < len(self._order) else None

    def set(self, name: str, value: float) -> float:
        """Set a parameter, refusing unknown names and values outside its bounds; return the stored value."""
        if name not in self._table:
            raise ValueError(f"parameter must be one of {self._order}, got {name!r}")
        spec = self._table[name]
        value = float(value)
        if not math.isfinite(value) or not spec.low <= value <= spec.high:
            raise ValueError(f"{name} must be in [{spec.low}, {spec.high}] {spec.unit}, got {value!r}")
        self._values[name] = value
        return value


def read_param_file(path: str | Path) -> dict[str, float]:
    """The parameters of a parameter file (``NAME VALUE`` or ``NAME,VALUE`` per line, ``#`` comments).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    dict of str to float
        NAME -> value.

    Raises
    ------
    ValueError
        If the file cannot be read or a line is not NAME VALUE (naming the line).
    """
    try:
        lines = Path(path).read_text().splitlines()
    except OSError as exc:
        raise ValueError(f"parameter file {str(path)!r} cannot be read: {exc.strerror}") from exc
    out: dict[str, float] = {}
    for number, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].replace(",", " ").split()
        if not text:
            continue
        try:
            if len(text) != 2:
                raise ValueError
            value = float(text[1])
        except ValueError:
            raise ValueError(f"parameter file {str(path)!r} line {number} must be NAME VALUE, got {line!r}") from None
        out[text[0]] = value
    return out


def table_names(autopilot: str) -> tuple[str, ...]:
    """Names of the parameters the simulator models for an autopilot.

    Parameters
    ----------
    autopilot : {"ardupilot", "px4"}
        The personality.

    Returns
    -------
    tuple of str
        In table order.

    Raises
    ------
    ValueError
        For another autopilot.
    """
    table = {"ardupilot": ARDUPILOT_PARAMS, "px4": PX4_PARAMS}.get(autopilot)
    if table is None:
        raise ValueError(f"autopilot must be 'ardupilot' or 'px4', got {autopilot!r}")
    return tuple(p.name for p in table)
