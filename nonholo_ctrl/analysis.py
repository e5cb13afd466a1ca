"""Analysis of closed-loop runs: validity-domain reports of the trailer law, nominal paths and distances to them."""

from __future__ import annotations

import warnings
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import geometry as geo
from nonholo_ctrl._validation import as_finite_array
from nonholo_ctrl.laws.path_validation import _curvatures, arc_lengths, arc_pose, segment_theta_d
from nonholo_ctrl.result import SimulationResult


class DomainWarning(UserWarning):
    """A run reached the margin guard of its law's validity domain (the law stopped the vehicle there) or left it."""


class DomainReport(NamedTuple):
    """Validity-domain check of a run: ``margin``, ``outside`` and ``guarded`` have shape ``(M, *batch)``.

    ``guarded``: samples at or below the law's ``margin_guard`` (where it stops the vehicle); ``outside``: samples
    with margin <= 0, where the chained form does not hold; ``stopped_runs`` / ``left_runs``: batch members with
    any such sample; the times are the first such sample over the batch (None if none).
    """

    margin: np.ndarray
    outside: np.ndarray
    left_domain: bool
    min_margin: float
    first_exit_time: float | None
    guard: float
    guarded: np.ndarray
    stopped_runs: int
    left_runs: int
    first_stop_time: float | None


def _first_time(time: np.ndarray, mask: np.ndarray) -> float | None:
    idx = np.flatnonzero(mask.reshape(len(mask), -1).any(axis=1))
    return float(time[idx[0]]) if idx.size else None


def domain_report(result: SimulationResult, stabilizer: Any) -> DomainReport:
    """Flag every recorded sample of a run at the margin guard or outside the validity domain of its law.

    Parameters
    ----------
    result : SimulationResult
        The run.
    stabilizer : Controller
        A law with ``domain_margin(q)`` and ``margin_guard``, e.g. the trailer law
        (:class:`~nonholo_ctrl.protocol.HasDomain`).

    Returns
    -------
    DomainReport
        Margins, flags, counts and first times.
    """
    margin = stabilizer.domain_margin(result.states)
    guard = float(stabilizer.margin_guard)
    outside, guarded = margin <= 0.0, margin <= guard
    per_run = lambda mask: int(np.count_nonzero(mask.reshape(len(mask), -1).any(axis=0)))  # noqa: E731
    return DomainReport(margin, outside, bool(outside.any()), float(np.min(margin)), _first_time(result.time, outside),
                        guard, guarded, per_run(guarded), per_run(outside), _first_time(result.time, guarded))


def warn_domain(report: DomainReport) -> None:
    """Emit a :class:`DomainWarning` when a run reached the margin guard or left the domain.

    Parameters
    ----------
    report : DomainReport
        The report of :func:`domain_report`.
    """
    if report.stopped_runs or report.left_runs:
        warnings.warn(DomainWarning(
            f"{report.stopped_runs} run(s) reached the validity-domain guard (margin <= {report.guard:g}; the law "
            f"stopped the vehicle there) first at t = {report.first_stop_time}, {report.left_runs} left the domain; "
            f"smallest margin {report.min_margin:.3g} (result.info['domain'])"), stacklevel=3)


def nominal_path(points: npt.ArrayLike, step: float = 0.005) -> np.ndarray:
    """Samples of the nominal path: the arcs of (4.5) joining p_1..p_n, at most ``step`` apart.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The configurations p_1..p_n.
    step : float, default 0.005
        Largest arc length between samples, m.

    Returns
    -------
    numpy.ndarray
        The poses, shape ``(M, 3)``.
    """
    points = as_finite_array(points, "points", last_dim=3)
    d = arc_lengths(points)
    kappa = _curvatures(d, segment_theta_d(points))
    out = [points[:1]]
    for i in range(len(d)):
        m = max(1, int(np.ceil(abs(d[i]) / step)))
        sigma = d[i] * (1.0 - np.arange(1, m + 1) / m)
        out.append(geo.from_goal_frame(arc_pose(sigma, kappa[i]), points[i + 1]))
    return np.concatenate(out, axis=0)


def distance_to_polyline(xy: npt.ArrayLike, path_xy: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point of ``xy`` to the polyline ``path_xy``.

    Parameters
    ----------
    xy : array_like, shape (..., 2)
        Points, m.
    path_xy : numpy.ndarray, shape (M, 2)
        The polyline's vertices, m.

    Returns
    -------
    numpy.ndarray
        Distances in m, shape ``(...)``.
    """
    xy = np.asarray(xy, dtype=float)
    flat = xy.reshape(-1, 2)
    a, b = path_xy[:-1], path_xy[1:]
    ab = b - a
    len2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    best = np.full(flat.shape[0], np.inf)
    for start in range(0, flat.shape[0], 512):
        p = flat[start:start + 512, None, :]
        s = np.clip(np.einsum("kij,ij->ki", p - a, ab) / len2, 0.0, 1.0)
        dist = np.linalg.norm(p - (a + s[..., None] * ab), axis=-1)
        best[start:start + 512] = dist.min(axis=1)
    return best.reshape(xy.shape[:-1])

