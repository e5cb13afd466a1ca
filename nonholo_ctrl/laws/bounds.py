"""Command bounds that keep the curvature: (v, omega) scaled down by one factor, so the cart stays on the path the
law steers it along (a clip of omega alone would leave it). Used by the trailer law and the path follower; the FMUs'
C (``nh_bound_commands`` in nh_math.h) computes the same operations."""

from __future__ import annotations

import numpy as np


def shrink(value: np.ndarray, bound: float) -> np.ndarray:
    """min(1, bound / |value|) without dividing by small numbers."""
    over = np.abs(value) > bound
    return np.where(over, bound / np.where(over, np.abs(value), 1.0), 1.0)


def bound_commands(v: np.ndarray, omega: np.ndarray, max_speed: float, max_turn_rate: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(v, omega) times s = min(1, max_speed / |v|, max_turn_rate / |omega|), then clipped to the bounds (which only
    rounding can exceed): |v| <= max_speed, |omega| <= max_turn_rate, omega / v unchanged. Bounds may be inf."""
    scale = np.minimum(shrink(v, max_speed), shrink(omega, max_turn_rate))
    return (np.clip(v * scale, -max_speed, max_speed), np.clip(omega * scale, -max_turn_rate, max_turn_rate))
