"""Command bounds that keep the curvature: (v, omega) scaled down by one factor, so the cart stays on the path the
law steers it along (a clip of omega alone would leave it). Used by the trailer law and the path follower; the FMUs'
C (``nh_bound_commands`` in nh_math.h) computes the same operations."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from nonholo_ctrl.protocol import Controller


def shrink(value: np.ndarray, bound: float) -> np.ndarray:
    """min(1, bound / abs(value)) without dividing by small numbers.

    Parameters
    ----------
    value : numpy.ndarray
        The commands to bound.
    bound : float
        The bound (> 0, may be inf).

    Returns
    -------
    numpy.ndarray
        The factor in (0, 1] per element.
    """
    over = np.abs(value) > bound
    return np.where(over, bound / np.where(over, np.abs(value), 1.0), 1.0)


def bound_commands(v: np.ndarray, omega: np.ndarray, max_speed: float, max_turn_rate: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(v, omega) scaled by one factor so that abs(v) <= max_speed and abs(omega) <= max_turn_rate, omega / v unchanged.

    The factor is s = min(1, max_speed / abs(v), max_turn_rate / abs(omega)); the products are then clipped to the
    bounds (which only rounding can exceed).

    Parameters
    ----------
    v : numpy.ndarray
        Speeds, m/s.
    omega : numpy.ndarray
        Turning rates, rad/s (same shape as ``v``).
    max_speed : float
        Speed bound, m/s (> 0, may be inf).
    max_turn_rate : float
        Turning-rate bound, rad/s (> 0, may be inf).

    Returns
    -------
    tuple of numpy.ndarray
        The bounded (v, omega).
    """
    scale = np.minimum(shrink(v, max_speed), shrink(omega, max_turn_rate))
    return (np.clip(v * scale, -max_speed, max_speed), np.clip(omega * scale, -max_turn_rate, max_turn_rate))


class BoundedController:
    """A cart law whose (v, omega) outputs pass through :func:`bound_commands`: what a vehicle with these limits does
    with the law's commands (the MAVLink bridge bounds its setpoints the same way). Its state and update are the
    law's; every other attribute (``goal``, ``reference``, ...) is read from the law.

    Parameters
    ----------
    law : Controller
        A cart law with outputs (v, omega).
    max_speed : float
        The bound on abs(v), m/s; > 0 (inf: no limit).
    max_turn_rate : float
        The bound on abs(omega), rad/s; > 0 (inf: no limit).

    Raises
    ------
    ValueError
        Naming the bound, if it is not positive.
    """

    def __init__(self, law: Controller, max_speed: float, max_turn_rate: float):
        for name, value in (("max_speed", max_speed), ("max_turn_rate", max_turn_rate)):
            if not (value > 0):  # inf allowed: no limit
                raise ValueError(f"{name} must be positive (inf: no limit), got {value!r}")
        self.law, self.max_speed, self.max_turn_rate = law, float(max_speed), float(max_turn_rate)

    def __getattr__(self, name: str):
        if name == "law":  # not yet set (unpickling): avoid recursion
            raise AttributeError(name)
        return getattr(self.law, name)

    def _bound(self, u: np.ndarray) -> np.ndarray:
        v, omega = bound_commands(u[..., 0], u[..., 1], self.max_speed, self.max_turn_rate)
        return np.stack([v, omega], axis=-1)

    def output(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The law's output, bounded keeping the curvature."""
        return self._bound(np.asarray(self.law.output(t, xc, q), dtype=float))

    def update(self, t: float, xc: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The law's next state (the bound does not change it)."""
        return self.law.update(t, xc, q)

    def advance(self, t: float, xc: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bounded output and next state from one evaluation of the law."""
        if hasattr(self.law, "advance"):
            u, xc_next = self.law.advance(t, xc, q)
        else:
            u, xc_next = self.law.output(t, xc, q), self.law.update(t, xc, q)
        return self._bound(np.asarray(u, dtype=float)), xc_next
