"""Descriptions of laws and plants: parameters, signals and sizes, written once and read by every adapter.

Each law or plant module declares its parameters as a :class:`Param` table next to the class; the class takes its
keyword defaults from that table (``Defaults``), and a :class:`LawSpec` / :class:`PlantSpec` after the class ties
the table to the class, its signals and its sizes. :mod:`nonholo_ctrl.registry` collects the specs; the
python-control blocks, the command line, the FMU exporter, the MAVLink bridge and the campaigns read them there.

A law or plant with a C kernel (``nonholo_ctrl/cmodel/c/models/<name>.c``) also describes what that kernel needs:
its spec's ``c_model(instance)`` returns a :class:`CModel` (the signals it reads, writes and keeps as state, with units
and descriptions of this law; the C constants it shares with the Python code; the per-instance tables; the C
functions generated from its sympy programs). The FMU exporter and the native kernels build everything else
(``config.h``, the XML, the parameter checks) from the ``Param`` table and that description.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from nonholo_ctrl._validation import _real

TUNABLE = "tunable"
STRUCTURAL = "structural"


@dataclass(frozen=True)
class Param:
    """One constructor parameter of a law or plant (a row of the ``Param`` tables the docs render per law).

    Parameters
    ----------
    name : str
        The constructor keyword.
    default : object
        The default (None allowed: e.g. no dwell times); unused when ``required``.
    unit : str
        The unit ("m", "rad", "1/s", ...; "" for none).
    description : str
        What it means.
    kind : {"tunable", "structural"}, default "tunable"
        "tunable": a gain or goal that may change between runs or at run time (an FMU parameter); "structural": fixes
        sizes or generated code (n, lengths, path points), fixed when a block or an FMU is built.
    bounds : tuple of (float or None), default (None, None)
        (lo, hi), None for unbounded.
    closed : bool, default False
        Whether the bounds themselves are allowed.
    integer : bool, default False
        Whether the value is an integer.
    shape : tuple, default ()
        () for a number, (m,) for a fixed-size vector such as a goal, ("n",) for a vector whose size is structural.
    choices : tuple, default ()
        The admissible values, if a choice.
    required : bool, default False
        No default (structural data such as path points or trailer lengths).
    text : bool, default False
        The value may be written as text on the command line (an expression such as the chained law's f).

    Raises
    ------
    ValueError
        For another ``kind``.
    """

    name: str
    default: object
    unit: str
    description: str
    kind: str = TUNABLE
    bounds: tuple[float | None, float | None] = (None, None)
    closed: bool = False
    integer: bool = False
    shape: tuple = ()
    choices: tuple = ()
    required: bool = False
    text: bool = False

    def __post_init__(self) -> None:
        if self.kind not in (TUNABLE, STRUCTURAL):
            raise ValueError(f"kind must be {TUNABLE!r} or {STRUCTURAL!r}, got {self.kind!r}")

    def admits(self, value: float) -> bool:
        """Whether a number lies within the bounds (the bounds themselves only where ``closed``).

        Parameters
        ----------
        value : float
            The number.

        Returns
        -------
        bool
            True inside the bounds.
        """
        lo, hi = self.bounds
        below = lo is not None and (value < lo if self.closed else value <= lo)
        above = hi is not None and (value > hi if self.closed else value >= hi)
        return not (below or above)

    def check(self, value: object) -> float:
        """A number given for this parameter, checked against this row: what a constructor keeps.

        Parameters
        ----------
        value : object
            The value given (a real number; an integral one where ``integer``).

        Returns
        -------
        float
            ``value`` as a float, or as an int where ``integer``.

        Raises
        ------
        ValueError
            Naming the parameter and its bounds, for a bool, a string or another non-number, NaN, an infinity, a
            non-integer where ``integer``, or a number outside the bounds.
        """
        bounds = self.describe_bounds()
        what = ("a finite number" if bounds == "any" else bounds) + (" and an integer" if self.integer else "")
        x = _real(value, self.name, f"a number {what}" if bounds != "any" else what)
        if not (math.isfinite(x) and self.admits(x) and (not self.integer or x.is_integer())):
            raise ValueError(f"{self.name} must be {what}, got {value!r}")
        return int(x) if self.integer else x

    def check_integer(self, value: object) -> int:
        """:meth:`check` for a row with ``integer``: the count a constructor keeps.

        Parameters
        ----------
        value : object
            The value given (an integral number).

        Returns
        -------
        int
            ``value`` as an int.

        Raises
        ------
        ValueError
            As :meth:`check`.
        """
        return int(self.check(value))

    def describe_bounds(self) -> str:
        """The admissible range in words, e.g. '> 0' or '[0, inf)'."""
        lo, hi = self.bounds
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if lo is None and hi is None:
            return "any"
        if hi is None:
            return f"{'>=' if self.closed else '>'} {lo:g}"
        if lo is None:
            return f"{'<=' if self.closed else '<'} {hi:g}"
        return f"{'[' if self.closed else '('}{lo:g}, {hi:g}{']' if self.closed else ')'}"


@dataclass(frozen=True)
class Signal:
    """A named measurement, command or state with its unit.

    Parameters
    ----------
    name : str
        The signal's name ("x", "theta", "v", ...).
    unit : str
        Its unit ("m", "rad", "m/s", ...).
    description : str
        What it is.
    """

    name: str
    unit: str
    description: str


def param_table(*params: Param) -> Mapping[str, Param]:
    """A read-only name -> Param mapping, in declaration order.

    Parameters
    ----------
    *params : Param
        The parameters.

    Returns
    -------
    Mapping of str to Param
        A read-only mapping (``types.MappingProxyType``).
    """
    return MappingProxyType({p.name: p for p in params})


class Defaults:
    """Attribute access to the defaults of a parameter table: ``D = Defaults(PARAMS); def f(k=D.k)``.

    Parameters
    ----------
    table : Mapping of str to Param
        The parameter table.
    """

    def __init__(self, table: Mapping[str, Param]):
        self._table = table

    def __getattr__(self, name: str):
        try:
            return self._table[name].default
        except KeyError:
            raise AttributeError(name) from None


def names(signals: Iterable[Signal]) -> tuple[str, ...]:
    """The names of a sequence of signals.

    Parameters
    ----------
    signals : iterable of Signal
        The signals.

    Returns
    -------
    tuple of str
        Their names, in order.
    """
    return tuple(s.name for s in signals)


@dataclass(frozen=True)
class Constant:
    """A constant the Python law and its C kernel share, written into the kernel's ``config.h`` as ``#define NAME
    value`` (a number) or ``static const double NAME[] = {...}`` (an array; ``int`` for an integer array).

    Parameters
    ----------
    name : str
        The C name (an identifier, upper case by convention: ``K_FLOOR``).
    value : object
        A number, a bool or an array of numbers.
    description : str, default ""
        What it is (written as a comment).
    """

    name: str
    value: object
    description: str = ""


@dataclass(frozen=True)
class CFunction:
    """A C function generated at export from a straight-line program of the law (its sympy derivation printed by
    :meth:`nonholo_ctrl.straight_line.Program.c_function`), written into the kernel's ``generated.h``.

    Parameters
    ----------
    name : str
        The C function's name (``chained_gamma``).
    program : object
        A :class:`nonholo_ctrl.straight_line.Program`.
    arrays : Mapping of str to int
        Its array arguments, in order, and how many of the program's arguments each holds.
    out : str
        The name of the output array argument.
    comment : str, default ""
        One line on what it computes (written above it).
    """

    name: str
    program: Any
    arrays: Mapping[str, int]
    out: str
    comment: str = ""

    def c_text(self) -> str:
        """The C text: the comment and the function.

        Returns
        -------
        str
            The function's C.
        """
        body = self.program.c_function(self.name, dict(self.arrays), self.out)
        return f"/* {self.comment} */\n{body}\n" if self.comment else f"{body}\n"


@dataclass(frozen=True)
class CModel:
    """What the C kernel of a law or plant instance needs beyond its ``Param`` table (a spec's ``c_model``).

    The exporter makes FMU parameters of the table's numeric parameters (tunable ones tunable, structural ones
    constants), with their units, descriptions and bounds; it reads each value from the instance's attribute of
    the parameter's name unless ``values`` gives it.

    Parameters
    ----------
    source : str or Path
        The C kernel: a file name under ``nonholo_ctrl/cmodel/c/models``, or the path of a C file elsewhere.
    summary : str
        One line on the model (the FMU's description).
    inputs : tuple of Signal
        What it reads (a law's measurements, a plant's inputs), in order.
    outputs : tuple of Signal
        What it writes (a law's commands, a plant's outputs), in order.
    states : tuple of Signal
        Its state (a law's controller state ``xc``, a plant's state), in the order of ``state_names``; the C
        kernel addresses it through the generated ``XC_<name>`` (law) / ``VR_Q`` (plant) indices.
    constants : tuple of Constant, default ()
        The C constants (shared with the Python code, or per-instance tables such as a path's points).
    values : Mapping of str to object, default {}
        Values of table parameters that the instance does not hold under their names.
    extra : tuple of (Param, object), default ()
        Constants of the FMU that are no numeric parameter of the table (e.g. a choice compiled in), with values.
    functions : tuple of CFunction, default ()
        C functions generated from the law's programs.
    init_free : tuple of str, default ()
        Tunable FMU parameters the outputs never read at initialization.
    unread : Mapping of str to tuple of str, default {}
        output -> tunable FMU parameters that output never reads.
    """

    source: str | Path
    summary: str
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    states: tuple[Signal, ...]
    constants: tuple[Constant, ...] = ()
    values: Mapping[str, object] = field(default_factory=dict)
    extra: tuple[tuple[Param, object], ...] = ()
    functions: tuple[CFunction, ...] = ()
    init_free: tuple[str, ...] = ()
    unread: Mapping[str, tuple[str, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class _Spec:
    """What law and plant specs share: a name, a class, its parameter table, a summary and an example."""

    name: str
    cls: type
    params: Mapping[str, Param]
    summary: str
    #: structural values that make a runnable instance (used by the CLI and the tests where none are given)
    example: Mapping[str, object] = field(default_factory=dict)
    #: ``c_model(instance)``: what its C kernel needs (:class:`CModel`); None without a C kernel
    c_model: Callable[[Any], CModel] | None = None

    def defaults(self) -> dict[str, object]:
        """name -> default of every parameter that is not required."""
        return {n: p.default for n, p in self.params.items() if not p.required}

    def tunable(self) -> tuple[str, ...]:
        """Names of the tunable parameters."""
        return tuple(n for n, p in self.params.items() if p.kind == TUNABLE)

    def structural(self) -> tuple[str, ...]:
        """Names of the structural parameters."""
        return tuple(n for n, p in self.params.items() if p.kind == STRUCTURAL)

    def resolve(self, params: Mapping[str, object]) -> dict[str, object]:
        """``params`` with the example's structural values added where a required one is missing."""
        unknown = sorted(set(params) - set(self.params))
        if unknown:
            raise ValueError(f"{self.name} has no parameter {unknown[0]!r}; its parameters are {list(self.params)}")
        out = dict(params)
        for n in self.structural():
            if n not in out and self.params[n].required and n in self.example:
                out[n] = self.example[n]
        return out

    def build(self, **params):
        """An instance from ``params`` (defaults fill the rest, the example fills missing structural data)."""
        return self.cls(**self.resolve(params))


@dataclass(frozen=True)
class LawSpec(_Spec):
    """A law's registry entry: its parameters, the plants it drives and its default sampling period.

    Names and sizes of signals are read from an instance (``measurement_names``, ``command_names``, ``state_names``),
    which takes them from :mod:`nonholo_ctrl.signals`; :meth:`sizes` builds one from structural parameters.

    Parameters
    ----------
    name : str
        The registry name.
    cls : type
        The law's class.
    params : Mapping of str to Param
        Its parameter table.
    summary : str
        One line on the law.
    example : Mapping of str to object, default {}
        Structural values that make a runnable instance (used by the CLI and the tests where none are given).
    c_model : callable, optional
        ``c_model(law)``: the :class:`CModel` of an instance (its FMU and native kernel); None without a C kernel.
    plants : tuple of str, default ()
        The registered plants the law drives, the first being its default.
    plant_params : callable, default ``lambda law: {}``
        ``plant_params(law)``: that plant's structural parameters for a law instance (e.g. the trailer lengths).
    dt : float, default 0.005
        The default sampling period, s.
    has_goal : bool, default False
        Whether the law takes a goal configuration.
    """

    plants: tuple[str, ...] = ()
    plant_params: Callable[[Any], dict[str, Any]] = field(default=lambda law: {})
    dt: float = 0.005
    has_goal: bool = False

    def sizes(self, **structural: Any) -> dict[str, int]:
        """n_states, n_inputs and n_measurements for the given structural parameters."""
        law = self.build(**structural)
        return {"n_states": law.n_states, "n_inputs": law.n_inputs, "n_measurements": law.n_measurements}


@dataclass(frozen=True)
class PlantSpec(_Spec):
    """A plant's registry entry: its parameters (names and sizes are read from an instance, see :class:`LawSpec`).

    Parameters
    ----------
    name : str
        The registry name.
    cls : type
        The plant's class.
    params : Mapping of str to Param
        Its parameter table.
    summary : str
        One line on the plant.
    example : Mapping of str to object, default {}
        Structural values that make a runnable instance.
    c_model : callable, optional
        ``c_model(plant)``: the :class:`CModel` of an instance; None without a C kernel.
    """

    def sizes(self, **structural: Any) -> dict[str, int]:
        """n_states, n_inputs and n_outputs for the given structural parameters."""
        plant = self.build(**structural)
        return {"n_states": plant.n_states, "n_inputs": plant.n_inputs, "n_outputs": len(plant.output_names)}
