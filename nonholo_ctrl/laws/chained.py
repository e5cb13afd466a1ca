"""K-exponential stabiliser of chained systems (6.11)-(6.33) with the switching parameter k of (6.57)-(6.59).

Norm of (6.58): the thesis's proofs use the 1-norm, ||z|| = |x_2| + ... + |x_n| (proof of Theorem 6.1 and (6.74));
that is the default here (``norm=1``); ``norm=2`` selects the Euclidean norm. Neither section 6.7 nor the figures
say which norm the MATLAB run used.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import lru_cache
from typing import Any

import numpy as np
import numpy.typing as npt
import sympy as sp

from nonholo_ctrl import expressions, signals, straight_line
from nonholo_ctrl._validation import as_finite_array, positive
from nonholo_ctrl.description import (
    STRUCTURAL,
    CFunction,
    CModel,
    Constant,
    Defaults,
    LawSpec,
    Signal,
    names,
    param_table,
)
from nonholo_ctrl.description import Param as P
from nonholo_ctrl.laws.chained_symbolic import _check_n, chained_law
from nonholo_ctrl.protocol import Law

TWO_PI = 2.0 * math.pi

#: The chained law's parameters without n (shared with the trailer law, which passes them on).
GAINS = (
    P("lambdas", 1.0, "1/s", "lambda_2..lambda_n of (6.13)-(6.14): a scalar for all, or n - 1 values",
      bounds=(0, None), shape=("n-1",)),
    P("K", 2.0, "", "saturation level K of the switching parameter k (6.57)", bounds=(0, None)),
    P("kappa", 3.0, "", "kappa of (6.57)", bounds=(0, None)),
    P("period", TWO_PI, "s", "period T of f (6.12) and of the switching times t_i = i T", bounds=(0, None)),
    P("f", None, "", "f (P1-P4): None for (6.12), an expression in t (e.g. \"sin(t/2)**4\"; exportable as an FMU), "
      "or the callables f, f', f'', ...", kind=STRUCTURAL, text=True),
    P("norm", 1, "", "norm of z in (6.58)", choices=(1, 2), integer=True),
)
PARAMS = param_table(
    P("n", None, "", "chained dimension n (>= 3)", kind=STRUCTURAL, bounds=(3, None), closed=True, integer=True,
      required=True),
    *GAINS,
)
D = Defaults(PARAMS)
#: The controller state xc = (k, t_next).
STATE = (Signal("k", "", "the switching parameter k latched at t_i (6.57)"),
         Signal("t_next", "s", "the next switching time t_(i+1)"))


def default_f(period: float = TWO_PI) -> tuple[Callable[[float], float], ...]:
    """f(t) = (1 - cos(w t)) / 2, w = 2 pi / period, of (6.12), with its derivatives.

    Parameters
    ----------
    period : float, default 2 pi
        The period T, s; > 0.

    Returns
    -------
    tuple of callable
        f, f', ..., f^(20), each taking floats or arrays (element-wise).

    Raises
    ------
    ValueError
        If ``period`` is not positive.
    """
    w = TWO_PI / positive(period, "period")

    def derivative(m: int) -> Callable[[float], float]:
        if m == 0:
            return lambda t: 0.5 * (1.0 - np.cos(w * t))
        return lambda t: -0.5 * w**m * np.cos(w * t + 0.5 * math.pi * m)

    return tuple(derivative(m) for m in range(21))


def eta_default(j: int) -> float:
    """eta_j of property P4 for the default f: the mean of f^(2(j-2)+1), C(2m, m) / 4^m with m = 2(j-2)+1.

    Parameters
    ----------
    j : int
        The index j >= 3.

    Returns
    -------
    float
        eta_j.

    Raises
    ------
    ValueError
        Unless ``j`` is an integer >= 3.
    """
    if int(j) != j or j < 3:
        raise ValueError(f"j must be an integer >= 3, got {j!r}")
    m = 2 * (int(j) - 2) + 1
    return math.comb(2 * m, m) / 4.0**m


def p4_constants(f: Callable[[Any], Any], period: float, j: int, samples: int = 4001) -> tuple[float, float]:
    """(eta_j, P_j) of property P4 computed numerically: F_j(t) = int_0^t f^(2(j-2)+1) = eta_j t + p_j(t),
    |p_j| <= P_j.

    eta_j is the period mean of f^(2(j-2)+1); P_j the largest |p_j| over one period (f periodic, P3).

    Parameters
    ----------
    f : callable
        f(t), vectorised (takes a float or an array).
    period : float
        Its period, s; > 0.
    j : int
        The index j >= 3.
    samples : int, default 4001
        Points over one period for the largest |p_j| (trapezoidal integration).

    Returns
    -------
    tuple of float
        (eta_j, P_j).
    """
    period = positive(period, "period")
    m = 2 * (int(j) - 2) + 1
    from scipy.integrate import quad  # on first use: scipy.integrate costs most of the package's import time

    eta = quad(lambda t: f(t) ** m, 0.0, period, limit=200)[0] / period
    t = np.linspace(0.0, period, samples)
    values = np.asarray(f(t), dtype=float) ** m
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (values[1:] + values[:-1]) * np.diff(t))])
    return eta, float(np.max(np.abs(cumulative - eta * t)))


T = sp.Symbol("t")
#: Largest derivative of a custom f, in sympy operations (``count_ops``): nested functions grow with every
#: derivative (sin(sin(sin(sin(t)))) has 3,553 operations at order 7), and f needs n - 2 of them.
MAX_DERIVATIVE_OPS = 2500


def symbolic_f(f: str | sp.Expr, order: int) -> tuple[sp.Expr, straight_line.Program]:
    """f given as a sympy expression in ``t`` or as text of :mod:`nonholo_ctrl.expressions`, e.g. ``"sin(t/2)**4"``.

    Parameters
    ----------
    f : str or sympy.Expr
        The expression in t.
    order : int
        The highest derivative needed.

    Returns
    -------
    expr : sympy.Expr
        The expression.
    program : straight_line.Program
        One program computing f, f', ..., f^(order) (calling the functions of
        :data:`~nonholo_ctrl.straight_line.LIBM`; the FMUs print the same program as C).

    Raises
    ------
    ValueError
        Naming f, if the text is not an expression in t, or a derivative grows beyond MAX_DERIVATIVE_OPS operations.
    TypeError
        If ``f`` is neither text nor a sympy expression.
    """
    if isinstance(f, str):
        expr = expressions.parse(f, {"t": T}, what="f")
    elif isinstance(f, sp.Expr):
        expr = f
    else:
        raise TypeError(f"f must be text or a sympy expression in t, got {type(f).__name__}")
    if not expr.free_symbols <= {T}:
        raise ValueError(f"f must be an expression in t alone, got {f!r}")
    derivatives = [expr]
    for m in range(1, order + 1):
        derivatives.append(sp.diff(derivatives[-1], T))
        if sp.count_ops(derivatives[-1]) > MAX_DERIVATIVE_OPS:
            raise ValueError(f"f = {f!r}: its derivative of order {m} has more than {MAX_DERIVATIVE_OPS} "
                             f"operations (the law needs f up to order {order})")
    try:
        prog = straight_line.program(derivatives, (T,), functions=tuple(straight_line.LIBM))
    except ValueError as exc:
        raise ValueError(f"f = {f!r} cannot be compiled: {exc}") from None
    return expr, prog


@lru_cache(maxsize=64)
def _program_function(prog: straight_line.Program):
    """The program's Python function, compiled once per program (a law pickled to a Dask worker carries only its
    program)."""
    return prog.function()


def _program_derivatives(prog: straight_line.Program) -> tuple[Callable, ...]:
    """f, f', ... of a program as callables that take floats or arrays (element-wise)."""

    def derivative(m: int) -> Callable:
        def value(t):
            t = np.asarray(t, dtype=float)
            out = np.array([_program_function(prog)(float(x))[m] for x in t.ravel()])
            return out.reshape(t.shape) if t.ndim else float(out[0])

        return value

    return tuple(derivative(m) for m in range(len(prog.outputs)))


