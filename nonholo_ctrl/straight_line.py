"""One program for a list of sympy expressions, evaluated by numpy and printed as C with the same operations.

The laws' symbolic parts (the chained law's Gamma~ of (6.33), the trailer chained form of Theorem 5.1) are
polynomials. :func:`program` eliminates their common sub-expressions once (``sympy.cse``) and prints every
assignment with sympy's C99 code printer, restricted so that each line is also valid Python: integer powers are
written as products (x**3 as x*x*x, x**-2 as 1/(x*x)), integers as exact float literals, pi as a literal. No library
function appears, except in scalar programs (a custom f of (6.11)) the :data:`LIBM` functions (sin, cos, tan, their
inverses, sinh, cosh, tanh, exp, log, sqrt), which Python takes
from ``math``, i.e. from glibc as C does. Python (:meth:`Program.function`, vectorised over numpy arrays) and the
FMUs (:meth:`Program.c_function`) then evaluate the identical sequence of IEEE-754 operations, so they agree to the
last bit; ``lambdify`` and ``pow`` do not (numpy's ``x**3`` on arrays and glibc's ``pow`` differ in the last bit
on some inputs, and the trailer law's switching amplified such bits to 1.6e-11 m over the 60 s parking run of the
FMU tests).

Sums longer than :data:`CHUNK` terms are accumulated in partial sums, which keeps every line within the nesting
depth CPython's compiler accepts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter

#: Terms per partial sum (CPython's compiler refuses flat sums of about 3,000 terms).
CHUNK = 200
#: Largest power written out as a product (the chained law for n = MAX_N = 10 holds f**73: 72 roundings there,
#: at most 36 ulp, against 1 for pow).
MAX_POWER = 128
_EXACT_INT = 2**53


class _Printer(C99CodePrinter):
    """sympy's C99 printer restricted to + - * / on doubles, so its output is C and Python at once."""

    def _print_Pow(self, expr):
        base, exp = expr.as_base_exp()
        b = self.parenthesize(base, 100)  # a product's factor: symbols and parenthesised sub-expressions
        # x**(k/2) (only with sqrt allowed, see _check): the integer part as a product, times sqrt(x)
        factors = [b] * (abs(int(exp.p)) // int(exp.q)) + ([f"sqrt({self._print(base)})"] if exp.q == 2 else [])
        product = "(" + "*".join(factors) + ")"
        return product if exp > 0 else f"(1.0/{product})"

    def _print_Integer(self, expr):
        if abs(int(expr)) >= _EXACT_INT:
            raise ValueError(f"the integer {expr} has no exact double")
        return f"{int(expr)}.0"

    def _print_Rational(self, expr):
        return f"({self._print(sp.Integer(expr.p))}/{self._print(sp.Integer(expr.q))})"

    def _print_Pi(self, expr):
        return repr(math.pi)  # C's M_PI needs a feature macro under -std=c99

    def _print_Function(self, expr):  # only the LIBM functions pass _check
        return f"{type(expr).__name__}({', '.join(self._print(a) for a in expr.args)})"

    _print_sin = _print_cos = _print_tan = _print_asin = _print_acos = _print_atan = _print_atan2 = _print_Function
    _print_sinh = _print_cosh = _print_tanh = _print_exp = _print_log = _print_Function


#: Functions a scalar program may call, evaluated by glibc in both languages (``math`` in Python); sqrt is the
#: power x**(1/2) of sympy, printed as a call (x**(k/2) as a product of x and one sqrt(x)).
LIBM = {"sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos, "atan": sp.atan,
        "atan2": sp.atan2, "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh, "exp": sp.exp, "log": sp.log,
        "sqrt": sp.sqrt}


def _check(expr: sp.Expr, functions: tuple[str, ...]) -> None:
    """ValueError unless expr is built of symbols, integers, rationals, pi, +, *, positive integer powers and the
    allowed ``functions``."""
    allowed = tuple(LIBM[f] for f in functions if f != "sqrt")
    for node in sp.preorder_traversal(expr):
        if isinstance(node, sp.Pow):
            exp = node.exp
            half = "sqrt" in functions and exp.is_Rational and exp.q == 2
            if not ((exp.is_Integer or half) and 0 < abs(exp) <= MAX_POWER):
                raise ValueError(f"only integer powers up to {MAX_POWER} in size are printed (as products and "
                                 f"their reciprocals; halves too with sqrt), got {node}")
        elif isinstance(node, sp.Function):
            if not isinstance(node, allowed):
                raise ValueError(f"a program may call {', '.join(functions) or 'no function'}, got {node}")
        elif not (isinstance(node, sp.Add | sp.Mul | sp.Symbol | sp.Integer | sp.Rational) or node is sp.pi):
            raise ValueError(f"a program holds polynomials only (+, *, integer powers), got {node}")


@dataclass(frozen=True)
class Program:
    """Straight-line code: ``assignments`` (name, code) in order, then the ``outputs`` (code), in ``args``.

    Parameters
    ----------
    args : tuple of str
        The argument names.
    assignments : tuple of (str, str)
        (name, code) of each line, in order.
    outputs : tuple of str
        The code of each output.
    unused : tuple of str, default ()
        The arguments no line reads.
    functions : tuple of str, default ()
        The :data:`LIBM` functions it calls: then it takes floats, not arrays.
    """

    args: tuple[str, ...]
    assignments: tuple[tuple[str, str], ...]
    outputs: tuple[str, ...]
    unused: tuple[str, ...] = ()
    functions: tuple[str, ...] = ()  # the LIBM functions it calls: then it takes floats, not arrays

    def python_source(self, name: str = "program") -> str:
        """A Python function ``name(*args)`` returning the list of outputs."""
        lines = [f"def {name}({', '.join(self.args)}):"]
        lines += [f"    {target} = {code}" for target, code in self.assignments]
        lines.append(f"    return [{', '.join(self.outputs)}]")
        return "\n".join(lines) + "\n"

    def function(self) -> Callable[..., list]:
        """The program as a Python function of the argument values (numpy arrays broadcast, floats work; a program
        that calls :data:`LIBM` functions takes floats, as ``math`` does)."""
        namespace: dict = {name: getattr(math, name) for name in self.functions}
        exec(compile(self.python_source(), "<nonholo_ctrl.straight_line>", "exec"), namespace)
        return namespace["program"]

    def c_function(self, name: str, arrays: dict[str, int], out: str) -> str:
        """A static C function ``name(const double *a, ..., double *out)``: ``arrays`` maps each array argument
        to how many of ``args`` it holds, in order."""
        if sum(arrays.values()) != len(self.args):
            raise ValueError(f"the arrays hold {sum(arrays.values())} values, the program takes {len(self.args)}")
        params = ", ".join(f"const double *{a}" for a in arrays)
        lines = [f"static void {name}({params}, double *{out}) {{"]
        names = iter(self.args)
        for arr, size in arrays.items():
            for i in range(size):
                lines.append(f"    const double {next(names)} = {arr}[{i}];")
        lines += [f"    const double {target} = {code};" for target, code in self.assignments]
        lines += [f"    {out}[{i}] = {code};" for i, code in enumerate(self.outputs)]
        lines += [f"    (void){a};" for a in self.unused]
        lines.append("}")
        return "\n".join(lines)


def _sum_lines(printer: _Printer, expr: sp.Expr, fresh: Callable[[], str]) -> tuple[list, str]:
    """Code for expr, with a sum of more than CHUNK terms split into partial sums: (assignments, final code)."""
    if not (expr.is_Add and len(expr.args) > CHUNK):
        return [], printer.doprint(expr)
    terms = printer._as_ordered_terms(expr, order=None)
    lines, acc = [], None
    for i in range(0, len(terms), CHUNK):
        part = printer.doprint(sp.Add(*terms[i: i + CHUNK], evaluate=False))
        code = part if acc is None else f"{acc} + ({part})"
        acc = fresh()
        lines.append((acc, code))
    return lines[:-1], lines[-1][1]


def program(exprs: Sequence[sp.Expr], args: Sequence[sp.Symbol], cse: bool = True,
            functions: Sequence[str] = ()) -> Program:
    """The straight-line program computing ``exprs`` from ``args``.

    The expressions must be polynomials with integer or rational coefficients, pi, and powers up to
    :data:`MAX_POWER`, calling no function but the ``functions`` named (from :data:`LIBM`; the program then takes
    floats).

    Parameters
    ----------
    exprs : sequence of sympy.Expr
        The outputs.
    args : sequence of sympy.Symbol
        The arguments (distinct names).
    cse : bool, default True
        Eliminate common sub-expressions.
    functions : sequence of str, default ()
        The :data:`LIBM` functions the expressions may call.

    Returns
    -------
    Program
        The program.

    Raises
    ------
    ValueError
        On repeated argument names or an expression outside that language.
    """
    names = [str(a) for a in args]
    if len(set(names)) != len(names):
        raise ValueError(f"argument names must be distinct, got {names}")
    taken = set(names)
    counter = iter(range(10**9))

    def fresh() -> str:
        while True:
            name = f"_t{next(counter)}"
            if name not in taken:
                return name

    functions = tuple(functions)
    unknown = [f for f in functions if f not in LIBM]
    if unknown:
        raise ValueError(f"unknown functions {unknown}; a program may call {', '.join(LIBM)}")
    bad = [e for e in exprs if not isinstance(e, sp.Expr | int | float)]
    if bad:  # text never becomes an expression here: nonholo_ctrl.expressions parses it
        raise TypeError(f"exprs must be sympy expressions or numbers, got {bad[0]!r:.60}")
    exprs = [e if isinstance(e, sp.Expr) else sp.Float(e) if isinstance(e, float) else sp.Integer(e) for e in exprs]
    for e in exprs:
        _check(e, functions)
    symbols = sp.numbered_symbols("_c")
    subs, reduced = sp.cse(list(exprs), symbols=symbols) if cse else ([], list(exprs))
    printer = _Printer()
    assignments: list[tuple[str, str]] = []
    for sym, expr in subs:
        head, code = _sum_lines(printer, expr, fresh)
        assignments += head + [(str(sym), code)]
    outputs = []
    for expr in reduced:
        head, code = _sum_lines(printer, expr, fresh)
        assignments += head
        outputs.append(code)
    used = set().union(*(e.free_symbols for e in [*reduced, *(e for _, e in subs)]))
    unused = tuple(str(a) for a in args if a not in used)
    return Program(tuple(names), tuple(assignments), tuple(outputs), unused, functions)
