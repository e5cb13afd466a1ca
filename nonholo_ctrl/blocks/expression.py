"""A user's nonlinear discrete block written as expression strings: :func:`expression`.

The text is parsed by :mod:`nonholo_ctrl.expressions` (never run as Python) in the block's states, inputs and
parameters, then compiled to two :mod:`nonholo_ctrl.straight_line` programs (the state update and the outputs) which
the block evaluates in Python and an FMU can print as C with the same operations. Float literals of the text become
constants of the programs (``_k0``, ...) so that their bits reach C unchanged. Parameters live under the
block-prefixed keys ``"<name>.<parameter>"`` of python-control's ``params=``.
"""

from __future__ import annotations

import keyword
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control as ct
import numpy as np
import numpy.typing as npt
import sympy as sp

from nonholo_ctrl import expressions, straight_line
from nonholo_ctrl.blocks._core import sample_time

#: C keywords a signal name may not take (the programs become C functions with these names as locals).
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while"
    .split())


@dataclass(frozen=True, repr=False)
class ExpressionKernel:
    """The compiled block: programs in (*states, *inputs, *params, *constants); what :mod:`~nonholo_ctrl.fmi.diagram`
    reads to recognise and print an expression block.

    Parameters
    ----------
    name : str
        The block's name (the prefix of its parameters in python-control's ``params``).
    states, inputs, outputs, params : tuple of str
        The names of the block's states, inputs, outputs and parameters, in program order.
    defaults : tuple of float
        The parameters' default values, in the order of ``params``.
    constants : tuple of float
        The numbers of the expressions, the programs' last arguments.
    update_program : straight_line.Program
        The next state x[k+1], one result per state.
    output_program : straight_line.Program
        The output y[k], one result per output.
    feedthrough : tuple of tuple of str
        For every output, the inputs its expression reads (the block's direct feedthrough).
    """

    name: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    params: tuple[str, ...]
    defaults: tuple[float, ...]
    constants: tuple[float, ...]
    update_program: straight_line.Program
    output_program: straight_line.Program
    #: for every output, the inputs its expression reads (the block's direct feedthrough)
    feedthrough: tuple[tuple[str, ...], ...]

    def __repr__(self) -> str:
        return f"ExpressionKernel({self.name!r})"

    def param_values(self, params: Mapping | None) -> tuple[float, ...]:
        """The parameter values of python-control's ``params`` (block-prefixed keys), defaults for the others."""
        params = params or {}
        values = []
        for p, default in zip(self.params, self.defaults, strict=True):
            value = params.get(f"{self.name}.{p}", default)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"parameter {self.name}.{p} must be a real number, got {value!r}") from None
            if not math.isfinite(value):
                raise ValueError(f"parameter {self.name}.{p} must be finite, got {value!r}")
            values.append(value)
        return tuple(values)

    def _run(self, prog: straight_line.Program, x, u, params) -> np.ndarray:
        args = [float(v) for v in np.asarray(x, dtype=float).reshape(-1)]
        args += [float(v) for v in np.asarray(u, dtype=float).reshape(-1)]
        return np.array(_function(prog)(*args, *self.param_values(params), *self.constants), dtype=float)

    def update(self, t: float, x: npt.ArrayLike, u: npt.ArrayLike, params: Mapping | None) -> np.ndarray:
        """The next state (python-control's updfcn)."""
        return self._run(self.update_program, x, u, params)

    def output(self, t: float, x: npt.ArrayLike, u: npt.ArrayLike, params: Mapping | None) -> np.ndarray:
        """The outputs (python-control's outfcn)."""
        return self._run(self.output_program, x, u, params)


_FUNCTIONS: dict = {}


def _function(prog: straight_line.Program):
    """The program's Python function, compiled once per program."""
    func = _FUNCTIONS.get(prog)
    if func is None:
        if len(_FUNCTIONS) > 256:
            _FUNCTIONS.clear()
        func = _FUNCTIONS[prog] = prog.function()
    return func


def _names(given, what: str, block: str) -> tuple[str, ...]:
    if given is None:
        return ()
    if isinstance(given, str):
        given = [given]
    names = tuple(given)
    for n in names:
        if not (isinstance(n, str) and n.isidentifier() and n.isascii()) or n.startswith("_") \
                or keyword.iskeyword(n) or n in C_KEYWORDS:
            raise ValueError(f"{what} of expression block {block!r}: {n!r} is not a name (an ASCII identifier, "
                             f"not starting with '_', not a Python or C keyword)")
        if n in expressions.FUNCTIONS or n in expressions.CONSTANTS:
            raise ValueError(f"{what} of expression block {block!r}: {n!r} is a function or constant name")
    seen = {n for n in names if names.count(n) > 1}
    if seen:
        raise ValueError(f"{what} of expression block {block!r}: {sorted(seen)[0]!r} appears twice")
    return names


def _texts(given, keys: tuple[str, ...], what: str, block: str) -> list[str]:
    """The expression texts, one per key: a mapping key -> text or a sequence in the order of ``keys``."""
    if given is None:
        given = {}
    if isinstance(given, str):
        given = [given]
    if isinstance(given, Mapping):
        unknown = [k for k in given if k not in keys]
        missing = [k for k in keys if k not in given]
        if unknown or missing:
            raise ValueError(f"{what} of expression block {block!r} must give one expression for each of "
                             f"{list(keys)}; " + (f"unknown {unknown}" if unknown else f"missing {missing}"))
        return [given[k] for k in keys]
    texts = list(given)
    if len(texts) != len(keys):
        raise ValueError(f"{what} of expression block {block!r} must give {len(keys)} expressions (for "
                         f"{list(keys)}), got {len(texts)}")
    return texts


