"""Posture metrics of a batched run, vectorised over the batch: the posture benchmark's and the campaigns' columns."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from nonholo_ctrl.geometry import wrap_angle

if TYPE_CHECKING:  # metrics sit beside simulate; only the type is needed
    from nonholo_ctrl.simulate import SimulationResult

#: Default convergence tolerance on the position and heading errors.
TOLERANCE = 1e-3
#: Two sign changes of v closer than this count as chattering, not as cusps.
CHATTER_WINDOW = 0.1

#: The columns :func:`posture_metrics` returns, in order.
METRIC_NAMES = (
    "settle_time", "final_position_error", "final_heading_error", "path_length", "cusps", "chatter", "effort",
    "peak_v", "peak_omega",
)


def _forward_fill_index(mask: np.ndarray) -> np.ndarray:
    """For every (i, j): the largest i' <= i with mask[i', j] (0 where there is none)."""
    rows = np.arange(mask.shape[0]).reshape((-1,) + (1,) * (mask.ndim - 1))
    return np.maximum.accumulate(np.where(mask, rows, 0), axis=0)


def sign_change_counts(time: np.ndarray, v: np.ndarray,
                       window: float = CHATTER_WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """(cusps, chatter) per batch member: sign changes of v with zeros skipped; a change within ``window`` of its
    previous or next change counts as chattering.

    Parameters
    ----------
    time : numpy.ndarray, shape (M,)
        Sample times, s.
    v : numpy.ndarray, shape (M, ...)
        The signal (e.g. the speed), per batch member.
    window : float, default CHATTER_WINDOW
        Two changes closer than this (s) count as chattering.

    Returns
    -------
    cusps : numpy.ndarray
        Number of sign changes per batch member.
    chatter : numpy.ndarray
        Number of those within ``window`` of another.
    """
    v = np.asarray(v, dtype=float)
    time = np.asarray(time, dtype=float).reshape((-1,) + (1,) * (v.ndim - 1))
    s = np.sign(v)
    last = np.take_along_axis(s, _forward_fill_index(s != 0.0), axis=0)  # sign of the last nonzero sample so far
    change = np.zeros(v.shape, dtype=bool)
    change[1:] = (s[1:] != 0.0) & (last[:-1] != 0.0) & (s[1:] != last[:-1])
    t_change = np.where(change, time, np.nan)
    # time of the previous change (strictly before) and of the next one (strictly after), per sample
    prev_idx = _forward_fill_index(change)
    prev_t = np.take_along_axis(t_change, prev_idx, axis=0)
    prev_t = np.concatenate([np.full((1,) + v.shape[1:], np.nan), prev_t[:-1]], axis=0)
    rev = change[::-1]
    next_idx = _forward_fill_index(rev)
    next_t = np.take_along_axis(t_change[::-1], next_idx, axis=0)
    next_t = np.concatenate([np.full((1,) + v.shape[1:], np.nan), next_t[:-1]], axis=0)[::-1]
    with np.errstate(invalid="ignore"):
        close = change & (((t_change - prev_t) < window) | ((next_t - t_change) < window))
    cusps = np.count_nonzero(change & ~close, axis=0)
    return cusps, np.count_nonzero(close, axis=0)


def errors(states: np.ndarray, state_names: Sequence[str],
           goal: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(position error, heading error) of states against ``goal`` or the origin.

    For cart plants (states x, y, theta...) the position error is ||(x, y) - goal|| and the heading error the
    largest abs(wrap(theta_i - theta_goal)) over the angle states (names starting with "theta"). For other plants
    (chained systems) the position error is the norm of the whole state and the heading error 0.

    Parameters
    ----------
    states : numpy.ndarray, shape (..., n)
        Plant states.
    state_names : sequence of str
        The plant's state names.
    goal : numpy.ndarray, shape (..., 3), optional
        The goal configuration(s); the origin when None.

    Returns
    -------
    position : numpy.ndarray
        Position error, m, shape ``(...)``.
    heading : numpy.ndarray
        Heading error, rad, shape ``(...)``.
    """
    states = np.asarray(states, dtype=float)
    names = tuple(state_names)
    if names[:2] != ("x", "y") or len(names) < 3 or not names[2].startswith("theta"):
        return np.linalg.norm(states, axis=-1), np.zeros(states.shape[:-1])
    g = np.zeros(3) if goal is None else np.asarray(goal, dtype=float)
    pos = np.hypot(states[..., 0] - g[..., 0], states[..., 1] - g[..., 1])
    angles = [i for i, name in enumerate(names) if name.startswith("theta")]
    head = np.abs(wrap_angle(states[..., angles] - g[..., 2:3])).max(axis=-1)
    return pos, head


def posture_metrics(res: SimulationResult, state_names: Sequence[str], tolerance: float = TOLERANCE,
                    chatter_window: float = CHATTER_WINDOW, goal: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The posture-benchmark metrics of a run, one array of the batch shape per name in :data:`METRIC_NAMES`.

    ``settle_time`` is the first recorded time after which the position and heading errors (see :func:`errors`,
    against the run's ``references`` where there are any, else ``goal`` or the origin) both stay below
    ``tolerance`` (NaN if they are not below it at the end); path length ∫ abs(v) dt, effort ∫ ||u||² dt and the
    peaks use the held inputs; cusps are sign changes of the first input (see :func:`sign_change_counts`).

    Parameters
    ----------
    res : SimulationResult
        The run.
    state_names : sequence of str
        The plant's state names.
    tolerance : float, default TOLERANCE
        Convergence tolerance on the position (m) and heading (rad) errors.
    chatter_window : float, default CHATTER_WINDOW
        See :func:`sign_change_counts`, s.
    goal : numpy.ndarray, optional
        Goal configuration when the run has no ``references``.

    Returns
    -------
    dict of str to numpy.ndarray
        One entry per name of :data:`METRIC_NAMES`.
    """
    pos, head = errors(res.states, state_names, goal if res.references is None else res.references)
    ok = (pos < tolerance) & (head < tolerance)
    m = ok.shape[0]
    rows = np.arange(m).reshape((-1,) + (1,) * (ok.ndim - 1))
    last_bad = np.max(np.where(~ok, rows, -1), axis=0)
    settle_idx = np.minimum(last_bad + 1, m - 1)
    settle = np.where(last_bad == m - 1, np.nan, np.asarray(res.time)[settle_idx])
    u = res.inputs[:-1]
    dt = float(res.time[1] - res.time[0]) if m > 1 else res.dt
    v, w = u[..., 0], u[..., 1]
    cusps, chatter = sign_change_counts(res.time[:-1], v, chatter_window)
    return {
        "settle_time": settle,
        "final_position_error": pos[-1],
        "final_heading_error": head[-1],
        "path_length": np.sum(np.abs(v), axis=0) * dt,
        "cusps": cusps,
        "chatter": chatter,
        "effort": np.sum(np.sum(u**2, axis=-1), axis=0) * dt,
        "peak_v": np.abs(v).max(axis=0),
        "peak_omega": np.abs(w).max(axis=0),
    }
