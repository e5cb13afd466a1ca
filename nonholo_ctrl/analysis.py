"""Analysis of closed-loop runs: validity-domain reports of the trailer law, nominal paths and distances to them."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nonholo_ctrl import geometry as geo
from nonholo_ctrl._validation import as_finite_array
from nonholo_ctrl.laws.path_validation import _curvatures, arc_lengths, arc_pose, segment_theta_d


class DomainReport(NamedTuple):
    """Validity-domain check of a run: ``margin`` and ``outside`` have shape (M, *batch)."""

    margin: np.ndarray
    outside: np.ndarray
    left_domain: bool
    min_margin: float
    first_exit_time: float | None


def domain_report(result, stabilizer) -> DomainReport:
    """Flag every recorded sample of ``result`` (a SimulationResult) outside the validity domain of ``stabilizer``
    (a law with ``domain_margin(q)``, e.g. :class:`~nonholo_ctrl.laws.trailer.TrailerStabilizer`)."""
    margin = stabilizer.domain_margin(result.states)
    outside = margin <= 0.0
    idx = np.flatnonzero(outside.reshape(len(margin), -1).any(axis=1))
    first = float(result.time[idx[0]]) if idx.size else None
    return DomainReport(margin, outside, bool(idx.size), float(np.min(margin)), first)


def flag_domain(result, stabilizer):
    """Attach :func:`domain_report` to a :class:`~nonholo_ctrl.simulate.SimulationResult` as
    ``result.info["domain"]`` and return the result."""
    result.info["domain"] = domain_report(result, stabilizer)
    return result


def nominal_path(points, step: float = 0.005) -> np.ndarray:
    """Samples (M, 3) of the nominal path: the arcs of (4.5) joining p_1..p_n, at most ``step`` apart."""
    points = as_finite_array(points, "points", last_dim=3)
    d = arc_lengths(points)
    kappa = _curvatures(d, segment_theta_d(points))
    out = [points[:1]]
    for i in range(len(d)):
        m = max(1, int(np.ceil(abs(d[i]) / step)))
        sigma = d[i] * (1.0 - np.arange(1, m + 1) / m)
        out.append(geo.from_goal_frame(arc_pose(sigma, kappa[i]), points[i + 1]))
    return np.concatenate(out, axis=0)


def distance_to_polyline(xy, path_xy) -> np.ndarray:
    """Euclidean distance from each point of xy (..., 2) to the polyline path_xy (M, 2)."""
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