def _compile(texts: list[str], keys: tuple[str, ...], what: str, block: str, symbols: dict[str, sp.Symbol],
             constants: dict[float, sp.Symbol]) -> list[sp.Expr]:
    exprs = []
    for key, text in zip(keys, texts, strict=True):
        label = f"expression block {block!r}, {what} {key!r}"
        expr = _rational_powers(expressions.parse(text, symbols, what=label, functions=tuple(straight_line.LIBM)),
                                label, text)
        floats = {}
        for atom in expr.atoms(sp.Float):
            value = float(atom)
            if value not in constants:
                constants[value] = sp.Symbol(f"_k{len(constants)}")
            floats[atom] = constants[value]
        expr = expr.xreplace(floats)
        try:
            straight_line.program([expr], [*symbols.values(), *constants.values()],
                                  functions=tuple(straight_line.LIBM))
        except ValueError as exc:
            raise ValueError(f"{label}: {exc} in {text!r}") from None
        exprs.append(expr)
    return exprs


def _rational_powers(expr: sp.Expr, label: str, text: str) -> sp.Expr:
    """Float exponents that are integers or halves (x**2.0, x**0.5) as exact ones; ValueError for others."""
    def exact(power: sp.Pow) -> sp.Expr:
        twice = 2 * float(power.exp)
        if twice != int(twice):
            raise ValueError(f"{label}: the exponent {float(power.exp)!r} is neither an integer nor a half in "
                             f"{text!r}")
        return power.base ** sp.Rational(int(twice), 2)

    return expr.replace(lambda e: e.is_Pow and e.exp.is_Float, exact)


def expression(name: str, dt: float, *, states: Sequence[str] = (), inputs: Sequence[str] = (),
               outputs: Sequence[str] = (), update: Mapping[str, str] | Sequence[str] | str | None = None,
               output: Mapping[str, str] | Sequence[str] | str | None = None,
               params: Mapping[str, float] | None = None) -> ct.NonlinearIOSystem:
    """A discrete block x[k+1] = update(x, u, p), y[k] = output(x, u, p) written as expression text.

    ``update`` and ``output`` give one expression per state and per output (a mapping name -> text, or a sequence
    in the order of ``states``/``outputs``) in the names of ``states``, ``inputs`` and ``params`` (a mapping
    name -> default value), with ``+ - * / **``, numbers, pi, E and the functions of
    :data:`~nonholo_ctrl.straight_line.LIBM`. ValueError (one line, naming the block and the bad expression or
    name) for anything else.

    Parameters
    ----------
    name : str
        The block's name: non-empty, printable, without '.'.
    dt : float
        Sample time, s; > 0.
    states : sequence of str, default ()
        Names of the states x (ASCII identifiers, not keywords, function or constant names).
    inputs : sequence of str, default ()
        Names of the inputs u.
    outputs : sequence of str, default ()
        Names of the outputs y.
    update : mapping of str to str, or sequence of str, optional
        One expression per state for x[k+1] (by name, or in the order of ``states``); None: no states.
    output : mapping of str to str, or sequence of str, optional
        One expression per output for y[k] (by name, or in the order of ``outputs``).
    params : mapping of str to float, optional
        Parameter names and their default values (set per run with python-control's ``params``, keys
        ``"<name>.<param>"``).

    Returns
    -------
    control.NonlinearIOSystem
        The discrete block (sample time ``dt``).
    """
    if not (isinstance(name, str) and name and "." not in name and name.isprintable()):
        raise ValueError(f"name of an expression block must be a non-empty string without '.', got {name!r}")
    dt = sample_time(dt)
    state_names = _names(states, "states", name)
    input_names = _names(inputs, "inputs", name)
    output_names = _names(outputs, "outputs", name)
    if not output_names:
        raise ValueError(f"outputs of expression block {name!r}: at least one output is needed")
    params = dict(params or {})
    param_names = _names(tuple(params), "params", name)
    defaults = []
    for p in param_names:
        try:
            value = float(params[p])
        except (TypeError, ValueError):
            raise ValueError(f"params of expression block {name!r}: {p} = {params[p]!r} is not a number") from None
        if not math.isfinite(value):
            raise ValueError(f"params of expression block {name!r}: {p} = {params[p]!r} is not finite")
        defaults.append(value)
    roles = [*state_names, *input_names, *param_names]
    twice = sorted({n for n in roles if roles.count(n) > 1})
    if twice:
        raise ValueError(f"expression block {name!r}: {twice[0]!r} is used for more than one of states, inputs, "
                         "params")
    symbols = {n: sp.Symbol(n) for n in roles}
    constants: dict[float, sp.Symbol] = {}
    upd = _compile(_texts(update, state_names, "update", name), state_names, "update", name, symbols, constants)
    out = _compile(_texts(output, output_names, "output", name), output_names, "output", name, symbols, constants)
    args = [*(symbols[n] for n in roles), *constants.values()]
    programs = []
    for exprs, what in ((upd, "update"), (out, "output")):
        try:
            programs.append(straight_line.program(exprs, args, functions=tuple(straight_line.LIBM)))
        except ValueError as exc:
            raise ValueError(f"expression block {name!r}, {what}: {exc}") from None
    feedthrough = tuple(tuple(u for u in input_names if symbols[u] in e.free_symbols) for e in out)
    kernel = ExpressionKernel(name, state_names, input_names, output_names, param_names, tuple(defaults),
                              tuple(constants), programs[0], programs[1], feedthrough)
    dynamic = {"states": list(state_names)} if state_names else {}
    return ct.nlsys(kernel.update if state_names else None, kernel.output, inputs=list(input_names),
                    outputs=list(output_names), name=name, dt=dt, **dynamic,
                    params={f"{name}.{p}": v for p, v in zip(param_names, defaults, strict=True)})
