"""Argument checks shared by every layer: clear ``ValueError``s that name the argument.

Scalars must be real numbers: a ``bool`` (``True`` would silently become 1.0) and a string (``'0.01'``) are
refused, naming the argument, as is anything ``float()`` cannot convert.
"""

from __future__ import annotations

import numbers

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


def _real(value, name: str, what: str) -> float:
    """``value`` as a float; ValueError naming ``name`` for bools, strings and non-numbers."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name} must be {what}, got {value!r} ({type(value).__name__})")
    try:
        return float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be {what}, got {value!r}") from exc


def positive(value, name: str, upper: float | None = None) -> float:
    """Return ``value`` as a float after checking it is finite, strictly positive and at most ``upper``."""
    x = _real(value, name, "a positive number")
    if not np.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    if upper is not None and x > upper:
        raise ValueError(f"{name} must be at most {upper:g}, got {value!r}")
    return x


def non_negative(value, name: str, upper: float | None = None) -> float:
    """Return ``value`` as a float after checking it is finite, >= 0 and at most ``upper``."""
    x = _real(value, name, "a non-negative number")
    if not np.isfinite(x) or x < 0.0:
        raise ValueError(f"{name} must be non-negative and finite, got {value!r}")
    if upper is not None and x > upper:
        raise ValueError(f"{name} must be at most {upper:g}, got {value!r}")
    return x


def finite(value, name: str) -> float:
    """Return ``value`` as a finite float."""
    x = _real(value, name, "a finite number")
    if not np.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x


def integer(value, name: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """Return ``value`` as an int after checking it is an integral number (not a bool) in [minimum, maximum]."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, numbers.Real)):
        raise ValueError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    # typeshed's numbers.Real declares no __int__ / __float__ (python/mypy#3186); it is a real number here
    if not np.isfinite(value) or int(value) != value:  # type: ignore[call-overload]
        raise ValueError(f"{name} must be an integer, got {value!r}")
    n = int(value)  # type: ignore[call-overload]
    if minimum is not None and n < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    if maximum is not None and n > maximum:
        raise ValueError(f"{name} must be <= {maximum}, got {value!r}")
    return n


def goal_configuration(goal, name: str = "goal") -> np.ndarray:
    """A goal configuration (x, y, theta) as a finite float array of shape (3,)."""
    g = as_finite_array(goal, name)
    if g.shape != (3,):
        raise ValueError(f"{name} must be (x, y, theta), got {goal!r}")
    return g
