"""Gain design of section 3.3.4: k from T_alpha, n_alpha; gamma by minimising (3.45) over epsilon."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import finite, positive

#: zeta of Lemma 3.2 (3): |b1 - 1| <= zeta |alpha|.
ZETA = 1.0 + np.pi / 2.0


@dataclass(frozen=True)
class DesignedGains:
    """Gains of the circle law and the epsilon at which (3.45) is minimal.

    Parameters
    ----------
    k : float
        Gain k of (3.23), 1/s.
    gamma : float
        Gain gamma of (3.22), 1/s.
    epsilon : float
        The epsilon in (0, 1) minimising (3.45).
    T_epsilon : float
        T_epsilon of (3.39) at that epsilon, s.
    """

    k: float
    gamma: float
    epsilon: float
    T_epsilon: float


def t_epsilon(epsilon: npt.ArrayLike, k: float, alpha0: float = np.pi) -> np.ndarray:
    """T_epsilon of (3.39): the time after which b1^2 >= (1 - epsilon)^2, worst case abs(alpha(0)) = pi.

    Parameters
    ----------
    epsilon : array_like
        epsilon in (0, 1).
    k : float
        Gain k of (3.23), 1/s.
    alpha0 : float, default pi
        abs(alpha(0)), rad.

    Returns
    -------
    numpy.ndarray
        T_epsilon in s (0 where abs(alpha0) < epsilon / ZETA).
    """
    epsilon = np.asarray(epsilon, dtype=float)
    return np.where(abs(alpha0) >= epsilon / ZETA, np.log(ZETA * abs(alpha0) / epsilon) / k, 0.0)


def gamma_bound(epsilon: npt.ArrayLike, k: float, T_a: float, n_a: float) -> np.ndarray:
    """The right-hand side of (3.45): -ln(n_a) / ((1 - epsilon)^2 (T_a - T_epsilon)), inf where T_eps >= T_a.

    Parameters
    ----------
    epsilon : array_like
        epsilon in (0, 1).
    k : float
        Gain k of (3.23), 1/s.
    T_a : float
        Wanted convergence time of a, s.
    n_a : float
        Wanted fraction a(T_a) / a(0), in (0, 1).

    Returns
    -------
    numpy.ndarray
        The smallest gamma meeting (3.45), 1/s.
    """
    epsilon = np.asarray(epsilon, dtype=float)
    span = T_a - t_epsilon(epsilon, k)
    with np.errstate(divide="ignore"):
        return np.where(span > 0.0, -np.log(n_a) / ((1.0 - epsilon) ** 2 * np.where(span > 0, span, 1.0)), np.inf)


def design_gains(T_a: float, T_alpha: float, n_a: float, n_alpha: float) -> DesignedGains:
    """Section 3.3.4: k = -ln(n_alpha) / T_alpha and gamma = min over epsilon in (0, 1) of (3.45).

    ``design_gains(5, 1, 0.01, 0.01)`` gives k = 4.605, gamma = 1.293 at epsilon = 0.028 (the thesis prints
    k = 4.6, gamma = 1.3 and "epsilon = 0.28": the optimum is at 0.028).

    Parameters
    ----------
    T_a : float
        Time by which abs(a) has fallen to ``n_a`` times its initial value, s; > 0.
    T_alpha : float
        Time by which abs(alpha) has fallen to ``n_alpha`` times its initial value, s; > 0.
    n_a : float
        Remaining fraction of a at ``T_a``, in (0, 1).
    n_alpha : float
        Remaining fraction of alpha at ``T_alpha``, in (0, 1).

    Returns
    -------
    DesignedGains
        k, gamma (1/s), the optimal epsilon and its T_epsilon (s).

    Raises
    ------
    ValueError
        If a time is not positive, a fraction is outside (0, 1), or ``T_a`` is too short for the k of ``T_alpha``.
    """
    T_a = positive(T_a, "T_a")
    T_alpha = positive(T_alpha, "T_alpha")
    n_a, n_alpha = finite(n_a, "n_a"), finite(n_alpha, "n_alpha")
    for name, value in (("n_a", n_a), ("n_alpha", n_alpha)):
        if not 0.0 < value < 1.0:
            raise ValueError(f"{name} must lie in (0, 1), got {value!r}")
    k = -np.log(n_alpha) / T_alpha
    # T_epsilon < T_a requires epsilon > zeta pi exp(-k T_a).
    lo = ZETA * np.pi * np.exp(-k * T_a)
    if lo >= 1.0:
        raise ValueError(f"T_a={T_a!r} is too short for k={k:.4g}: no epsilon in (0, 1) satisfies T_epsilon < T_a")
    from scipy.optimize import minimize_scalar  # on first use: scipy.optimize is slow to import

    res = minimize_scalar(
        lambda e: float(gamma_bound(e, k, T_a, n_a)), bounds=(lo * (1 + 1e-9), 1.0 - 1e-9), method="bounded",
        options={"xatol": 1e-10},
    )
    eps = float(res.x)
    return DesignedGains(float(k), float(res.fun), eps, float(t_epsilon(eps, k)))
