"""Chained form of a car with n trailers (Theorem 5.1): xi = F(z) (5.13)-(5.21) and u = G(z) nu (5.22)-(5.23).

The configuration is q = (x, y, theta_0, ..., theta_n) with (x, y) the rear trailer's axle centre (model (5.1));
the thesis's reordered state is z = (x, theta_0, ..., theta_n, y). The transformation is derived once per n with
sympy by the recursion of the theorem, literally:

    xi_{n+3} = y, xi_{n+2} = tan theta_n, xi_{n+1} = tan(theta_{n-1} - theta_n) / c_{n+1},
    xi_i = tan(theta_{i-2} - theta_{i-1}) / c_i + tau_i,  tau_i = (d xi_{i+1} / d theta_i..n) . f_i..n  (i = n..2),

with p_i of (5.6), f_i of (5.9) and c_i of (5.20) (c_{n+1} = d_n cos^3 theta_n, so (5.17) is (5.15) for i = n+1).

To keep the derivation fast (n = 6 in a fraction of a second; trigonometric sympy trees take minutes there), it is
done in the relative angles a_m = theta_{m-1} - theta_m (m = 1..n), a_{n+1} = theta_n, through T_m = tan a_m,
R_m = 1/cos a_m and e_j = 1/d_j: then 1/p_i = prod_{m>i} R_m, f_i = e_i T_i / p_i, 1/c_i is a monomial, and
d T_m / d a_m = R_m^2, d R_m / d a_m = R_m T_m, d/d theta_j = d/d a_{j+1} - d/d a_j, so every xi_i and tau_i is a
polynomial with integer coefficients in (T, R, e) (sympy's sparse polynomial ring). The polynomials are compiled
to straight-line programs (:mod:`nonholo_ctrl.straight_line`: vectorised numpy, and the same operations printed as
C for the FMUs) and cached (:func:`derivation`, :func:`kernel`). T_m and R_m are evaluated as sin a_m / cos a_m and
1 / cos a_m: numpy's float64 sin and cos are glibc's, its tan is not (one ulp apart on about 0.5 % of angles).

The inverse is solved through the triangular structure of the Jacobian: c_i and tau_i depend on theta_{i-1..n}
only, so each row i is solved exactly for its diagonal variable, from the bottom up:
tan a_{n+1} = xi_{n+2} and tan a_{i-1} = c_i (xi_i - tau_i) (i = n+1..2). Hence F maps the validity domain (all
cos(theta_{i-1} - theta_i) > 0 and cos theta_n > 0) one-to-one onto the whole of R^(n+3); from_chained returns
the angles with every a_m in (-pi/2, pi/2). In floating point the back-substitution overflows far from the
origin (the polynomials hold powers of sec a_m, which grows like |xi|): :func:`from_chained` then raises a
ValueError naming xi instead of returning NaN. The reach shrinks with n (the powers grow), so the check is on the
computed values, not on a fixed bound; measured: one trailer, every finite xi; up to four trailers, every xi with
max |xi_i| <= 1e20 (``tests/test_car_trailers.py``).

Trailer lengths must lie in [:data:`MIN_LENGTH`, :data:`MAX_LENGTH`] = [1e-3, 1e3] m: the polynomials hold powers
of 1/d_j up to about 2n, which overflow or underflow for lengths far outside any vehicle's.

The lengths d_1..d_n enter as arguments of the compiled functions, so one derivation serves every car with n
trailers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt
import sympy as sp
from sympy.polys.rings import ring

from nonholo_ctrl import straight_line
from nonholo_ctrl._validation import as_finite_array

#: Shortest and longest trailer length d_i accepted (m).
MIN_LENGTH, MAX_LENGTH = 1e-3, 1e3


class CompiledPolynomial:
    """A sparse integer polynomial compiled to a :class:`~nonholo_ctrl.straight_line.Program`.

    Call it with the generator values (arrays broadcast) to evaluate it.

    Parameters
    ----------
    poly : sympy.polys.rings.PolyElement
        The polynomial (sympy's sparse ring element).
    symbols : tuple of sympy.Symbol
        Its generators, in order.
    """

    def __init__(self, poly: sp.Poly, symbols: tuple):
        self.expr_terms = [
            sp.Integer(int(c)) * sp.Mul(*[s**e for s, e in zip(symbols, m, strict=True)]) for m, c in poly.terms()
        ]
        self.n_terms = len(self.expr_terms)
        self._func = straight_line.program([self.expr()], symbols).function()

    def __call__(self, *values) -> np.ndarray:
        return np.asarray(self._func(*values)[0], dtype=float)

    def expr(self) -> sp.Expr:
        """The polynomial as a sympy expression in T, R, e."""
        return sp.Add(*self.expr_terms)


@dataclass(frozen=True)
class ChainedFormDerivation:
    """Polynomials of Theorem 5.1 for n trailers in T_m = tan a_m, R_m = sec a_m (m = 1..n+1), e_j = 1/d_j.

    Attributes
    ----------
    n : int
        Number of trailers.
    symbols : tuple
        (T_1..T_{n+1}, R_1..R_{n+1}, e_1..e_n).
    xi : tuple of CompiledPolynomial
        xi_2..xi_{n+2}.
    inv_c : tuple of CompiledPolynomial
        1/c_2..1/c_{n+1} of (5.20).
    tau : tuple of CompiledPolynomial
        tau_1..tau_n of (5.21) (tau_1 enters (5.23)).
    j22 : CompiledPolynomial
        d xi_2 / d theta_0, which the proof gives as 1 / (cos^2(theta_0 - theta_1) c_2).
    inv_p0 : CompiledPolynomial
        1/p_0 of (5.6).
    """

    n: int
    symbols: tuple  # (T_1..T_{n+1}, R_1..R_{n+1}, e_1..e_n)
    xi: tuple  # xi_2..xi_{n+2}
    inv_c: tuple  # 1/c_2..1/c_{n+1} of (5.20)
    tau: tuple  # tau_1..tau_n of (5.21) (tau_1 enters (5.23))
    j22: CompiledPolynomial  # d xi_2 / d theta_0, which the proof gives as 1 / (cos^2(theta_0 - theta_1) c_2)
    inv_p0: CompiledPolynomial  # 1/p_0 of (5.6)


@lru_cache(maxsize=32)
def derivation(n: int) -> ChainedFormDerivation:
    """Derive Theorem 5.1 for n >= 1 trailers with sympy and compile it to numpy (cached per n)."""
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"n must be an integer >= 1 (the number of trailers), got {n!r}")
    n = int(n)
    names = [f"T{m}" for m in range(1, n + 2)] + [f"R{m}" for m in range(1, n + 2)] + [f"e{j}" for j in range(1, n + 1)]
    ring_, *gens = ring(",".join(names), sp.ZZ)
    T = {m: gens[m - 1] for m in range(1, n + 2)}
    R = {m: gens[n + m] for m in range(1, n + 2)}
    e = {j: gens[2 * n + 1 + j] for j in range(1, n + 1)}

    def d_a(p, m: int):  # d/d a_m
        return p.diff(T[m]) * R[m] ** 2 + p.diff(R[m]) * R[m] * T[m]

    def d_theta(p, j: int):  # theta_j enters a_j = theta_{j-1} - theta_j and a_{j+1} = theta_j - theta_{j+1}
        return d_a(p, j + 1) - (d_a(p, j) if j >= 1 else ring_.zero)

    def prod(factors):
        out = ring_.one
        for x in factors:
            out = out * x
        return out

    inv_p = {i: prod(R[m] for m in range(i + 1, n + 2)) for i in range(n + 1)}  # (5.6)
    f = {i: e[i] * T[i] * inv_p[i] for i in range(1, n + 1)}  # (5.9)
    inv_c = {i: inv_p[i - 1] ** 2 * prod(e[j] * inv_p[j] for j in range(i - 1, n + 1)) for i in range(2, n + 2)}
    xi = {n + 2: T[n + 1], n + 1: T[n] * inv_c[n + 1]}  # (5.18), (5.17)
    tau = {}

    def tau_of(i: int):  # (5.21)
        out = ring_.zero
        for j in range(i, n + 1):
            out += d_theta(xi[i + 1], j) * f[j]
        return out

    for i in range(n, 1, -1):  # (5.15)-(5.16)
        tau[i] = tau_of(i)
        xi[i] = T[i - 1] * inv_c[i] + tau[i]
    tau[1] = tau_of(1)
    syms = tuple(ring_.symbols)

    def comp(p) -> CompiledPolynomial:
        return CompiledPolynomial(p, syms)

    return ChainedFormDerivation(
        n=n, symbols=syms,
        xi=tuple(comp(xi[i]) for i in range(2, n + 3)),
        inv_c=tuple(comp(inv_c[i]) for i in range(2, n + 2)),
        tau=tuple(comp(tau[i]) for i in range(1, n + 1)),
        j22=comp(d_a(xi[2], 1)), inv_p0=comp(inv_p[0]),
    )


def _relative(q, n: int) -> tuple[list, list]:
    """T_m = tan a_m = sin a_m / cos a_m and R_m = 1/cos a_m of the relative angles a_m of q (m = 1..n+1)."""
    th = [q[..., 2 + i] for i in range(n + 1)] + [0.0]
    a = [th[m - 1] - th[m] for m in range(1, n + 2)]
    cos = [np.cos(v) for v in a]
    return [np.sin(v) / c for v, c in zip(a, cos, strict=True)], [1.0 / c for c in cos]


@lru_cache(maxsize=32)
def kernel(n: int) -> straight_line.Program:
    """The trailer law's kernel for n trailers as one program in (T, R, e): xi_2..xi_{n+2}, then 1/p_0, tau_1 and
    J_22 of (5.22)-(5.23), common sub-expressions shared (:func:`chained_terms`; the trailer FMU prints it as C)."""
    der = derivation(n)
    exprs = [p.expr() for p in der.xi] + [der.inv_p0.expr(), der.tau[0].expr(), der.j22.expr()]
    return straight_line.program(exprs, der.symbols)


@lru_cache(maxsize=32)
def _kernel_function(n: int):
    return kernel(n).function()


def domain_margin(q: npt.ArrayLike, n: int) -> np.ndarray:
    """min(cos(theta_{i-1} - theta_i) for i = 1..n, cos theta_n): the domain of Theorem 5.1 is margin > 0.

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        Configurations (x, y, theta_0..theta_n).
    n : int
        Number of trailers.

    Returns
    -------
    numpy.ndarray
        The margin, shape ``(...)``, in [-1, 1].
    """
    q = np.asarray(q, dtype=float)
    th = q[..., 2 : 3 + n]
    rel = np.cos(th[..., :-1] - th[..., 1:])
    return np.minimum(rel.min(axis=-1), np.cos(th[..., -1]))


def check_lengths(lengths: npt.ArrayLike) -> tuple[float, ...]:
    """The trailer lengths d_1..d_n as floats.

    Parameters
    ----------
    lengths : sequence of float
        d_1..d_n, m.

    Returns
    -------
    tuple of float
        The lengths.

    Raises
    ------
    ValueError
        Unless a non-empty sequence in [MIN_LENGTH, MAX_LENGTH].
    """
    d = as_finite_array(lengths, "lengths")
    if d.ndim != 1 or d.size < 1 or np.any(d <= 0.0):
        raise ValueError(f"lengths must be a non-empty sequence of positive numbers, got {lengths!r}")
    if np.any(d < MIN_LENGTH) or np.any(d > MAX_LENGTH):
        raise ValueError(f"lengths must lie in [{MIN_LENGTH:g}, {MAX_LENGTH:g}] m, got {lengths!r}")
    return tuple(float(v) for v in d)


def _checked_state(q, lengths: tuple, name: str) -> np.ndarray:
    n = len(lengths)
    q = as_finite_array(q, name, last_dim=n + 3)
    margin = domain_margin(q, n)
    if np.any(margin <= 0.0):
        idx = np.unravel_index(int(np.argmin(margin)), margin.shape) if margin.ndim else ()
        raise ValueError(
            f"{name} is outside the validity domain of Theorem 5.1 (cos(theta_(i-1) - theta_i) > 0, cos theta_n > 0):"
            f" domain margin {float(np.min(margin)):.6g} at batch index {tuple(int(i) for i in idx)}"
        )
    return q


def _evaluation_point(q: npt.ArrayLike, lengths: Sequence[float]
                      ) -> tuple[np.ndarray, ChainedFormDerivation, list, list, list, tuple]:
    """Checked q, the cached derivation and its arguments (tan/sec of the relative angles, 1/d_i) at q."""
    d = check_lengths(lengths)
    n = len(d)
    q = _checked_state(q, d, "q")
    T, R = _relative(q, n)
    return q, derivation(n), T, R, [1.0 / v for v in d], q.shape[:-1]


def to_chained(q: npt.ArrayLike, lengths: Sequence[float]) -> np.ndarray:
    """xi = F(z) of (5.13)-(5.19).

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        Configurations (x, y, theta_0..theta_n) in (m, m, rad, ..., rad), inside the validity domain.
    lengths : sequence of float
        Trailer lengths d_1..d_n, m.

    Returns
    -------
    numpy.ndarray
        xi, shape ``(..., n + 3)``.

    Raises
    ------
    ValueError
        If q lies outside the validity domain.
    """
    q, der, T, R, e, shape = _evaluation_point(q, lengths)
    mid = [np.broadcast_to(p(*T, *R, *e), shape) for p in der.xi]
    return np.stack([q[..., 0], *mid, q[..., 1]], axis=-1)


def from_chained(xi: npt.ArrayLike, lengths: Sequence[float]) -> np.ndarray:
    """q = F^-1(xi): back-substitution through the triangular Jacobian (defined for every xi in R^(n+3)).

    Parameters
    ----------
    xi : array_like, shape (..., n + 3)
        Chained coordinates.
    lengths : sequence of float
        Trailer lengths d_1..d_n, m.

    Returns
    -------
    numpy.ndarray
        q = (x, y, theta_0..theta_n), every relative angle in (-pi/2, pi/2).

    Raises
    ------
    ValueError
        Naming xi where the evaluation overflows in floating point (far from the origin, see the module).
    """
    d = check_lengths(lengths)
    n = len(d)
    xi = as_finite_array(xi, "xi", last_dim=n + 3)
    der = derivation(n)
    shape = xi.shape[:-1]
    e = [1.0 / v for v in d]
    T = [np.zeros(shape) for _ in range(n + 1)]  # placeholders never enter the rows still to be solved
    R = [np.ones(shape) for _ in range(n + 1)]
    T[n] = xi[..., n + 1]  # row n+2: tan a_{n+1} = xi_{n+2}
    R[n] = np.hypot(1.0, T[n])
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for i in range(n + 1, 1, -1):  # row i solved for a_{i-1} (theta_{i-2}), given a_i..a_{n+1}
            c_i = 1.0 / der.inv_c[i - 2](*T, *R, *e)
            tau_i = 0.0 if i == n + 1 else der.tau[i - 1](*T, *R, *e)
            T[i - 2] = c_i * (xi[..., i - 1] - tau_i)
            R[i - 2] = np.hypot(1.0, T[i - 2])
    bad = ~np.logical_and.reduce([np.isfinite(t) & np.isfinite(r) for t, r in zip(T, R, strict=True)])
    if np.any(bad):
        idx = np.argwhere(np.atleast_1d(bad))[0].tolist() if bad.ndim else []
        raise ValueError(f"xi is too far from the origin for floating point: the back-substitution of Theorem 5.1 "
                         f"overflows (first at batch index {tuple(idx)}, max |xi| = {float(np.max(np.abs(xi))):.3g})")
    a = [np.arctan(t) for t in T]
    th = [a[n]]
    for m in range(n, 0, -1):  # theta_{m-1} = theta_m + a_m
        th.insert(0, th[0] + a[m - 1])
    return np.stack([xi[..., 0], xi[..., n + 2], *[np.broadcast_to(t, shape) for t in th]], axis=-1)


def input_map(q: npt.ArrayLike, lengths: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p_0, tau_1, J_22) at q: u1 = p_0 v_0 and u2 = J_22 omega + tau_1 u1 of (5.22)-(5.23).

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        Configurations (x, y, theta_0..theta_n) in (m, m, rad, ..., rad), inside the validity domain.
    lengths : sequence of float
        Trailer lengths d_1..d_n, m.

    Returns
    -------
    tuple of numpy.ndarray
        p_0, tau_1 and J_22, each of shape ``(...)``.
    """
    q, der, T, R, e, shape = _evaluation_point(q, lengths)
    p0 = 1.0 / np.broadcast_to(der.inv_p0(*T, *R, *e), shape)
    tau1 = np.broadcast_to(der.tau[0](*T, *R, *e), shape)
    j22 = np.broadcast_to(der.j22(*T, *R, *e), shape)
    return p0, tau1, j22


def chained_terms(q: np.ndarray, lengths: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(xi, p_0, tau_1, J_22) at q from one evaluation of tan/sec; no checks (q must lie in the domain).

    The kernel of the trailer law: xi = F(z) and the input map of (5.22)-(5.23) share the relative angles.

    Parameters
    ----------
    q : numpy.ndarray, shape (..., n + 3)
        Configurations inside the validity domain (not checked).
    lengths : tuple of float
        Checked trailer lengths d_1..d_n, m.

    Returns
    -------
    tuple of numpy.ndarray
        xi ``(..., n + 3)`` and p_0, tau_1, J_22 ``(...)``.
    """
    n = len(lengths)
    T, R = _relative(q, n)
    e = [1.0 / v for v in lengths]
    shape = q.shape[:-1]
    *mid, inv_p0, tau1, j22 = (np.broadcast_to(np.asarray(v, dtype=float), shape)
                               for v in _kernel_function(n)(*T, *R, *e))
    xi = np.stack([q[..., 0], *mid, q[..., 1]], axis=-1)
    return xi, 1.0 / inv_p0, tau1, j22


def inputs_to_chained(q: npt.ArrayLike, nu: npt.ArrayLike, lengths: Sequence[float]) -> np.ndarray:
    """u = G(z) nu of (5.22)-(5.23): u1 = p_0 v_0, u2 = J_22 omega + tau_1 u1.

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        Configurations (x, y, theta_0..theta_n) in (m, m, rad, ..., rad), inside the validity domain.
    lengths : sequence of float
        Trailer lengths d_1..d_n, m.
    nu : array_like, shape (..., 2)
        (v_0, omega): the car's speed (m/s) and turning rate (rad/s).

    Returns
    -------
    numpy.ndarray
        u = (u1, u2), shape ``(..., 2)``.
    """
    p0, tau1, j22 = input_map(q, lengths)
    nu = as_finite_array(nu, "nu", last_dim=2)
    u1 = p0 * nu[..., 0]
    return np.stack([u1, j22 * nu[..., 1] + tau1 * u1], axis=-1)


def inputs_from_chained(q: npt.ArrayLike, u: npt.ArrayLike, lengths: Sequence[float]) -> np.ndarray:
    """nu = G^-1(z) u: v_0 = u1 / p_0, omega = (u2 - tau_1 u1) / J_22 (the sign of tau_1 is - ; see the notes).

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        Configurations (x, y, theta_0..theta_n) in (m, m, rad, ..., rad), inside the validity domain.
    lengths : sequence of float
        Trailer lengths d_1..d_n, m.
    u : array_like, shape (..., 2)
        Chained inputs (u1, u2).

    Returns
    -------
    numpy.ndarray
        nu = (v_0, omega) in (m/s, rad/s), shape ``(..., 2)``.
    """
    p0, tau1, j22 = input_map(q, lengths)
    u = as_finite_array(u, "u", last_dim=2)
    return np.stack([u[..., 0] / p0, (u[..., 1] - tau1 * u[..., 0]) / j22], axis=-1)
