"""Symbolic generation of the auxiliary variables x^d (6.14)-(6.18) and of u2 (6.31) for any chained dimension n.

This is the sympy counterpart of the thesis's Mathematica listing in section 6.7. Time derivatives are taken with
the operator D of the closed-loop lower part (6.13): D f^(m) = f^(m+1), D x_j = k f x_{j-1} (j >= 3), k and the
gains constant (x^d never contains x_2, so D x_2 = u2 is not needed before the last step (6.31)).

Two derivations are provided:

* :func:`chained_law_literal` follows the thesis literally, in x and k (like the Mathematica code); it is used to
  check the printed n = 4 expression and the scaled derivation;
* :func:`chained_law` works in the scaled states s_j = x_j / k^(j-2) (s_2 = x_2), for which (6.13) reads
  D s_j = f s_{j-1} and (6.17) divided by k^(i-3) becomes s_{i-1}^d = -lambda_i f^(2(i-2)) (s_i - s_i^d)
  + D s_i^d / f with s_j^d = x_j^d / k^(j-2). Everything is then a polynomial with integer coefficients in
  f, f', ..., the s_j and the lambdas (sympy ``Poly`` arithmetic, fast up to n ~ 10), and u2 = Gamma~(t)^T s
  is the form (6.33) with Gamma~_j = Gamma_j k^(j-2) depending on t only (through f and its derivatives).

Symbols: ``f0, f1, ...`` are f and its derivatives, ``lam2..lam<n>`` the gains lambda_2..lambda_n.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from nonholo_ctrl import straight_line

#: Largest chained dimension n supported. The derivation time grows about 3-5x per step of n (measured, one core,
#: cold cache: n = 6 0.2 s, 7 0.7 s, 8 3.9 s, 9 11 s, 10 35 s, 11 105 s), so larger n are refused at once rather than
#: left to run for minutes. A car with m trailers needs n = m + 3.
MAX_N = 10


def _check_n(n) -> int:
    """n as an int; ValueError naming n unless an integer in [3, MAX_N] (refused before any derivation)."""
    # typeshed's numbers.Real declares no __int__ / __lt__ (python/mypy#3186); n is a real number here
    if isinstance(n, (bool, str, bytes)) or not isinstance(n, numbers.Real) or int(n) != n or n < 3:  # type: ignore[call-overload]
        raise ValueError(f"n must be an integer >= 3 (the chained dimension), got {n!r}")
    if n > MAX_N:  # type: ignore[operator]  # as above
        raise ValueError(f"n must be at most MAX_N = {MAX_N} (n = 10 derives in about 35 s, n = 11 in about "
                         f"105 s), got {n!r}")
    return int(n)  # type: ignore[call-overload]  # as above


@dataclass(frozen=True)
class ChainedLaw:
    """Generated law for chained dimension n: u2 = sum_j gamma[j-2] * s_j with s_j = x_j / k^(j-2) (6.33).

    Parameters
    ----------
    n : int
        The chained dimension.
    f : tuple of sympy.Symbol
        f0..f_{n-2}: f and the derivatives u2 needs.
    s : tuple of sympy.Symbol
        s2..sn, the scaled states.
    lam : tuple of sympy.Symbol
        lam2..lamn.
    s_d : tuple of sympy.Expr
        s_2^d..s_n^d, the scaled x^d of (6.14)-(6.18): x_j^d = k^(j-2) s_j^d.
    gamma : tuple of sympy.Expr
        Gamma~_2..Gamma~_n, polynomials in f and lam.
    gamma_program : straight_line.Program
        Gamma~ in (*f, *lam), the same operations as the FMUs' C.
    gamma_func : callable
        The program as a function (*f, *lam) -> list of n-1 values.
    """

    n: int
    f: tuple  # f0..f_{n-2}: f and the derivatives u2 needs
    s: tuple  # s2..sn
    lam: tuple  # lam2..lamn
    s_d: tuple  # s_2^d..s_n^d, the scaled x^d of (6.14)-(6.18): x_j^d = k^(j-2) s_j^d
    gamma: tuple  # Gamma~_2..Gamma~_n, polynomials in f and lam
    gamma_program: straight_line.Program  # Gamma~ in (*f, *lam), the same operations as the FMUs' C
    gamma_func: Callable[..., list[float]]  # the program as a function (*f, *lam) -> list of n-1 values

    def u2_expr(self) -> sp.Expr:
        """u2 of (6.31) as a sympy expression in the scaled states."""
        return sp.Add(*[g * s for g, s in zip(self.gamma, self.s, strict=True)])


@lru_cache(maxsize=32)
def chained_law(n: int) -> ChainedLaw:
    """Derive x^d (6.14)-(6.18) and u2 (6.31) in scaled states for chained dimension n >= 3; cached per n."""
    n = _check_n(n)
    f = sp.symbols(f"f0:{n}")  # one spare derivative: its absence from u2 is checked
    s = sp.symbols(f"s2:{n + 1}")
    lam = sp.symbols(f"lam2:{n + 1}")
    gens = (*f, *s, *lam)

    def poly(e) -> sp.Poly:
        return sp.Poly(e, *gens, domain="ZZ")

    def dt(p: sp.Poly) -> sp.Poly:
        out = poly(0)
        for m in range(n - 1):
            out += p.diff(f[m]) * poly(f[m + 1])
        for j in range(3, n + 1):
            out += p.diff(s[j - 2]) * poly(f[0] * s[j - 3])
        return out

    sd = {n: poly(0)}  # (6.14)
    for i in range(n, 2, -1):  # (6.15)-(6.18)
        quotient, remainder = dt(sd[i]).div(poly(f[0]))
        if not remainder.is_zero:
            raise AssertionError("D x^d is not divisible by f: Lemma 6.1 violated")
        sd[i - 1] = poly(-lam[i - 2] * f[0] ** (2 * (i - 2))) * (poly(s[i - 2]) - sd[i]) + quotient
    u2 = poly(-lam[0]) * (poly(s[0]) - sd[2]) + dt(sd[2])  # (6.31)
    u2_expr = u2.as_expr()
    if u2_expr.has(f[n - 1]):
        raise AssertionError("u2 needs more derivatives of f than expected")
    gamma = tuple(sp.expand(sp.diff(u2_expr, sj)) for sj in s)
    f_used = f[: n - 1]
    prog = straight_line.program(gamma, (*f_used, *lam))
    return ChainedLaw(n, f_used, s, lam, tuple(sd[i].as_expr() for i in range(2, n + 1)), gamma, prog,
                      prog.function())


@dataclass(frozen=True)
class ChainedLawLiteral:
    """x^d and u2 derived literally in x and k, as in the Mathematica listing of section 6.7.

    Parameters
    ----------
    n : int
        The chained dimension.
    f : tuple of sympy.Symbol
        f and its derivatives.
    x : tuple of sympy.Symbol
        x1..xn.
    k : sympy.Symbol
        The switching parameter.
    lam : tuple of sympy.Symbol
        lam2..lamn.
    x_d : tuple of sympy.Expr
        x_2^d..x_n^d of (6.14)-(6.18).
    u2 : sympy.Expr
        u2 of (6.31).
    """

    n: int
    f: tuple
    x: tuple  # x1..xn
    k: sp.Symbol
    lam: tuple
    x_d: tuple  # x_2^d..x_n^d
    u2: sp.Expr


@lru_cache(maxsize=32)
def chained_law_literal(n: int) -> ChainedLawLiteral:
    """x^d of (6.14)-(6.18) and u2 of (6.31) in x and k with sympy expressions (slow beyond n ~ 7; for checks)."""
    n = _check_n(n)
    f = sp.symbols(f"f0:{n}")
    x = sp.symbols(f"x1:{n + 1}")
    k = sp.Symbol("k", nonzero=True)
    lam = sp.symbols(f"lam2:{n + 1}")

    def dt(e: sp.Expr) -> sp.Expr:
        out = sum(sp.diff(e, f[m]) * f[m + 1] for m in range(n - 1))
        return out + sum(sp.diff(e, x[j - 1]) * k * f[0] * x[j - 2] for j in range(3, n + 1))

    xd = {n: sp.Integer(0)}
    for i in range(n, 2, -1):
        quotient = sp.expand(dt(xd[i]) / f[0])
        xd[i - 1] = sp.expand(-lam[i - 2] / k * f[0] ** (2 * (i - 2)) * (x[i - 1] - xd[i]) + quotient / k)
    u2 = sp.expand(-lam[0] * (x[1] - xd[2]) + dt(xd[2]))
    return ChainedLawLiteral(n, f[: n - 1], x, k, lam, tuple(xd[i] for i in range(2, n + 1)), u2)
