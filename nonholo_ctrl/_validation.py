"""Argument checks shared by every layer: clear ``ValueError``s that name the argument."""

from __future__ import annotations

import numpy as np


def as_finite_array(value, name: str, last_dim: int | None = None) -> np.ndarray:
    """Return ``value`` as a float array, refusing NaN/inf and a wrong trailing dimension."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if last_dim is not None and (arr.ndim == 0 or arr.shape[-1] != last_dim):
        raise ValueError(f"{name} must have shape (..., {last_dim}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist() if arr.size <= 12 else 'an array with NaN/inf'}")
    return arr


def positive(value, name: str) -> float:
    """Return ``value`` as a float after checking it is finite and strictly positive."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a positive number, got {value!r}") from exc
    if not np.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return x


def finite(value, name: str) -> float:
    """Return ``value`` as a finite float."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite number, got {value!r}") from exc
    if not np.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x


def integer(value, name: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """Return ``value`` as an int after checking it is a whole number (not a bool) within [minimum, maximum]."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)) \
            or not np.isfinite(value) or int(value) != value:
        raise ValueError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        lo = "-inf" if minimum is None else minimum
        hi = "inf" if maximum is None else maximum
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return v


def non_negative(value, name: str) -> float:
    """Return ``value`` as a float after checking it is finite and >= 0."""
    x = finite(value, name)
    if x < 0.0:
        raise ValueError(f"{name} must be non-negative, got {value!r}")
    return x


def goal_configuration(goal, name: str = "goal") -> np.ndarray:
    """A goal configuration (x, y, theta) as a finite float array of shape (3,)."""
    g = as_finite_array(goal, name)
    if g.shape != (3,):
        raise ValueError(f"{name} must be (x, y, theta), got {goal!r}")
    return g