_POW = np.frompyfunc(math.pow, 2, 1)


def libm_pow(x: npt.ArrayLike, y: npt.ArrayLike) -> np.ndarray:
    """x**y element-wise by glibc's ``pow`` (``math.pow``), as C computes it; numpy's vectorised power differs from it
    in the last bit on about 5 % of arguments.

    Parameters
    ----------
    x, y : array_like
        Base and exponent (broadcast).

    Returns
    -------
    ndarray
        x**y as floats.
    """
    return np.asarray(_POW(x, y), dtype=float)


#: |k| below this counts as k = 0: x_j / k^(j-2) would overflow (k < 1e-12 needs ||z|| < 1e-48 from (6.57)).
K_FLOOR = 1e-12
#: Relative slack of the switching times t_i = i T: a sample within SWITCH_TOLERANCE max(1, |t|) of t_i switches.
SWITCH_TOLERANCE = 1e-9


class ChainedStabilizer(Law):
    """The law (6.32)-(6.33): u1 = k(x(t_i)) f(t), u2 = Gamma(k, t)^T z, for the chained system (6.10).

    k of (6.57) is computed from the state sampled at the switching times t_i = i * period and held over
    [t_i, t_{i+1}); the controller state is xc = (k, t_next), t_next the next switching time; (0, 0) at the start,
    so the first sample at t = 0 = t_0 latches k. beta of (6.59) is integrated numerically. At k = 0 (which (6.57)
    gives only for x_1 = 0 and z = 0; |k| < K_FLOOR = 1e-12 counts as 0) the auxiliary variables are taken as
    x^d = 0, so u1 = 0 and u2 = -lambda_2 x_2 (= 0 there); no power of k is ever divided by (u2 uses
    s_j = x_j / k^(j-2)).

    Parameters
    ----------
    n : int
        The chained dimension, 3 <= n <= MAX_N = 10 (:data:`~nonholo_ctrl.laws.chained_symbolic.MAX_N`; n = 10
        derives in about 35 s).
    lambdas : float or array_like, default 1.0
        lambda_2..lambda_n of (6.13)-(6.14), 1/s: a scalar for all, or n - 1 values; > 0.
    K : float, default 2.0
        Saturation level K of the switching parameter k (6.57); > 0.
    kappa : float, default 3.0
        kappa of (6.57); > 0.
    period : float, default 6.283185307179586
        Period T of f (6.12) and of the switching times t_i = i T, s (2 pi); > 0.
    f : str or sympy.Expr or sequence of callable, default None
        f satisfying P1-P4 with period ``period``: None for (6.12); an expression in t (e.g. "sin(t/2)**4";
        exportable as an FMU); or the callables (f, f', f'', ...) with at least n - 1 entries (u2 needs f up to its
        (n-2)-th derivative), checked numerically for P2-P3.
    norm : {1, 2}, default 1
        The norm of z in (6.58).

    Raises
    ------
    ValueError
        On an invalid argument (naming it), or an f that violates P2-P3.
    """

    n_states = 2
    n_inputs = 2
    state_names = names(STATE)
    command_names = names(signals.CHAINED_COMMAND)

    def __init__(self, n: int, lambdas: npt.ArrayLike = D.lambdas, K: float = D.K, kappa: float = D.kappa,
                 period: float = D.period, f: str | sp.Expr | Sequence[Callable[[float], float]] | None = D.f,
                 norm: int = D.norm):
        self.n = _check_n(n)  # also n <= MAX_N, before anything of size n is built
        self.n_measurements = self.n
        self.measurement_names = names(signals.chained_state(self.n))
        lam = as_finite_array(lambdas, "lambdas")
        if lam.ndim == 0:
            lam = np.full(self.n - 1, float(lam))
        if lam.shape != (self.n - 1,) or np.any(lam <= 0.0):
            raise ValueError(f"lambdas must be a positive scalar or {self.n - 1} positive numbers, got {lambdas!r}")
        self.lambdas = tuple(float(v) for v in lam)
        self.K = PARAMS["K"].check(K)
        self.kappa = PARAMS["kappa"].check(kappa)
        self.period = PARAMS["period"].check(period)
        if norm not in (1, 2):
            raise ValueError(f"norm must be 1 or 2, got {norm!r}")
        self.norm = norm
        self.default_f = f is None
        self.f_expr = self.f_program = None
        if f is None:
            self.f_derivatives = default_f(self.period)[: self.n - 1]
            self.beta = 2.0 / self.period  # 1 / int_0^T (1 - cos)/2 = 2 / T
        else:
            if isinstance(f, str | sp.Expr):
                self.f_expr, self.f_program = symbolic_f(f, self.n - 2)
                f = _program_derivatives(self.f_program)
            self.f_derivatives = self._check_f(f)
            from scipy.integrate import quad

            self.beta = 1.0 / quad(self.f_derivatives[0], 0.0, self.period, limit=200)[0]
        self.exponent = 1.0 / (2.0 * (self.n - 2))
        self.law = chained_law(self.n)  # after f: a bad f is refused before the derivation (35 s for n = 10)

    def _check_f(self, f) -> tuple:
        if callable(f) or not isinstance(f, Sequence) or len(f) < self.n - 1 or not all(callable(g) for g in f):
            raise ValueError(f"f must be a sequence of at least {self.n - 1} callables (f, f', ...), got {f!r}")
        t = np.linspace(0.0, self.period, 2001)
        try:
            values = np.asarray(f[0](t), dtype=float)
            ends = abs(float(f[0](0.0))), abs(float(f[0](self.period)))
        except (ArithmeticError, ValueError) as exc:  # math.exp overflow, 1/0, log of a negative number
            raise ValueError(f"f must be finite over one period (P2), got {type(exc).__name__}: {exc}") from None
        if not np.all(np.isfinite(values)) or values.min() < -1e-9 or values.max() > 1.0 + 1e-9:
            raise ValueError("f must satisfy P2 (0 <= f <= 1) over one period")
        if max(ends) > 1e-9:
            raise ValueError("f must satisfy P3 (f(t_i) = 0 at t_i = i * period)")
        if values.max() <= 0.0:
            raise ValueError("f must not vanish over a whole period (P4: its mean is positive)")
        return tuple(f[: self.n - 1])

    def eta(self, j: int) -> float:
        """eta_j of property P4 for this f (closed form for the default f, quadrature otherwise)."""
        if self.default_f:
            return eta_default(j)
        return p4_constants(self.f_derivatives[0], self.period, j)[0]

    def switching_parameter(self, q: np.ndarray) -> np.ndarray:
        """k(x(t_i)) of (6.57)-(6.59): sat(-[x_1 + sgn(x_1) kappa ||z||^(1/(2(n-2)))] beta, K), sgn(0) = 1.

        ||z|| is summed from x_2 to x_n in order and the root is glibc's ``pow`` (:data:`libm_pow`), the
        operations of the FMUs' C: numpy's pairwise sums and its vectorised power round differently.
        """
        q = np.asarray(q, dtype=float)
        x1 = q[..., 0]
        terms = np.abs(q[..., 1:]) if self.norm == 1 else q[..., 1:] * q[..., 1:]
        z = terms[..., 0]
        for j in range(1, self.n - 1):
            z = z + terms[..., j]
        if self.norm == 2:
            z = np.sqrt(z)
        g = self.kappa * libm_pow(z, self.exponent)
        return np.clip(-(x1 + np.where(x1 >= 0.0, 1.0, -1.0) * g) * self.beta, -self.K, self.K)

    def _check_state(self, xc: np.ndarray) -> None:
        if np.any(np.abs(xc[..., 0]) > self.K):
            raise ValueError(f"xc holds a switching parameter k beyond K = {self.K:g} (6.57): not a state of this law")

    def _switched(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        tol = SWITCH_TOLERANCE * max(1.0, abs(t))
        due = t >= xc[..., 1] - tol
        k = np.array(xc[..., 0], dtype=float)  # (6.57) is evaluated for the members that switch only
        if np.any(due):
            k[due] = self.switching_parameter(q[due])
        t_next = np.where(due, (math.floor((t + tol) / self.period) + 1) * self.period, xc[..., 1])
        return np.stack([k, np.broadcast_to(t_next, k.shape)], axis=-1)

    def f_values(self, t: float) -> list[float]:
        """f(t), f'(t), ..., f^(n-2)(t) (a symbolic f: its one program, as the FMUs evaluate it)."""
        if self.f_program is not None:
            return [float(v) for v in _program_function(self.f_program)(float(t))]
        return [float(g(t)) for g in self.f_derivatives]

    def gamma(self, t: float, fs: Sequence[float] | None = None) -> np.ndarray:
        """Gamma~(t) = (Gamma_2, Gamma_3 k, ..., Gamma_n k^(n-2)) of (6.33): u2 = sum_j Gamma~_j x_j / k^(j-2)
        (``fs``: the values of f and its derivatives at t, if already computed)."""
        fs = self.f_values(t) if fs is None else fs
        return np.array([float(v) for v in self.law.gamma_func(*fs, *self.lambdas)])

    def _output(self, t: float, xc, q) -> np.ndarray:
        return self._law(t, self._switched(t, xc, q)[..., 0], q)

    def _update(self, t: float, xc, q) -> np.ndarray:
        return self._switched(t, xc, q)

    def advance(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, next state) with the switch evaluated once."""
        nxt = self._switched(t, xc, q)
        return self._law(t, nxt[..., 0], q), nxt

    def _law(self, t: float, k: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(u1, u2) of (6.32)-(6.33) for the latched k."""
        zero = np.abs(k) < K_FLOOR
        k_safe = np.where(zero, 1.0, k)
        fs = self.f_values(t)
        gam = self.gamma(t, fs)
        u2 = gam[0] * q[..., 1]
        for j in range(3, self.n + 1):  # s_j = x_j / k^(j-2) by repeated division: no power of k is formed
            s = q[..., j - 1]
            for _ in range(j - 2):
                s = s / k_safe
            u2 = u2 + gam[j - 2] * s
        u2 = np.where(zero, -self.lambdas[0] * q[..., 1], u2)
        u1 = np.where(zero, 0.0, k) * fs[0]
        return np.stack([u1, u2], axis=-1)


def c_parts(law: ChainedStabilizer) -> tuple[tuple[Constant, ...], tuple[CFunction, ...], str, tuple[str, ...]]:
    """What the C of ``nh_chained.h`` needs of a chained law (also the trailer law's inner one).

    Gamma~ of (6.33) for the law's dimension, and for an f given as an expression in t its program (``chained_f``),
    beta and the period it was checked with (fixed at export: then no output reads the period).

    Parameters
    ----------
    law : ChainedStabilizer
        The law.

    Returns
    -------
    tuple
        (constants, functions, ", f = <expression>" or "" for the description, the tunable parameters no output
        reads at initialization).

    Raises
    ------
    ValueError
        For an f given as Python callables (only an expression in t has a C form).
    """
    consts = [Constant("K_FLOOR", K_FLOOR, "|k| below this counts as k = 0"),
              Constant("SWITCH_TOLERANCE", SWITCH_TOLERANCE, "relative slack of the switching times")]
    functions = [CFunction("chained_gamma", law.law.gamma_program, {"fd": len(law.law.f), "lm": len(law.law.lam)},
                           "gam", f"Gamma~ of (6.33) for n = {law.n}, from chained_symbolic")]
    if law.default_f:
        return tuple(consts), tuple(functions), "", ()
    if law.f_program is None:
        raise ValueError("f given as Python callables cannot be exported: give f as an expression in t "
                         "(e.g. f=\"sin(t/2)**4\"), which the FMU evaluates as compiled C")
    consts += [Constant("NH_CUSTOM_F", 1, "f is the generated chained_f"), Constant("NH_BETA", law.beta, "beta"),
               Constant("NH_F_PERIOD", law.period, "the period f was checked with, s")]
    functions.append(CFunction("chained_f", law.f_program, {"tv": 1}, "fd", f"f = {law.f_expr} and its derivatives"))
    return tuple(consts), tuple(functions), f", f = {law.f_expr}", ("period",)


def c_model(law: ChainedStabilizer) -> CModel:
    """The C kernel ``chained.c`` for the law's dimension.

    Parameters
    ----------
    law : ChainedStabilizer
        The law.

    Returns
    -------
    CModel
        Its description.
    """
    consts, functions, f_text, init_free = c_parts(law)
    return CModel("chained.c", f"chained-form stabiliser (6.32)-(6.33), n = {law.n}{f_text}",
                  signals.chained_state(law.n), signals.CHAINED_COMMAND, STATE,
                  constants=(Constant("CHAINED_N", law.n, "the chained dimension"), *consts), functions=functions,
                  init_free=init_free, unread={"u1": ("lambdas",)})  # u1 = k f(t) (6.32)


SPEC = LawSpec("chained", ChainedStabilizer, PARAMS, "K-exponential stabiliser of chained systems (6.32)-(6.33)",
               example={"n": 4}, c_model=c_model, plants=("chained_system",),
               plant_params=lambda law: {"n": law.n}, dt=0.05)
