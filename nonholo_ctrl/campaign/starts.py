"""Start distributions of a campaign (uniform box, ring, file), drawn once per campaign from its seed."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nonholo_ctrl.campaign.errors import SpecError
from nonholo_ctrl.campaign.seeds import starts_rng

START_KINDS = ("box", "ring", "file")


@dataclass(frozen=True)
class StartSpec:
    """A distribution of starts (the ``starts`` entry of a campaign spec).

    Parameters
    ----------
    kind : {"ring", "box", "file"}, default "ring"
        "box": uniform in [low, high] per state; "ring": (x, y) uniform in the annulus radius[0] <= r <= radius[1],
        heading uniform in ``heading``, further angle states equal to the heading, other states 0; "file": the first
        ``n`` rows of the array at ``path``.
    n : int, default 100
        Starts per cell; > 0.
    low, high : tuple of float, default ()
        "box": the bounds, one per state, in the state's units.
    radius : tuple of float, default (1.0, 1.0)
        "ring": the annulus' radii, m; 0 <= radius[0] <= radius[1].
    heading : tuple of float, default (-pi, pi)
        "ring": the heading's interval, rad.
    path : str, default ""
        "file": a .npy or .csv array of shape (>= n, n_states).
    """

    kind: str = "ring"
    n: int = 100
    low: tuple[float, ...] = ()
    high: tuple[float, ...] = ()
    radius: tuple[float, float] = (1.0, 1.0)
    heading: tuple[float, float] = (-math.pi, math.pi)
    path: str = ""


def _pair(value, name: str) -> tuple[float, float]:
    if not isinstance(value, tuple) or len(value) != 2:
        raise SpecError(f"starts.{name} must be [low, high], got {value!r}")
    lo, hi = (float(v) for v in value)
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
        raise SpecError(f"starts.{name} must be finite with low <= high, got {value!r}")
    return lo, hi


def _read_file(path: str) -> np.ndarray:
    p = Path(path)
    if not p.is_file():
        raise SpecError(f"starts.path {path!r} is not a file")
    try:
        arr = np.load(p) if p.suffix == ".npy" else np.loadtxt(p, delimiter=",", ndmin=2)
    except ValueError as exc:
        raise SpecError(f"starts.path {path!r}: {exc}") from None
    return np.atleast_2d(np.asarray(arr, dtype=float))


def check_n(starts: StartSpec) -> int:
    """The number of starts checked.

    Parameters
    ----------
    starts : StartSpec
        The distribution.

    Returns
    -------
    int
        ``starts.n``.

    Raises
    ------
    SpecError
        Unless ``starts.n`` is a positive integer.
    """
    if isinstance(starts.n, bool) or not isinstance(starts.n, int) or starts.n < 1:
        raise SpecError(f"starts.n must be a positive integer, got {starts.n!r}")
    return starts.n


def check_starts(starts: StartSpec, n_states: int) -> None:
    """Check that ``starts`` can give (n, n_states) finite starts.

    Parameters
    ----------
    starts : StartSpec
        The distribution.
    n_states : int
        The plant's state size.

    Raises
    ------
    SpecError
        One line naming the bad entry.
    """
    if starts.kind not in START_KINDS:
        raise SpecError(f"starts.kind must be one of {START_KINDS}, got {starts.kind!r}")
    check_n(starts)
    if starts.kind == "box":
        for name in ("low", "high"):
            value = getattr(starts, name)
            if not isinstance(value, tuple) or len(value) != n_states:
                raise SpecError(f"starts.{name} must list {n_states} numbers (one per state), got {value!r}")
        for lo, hi in zip(starts.low, starts.high, strict=True):
            _pair((lo, hi), "low/high")
    elif starts.kind == "ring":
        r0, _ = _pair(starts.radius, "radius")
        if r0 < 0:
            raise SpecError(f"starts.radius must be >= 0, got {starts.radius!r}")
        _pair(starts.heading, "heading")
        if n_states < 3:
            raise SpecError("starts.kind 'ring' needs a plant with states x, y, theta")
    else:
        arr = _read_file(starts.path)
        if arr.shape[1] != n_states or arr.shape[0] < starts.n or not np.all(np.isfinite(arr)):
            raise SpecError(f"starts.path {starts.path!r} must hold at least n = {starts.n} finite rows of "
                            f"{n_states} numbers, got shape {arr.shape}")


def draw_starts(starts: StartSpec, state_names: Sequence[str], seed: int) -> np.ndarray:
    """The campaign's starts, identical for every cell (common random numbers across the grid).

    Parameters
    ----------
    starts : StartSpec
        The distribution.
    state_names : sequence of str
        The plant's state names ("theta*" states take the heading of a "ring").
    seed : int
        The campaign's seed.

    Returns
    -------
    ndarray, shape (n, n_states)
        The starts.

    Raises
    ------
    SpecError
        If ``starts`` cannot give them.
    """
    names = tuple(state_names)
    n_states = len(names)
    check_starts(starts, n_states)
    rng = starts_rng(seed)
    if starts.kind == "box":
        return rng.uniform(np.asarray(starts.low, float), np.asarray(starts.high, float), (starts.n, n_states))
    if starts.kind == "file":
        return _read_file(starts.path)[: starts.n]
    r0, r1 = starts.radius
    r = np.sqrt(rng.uniform(r0**2, r1**2, starts.n))  # uniform in the annulus' area
    phi = rng.uniform(-np.pi, np.pi, starts.n)
    heading = rng.uniform(*starts.heading, starts.n)
    q = np.zeros((starts.n, n_states))
    q[:, 0], q[:, 1] = r * np.cos(phi), r * np.sin(phi)
    for i, name in enumerate(names[2:], start=2):
        if name.startswith("theta"):
            q[:, i] = heading
    return q
