"""Command bounds that keep the curvature: (v, omega) scaled down by one factor, so the cart stays on the path the
law steers it along (a clip of omega alone would leave it). Used by the trailer law and the path follower; the FMUs'
C (``nh_bound_commands`` in nh_math.h) computes the same operations."""

from __future__ import annotations

import numpy as np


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
