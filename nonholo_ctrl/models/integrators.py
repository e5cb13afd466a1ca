"""Fixed-step integrators shared by the plants and the simulator (input held over the step)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Dynamics = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def euler_step(f: Dynamics, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """One explicit Euler step q + dt f(t, q, u).

    Parameters
    ----------
    f : callable
        The right-hand side ``f(t, q, u) -> dq/dt``.
    t : float
        Time at the start of the step, s.
    q : numpy.ndarray
        State at ``t``, shape ``(..., n_states)``.
    u : numpy.ndarray
        Input held over the step, shape ``(..., n_inputs)``.
    dt : float
        Step length, s.

    Returns
    -------
    numpy.ndarray
        The state at ``t + dt``.
    """
    return q + dt * f(t, q, u)


def rk4_step(f: Dynamics, t: float, q: np.ndarray, u: np.ndarray, dt: float, substeps: int = 1) -> np.ndarray:
    """Classical Runge-Kutta steps of total length dt with u held constant, in ``substeps`` pieces.

    Parameters
    ----------
    f : callable
        The right-hand side ``f(t, q, u) -> dq/dt``.
    t : float
        Time at the start of the step, s.
    q : numpy.ndarray
        State at ``t``, shape ``(..., n_states)``.
    u : numpy.ndarray
        Input held over the step, shape ``(..., n_inputs)``.
    dt : float
        Total step length, s.
    substeps : int, default 1
        Number of RK4 pieces of length ``dt / substeps``.

    Returns
    -------
    numpy.ndarray
        The state at ``t + dt``.
    """
    h = dt / substeps
    for i in range(substeps):
        ti = t + i * h
        k1 = f(ti, q, u)
        k2 = f(ti + 0.5 * h, q + 0.5 * h * k1, u)
        k3 = f(ti + 0.5 * h, q + 0.5 * h * k2, u)
        k4 = f(ti + h, q + h * k3, u)
        q = q + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return q


def _exact(plant, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return plant.step(t, q, u, dt)


def _euler(plant, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return euler_step(plant.f, t, q, u, dt)


def _rk4(plant, t: float, q: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    return rk4_step(plant.f, t, q, u, dt)


#: The integration methods of the closed-loop stepper and the plant blocks: "exact" is the plant's own ``step``
#: (the exact zero-order-hold solution where a closed form exists), "euler" and "rk4" integrate ``plant.f``
#: with the input held over the step.
METHODS: dict[str, Callable[..., np.ndarray]] = {"exact": _exact, "euler": _euler, "rk4": _rk4}


def method(name: str) -> Callable[..., np.ndarray]:
    """The step function ``(plant, t, q, u, dt) -> q_next`` of a method of :data:`METHODS`.

    Parameters
    ----------
    name : {"exact", "euler", "rk4"}
        The integration method.

    Returns
    -------
    callable
        ``step(plant, t, q, u, dt) -> q_next``.

    Raises
    ------
    ValueError
        If ``name`` is not a key of :data:`METHODS`.
    """
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ValueError(f"method must be one of {tuple(METHODS)}, got {name!r}") from None
