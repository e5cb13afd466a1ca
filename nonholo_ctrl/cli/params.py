"""The one grammar of ``--param NAME=VALUE``, for every command that takes it (``simulate``, ``drive``,
``fmu export``, ``fmu export-system``, ``sim-rover``), read from the :class:`~nonholo_ctrl.description.Param`
table of what the command builds.

The value's form follows the parameter's row (its ``shape``, ``integer``, ``choices``, ``text`` and ``bounds``):

- a number: ``k=3``, ``deadband=1e-6``; an integer where the row says so: ``n=5``;
- a vector: ``goal=1,0,0.5``, ``lengths=1,0.8`` (a row of shape ``(3,)`` takes exactly 3 numbers);
- a point list: ``points=-2,0,0;-1,0,0;0,0,0`` (points separated by ``;``, each of the row's width);
- a choice: ``reverse=reflect``, ``norm=2``;
- an expression in t where the row is text (the chained and trailer laws' ``f``): ``f=sin(t/2)**4``, parsed by
  :func:`nonholo_ctrl.expressions.parse` (never evaluated as Python).

Vectors and point lists may also be written as JSON arrays (``goal=[1,0,0.5]``, ``points=[[0,0,0],[1,0,0]]``).
Every number must be finite and within the row's bounds. A mistake is one line naming ``--param``, the parameter,
what it expects (form, bounds, unit) and what was given, e.g. ``--param: k: expected a number > 0 [1/s], got '-1'``
(exit status 2). Defaults are not restated here: what is not given keeps the table's default.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from typing import Any

from nonholo_ctrl.cli.common import CommandError
from nonholo_ctrl.description import Param

#: The option every command takes its parameters from.
OPTION = "--param"

#: The ``--param`` help of every command (the forms are those of this module).
HELP = ("a parameter NAME=VALUE (repeatable): a number, a vector a,b,c, a point list a,b,c;d,e,f, a choice or an "
        "expression in t, as the parameter's table says")


def item_name(item: str) -> str:
    """The NAME of a ``NAME=VALUE`` item ("" when there is none).

    Parameters
    ----------
    item : str
        One ``--param`` value.

    Returns
    -------
    str
        The name, stripped of spaces.
    """
    name, _, _ = item.partition("=")
    return name.strip()


def expected(param: Param) -> str:
    """What the grammar takes for a parameter, in words: its form, bounds and unit.

    Parameters
    ----------
    param : Param
        The parameter's row.

    Returns
    -------
    str
        E.g. "a number > 0 [1/s]", "3 comma-separated numbers [m, m, rad]", "an integer >= 3".
    """
    if param.choices:
        return "one of " + ", ".join(str(c) for c in param.choices)
    if param.text:
        return "an expression in t"
    shape = param.shape
    if param.integer:
        form = "an integer"
    elif not shape:
        form = "a number"
    elif len(shape) == 1:
        form = f"{shape[0]} comma-separated numbers"
        if isinstance(param.default, int | float):
            form = f"a number or {form}"
    else:
        form = f"a point list of {shape[-1]} numbers per point, the points separated by ';'"
    bounds = param.describe_bounds()
    if bounds != "any":
        bounds = f"in {bounds}" if bounds[0] in "[(" else bounds
        form += f" {bounds}" if not shape else f", each {bounds}"
    return form + (f" [{param.unit}]" if param.unit else "")


def _rows(text: str) -> list[list[float]] | None:
    """The numbers of a value as rows (``a,b;c,d`` or a JSON array), None unless every one is a finite number."""
    text = text.strip()
    if text.startswith("["):
        try:
            data = json.loads(text)
        except ValueError:
            return None
        rows = data if isinstance(data, list) and data and all(isinstance(r, list) for r in data) else [data]
        if not all(isinstance(r, list) and r and all(isinstance(v, int | float) and not isinstance(v, bool)
                                                     for v in r) for r in rows):
            return None
        values = [[float(v) for v in r] for r in rows]
    else:
        try:
            values = [[float(v) for v in row.split(",")] for row in text.split(";")]
        except ValueError:
            return None
    return values if all(math.isfinite(v) for r in values for v in r) else None


def _within(param: Param, value: float) -> bool:
    lo, hi = param.bounds
    if lo is not None and not (value >= lo if param.closed else value > lo):
        return False
    return hi is None or (value <= hi if param.closed else value < hi)


def parse_value(param: Param, text: str) -> Any:
    """A value written on the command line, converted by its parameter's row.

    Parameters
    ----------
    param : Param
        The parameter's row.
    text : str
        The VALUE of ``NAME=VALUE``.

    Returns
    -------
    object
        A float, an int, a choice, a tuple of floats (a vector), a tuple of tuples (a point list) or the
        expression's text.

    Raises
    ------
    CommandError
        One line naming ``--param`` and the parameter, with what it expects, when the value is not of that form.
    """
    fail = CommandError(f"{OPTION}: {param.name}: expected {expected(param)}, got {text!r}")
    if param.choices:
        for choice in param.choices:
            if text.strip() == str(choice):
                return choice
        raise fail
    if param.text:
        from nonholo_ctrl import expressions

        try:
            expressions.parse(text, ("t",), what=param.name)
        except ValueError as exc:
            raise CommandError(f"{OPTION}: {str(exc).splitlines()[0]}; expected {expected(param)}") from None
        return text
    rows = _rows(text)
    width = param.shape[-1] if len(param.shape) == 2 else None
    if (rows is None or not all(_within(param, v) for r in rows for v in r)
            or (width is None and len(rows) != 1) or (isinstance(width, int) and any(len(r) != width for r in rows))):
        raise fail
    if len(param.shape) == 2:
        return tuple(tuple(r) for r in rows)
    row = rows[0]
    if not param.shape or (isinstance(param.default, int | float) and len(row) == 1):
        if len(row) != 1 or (param.integer and row[0] != int(row[0])):
            raise fail
        return int(row[0]) if param.integer else row[0]
    if isinstance(param.shape[0], int) and len(row) != param.shape[0]:
        raise fail
    return tuple(row)


def parse_params(items: Iterable[str], table: Mapping[str, Param], owner: str) -> dict[str, Any]:
    """Every ``--param NAME=VALUE`` of a command, read by the table of what it builds.

    Parameters
    ----------
    items : iterable of str
        The ``--param`` values, in order.
    table : Mapping of str to Param
        The parameter table (a law's or plant's ``spec.params``, the rover's parameters).
    owner : str
        What the table belongs to ("circle", "the ardupilot rover"), for the message on an unknown name.

    Returns
    -------
    dict of str to object
        NAME -> value, for the names given only (the table's defaults are not restated).

    Raises
    ------
    CommandError
        One line naming ``--param``: an item without ``=``, a name not in the table or given twice, a value not of
        the parameter's form (see :func:`parse_value`).
    """
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise CommandError(f"{OPTION}: expected NAME=VALUE, got {item!r}")
        if name not in table:
            raise CommandError(f"{OPTION}: {name}: {owner} has no parameter {name!r}; expected one of "
                               f"{', '.join(table)}")
        if name in out:
            raise CommandError(f"{OPTION}: {name}: given twice")
        out[name] = parse_value(table[name], text)
    return out
