"""Point sequences for the path follower of section 4.3: arc lengths d_i (4.7), the nominal path, validation, splitting.

Numbering follows the thesis: points p_1..p_n, speeds v_1..v_{n-1}, tolerances eps_1..eps_{n-1}, and segment i
joins p_i to p_{i+1} (i = 1..n-1). Arrays are 0-based, so segment i is row i-1; error messages give both.

The nominal path of segment i is the arc of the circle family P_{i+1} (4.5) through p_i: in the frame of p_{i+1}
it is {(sigma sinc(kappa sigma), sigma sin(kappa sigma / 2) sinc(kappa sigma / 2)), sigma between sigma_i and 0}
with heading kappa sigma, where sigma is the signed arc length a of (4.7) and kappa = theta_d / a its curvature.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import geometry as geo
from nonholo_ctrl._validation import as_finite_array, positive

#: |theta_d| at or above this counts as "reaching pi" (the point lies on the y-axis of the segment's end point).
THETA_D_LIMIT = np.pi * (1.0 - 1e-9)
#: Largest hold time T of (4.17) accepted, in seconds: the stop correction evaluates T^3, and beyond a few days
#: of holding a speed no path is meant (1e300 would overflow to inf and make v NaN).
MAX_HOLD_TIME = 1e6


class Sequence(NamedTuple):
    """A checked point sequence: points (n, 3), speeds (n-1,), tolerances (n-1,)."""

    points: np.ndarray
    speeds: np.ndarray
    tolerances: np.ndarray


def _seg(i: int) -> str:
    """Thesis name of the 0-based segment row i."""
    return f"segment {i + 1} (p_{i + 1} -> p_{i + 2}, index {i})"


def as_sequence(points: npt.ArrayLike, speeds: npt.ArrayLike, tolerances: npt.ArrayLike) -> Sequence:
    """Convert and shape-check (points, speeds, tolerances); values are not judged here.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The configurations p_1..p_n, (x, y, theta) in (m, m, rad); n >= 2.
    speeds : array_like, shape (n - 1,)
        The speeds v_1..v_{n-1}, m/s.
    tolerances : array_like, shape (n - 1,)
        The switching tolerances eps_1..eps_{n-1}, m.

    Returns
    -------
    Sequence
        The three as float arrays.

    Raises
    ------
    ValueError
        If a shape is wrong or a value is not finite.
    """
    points = as_finite_array(points, "points", last_dim=3)
    if points.ndim != 2 or points.shape[0] < 2:
        raise ValueError(f"points must have shape (n, 3) with n >= 2, got shape {points.shape}")
    n = points.shape[0]
    speeds = as_finite_array(speeds, "speeds").reshape(-1)
    tolerances = as_finite_array(tolerances, "tolerances").reshape(-1)
    for name, arr in (("speeds", speeds), ("tolerances", tolerances)):
        if arr.shape != (n - 1,):
            raise ValueError(f"{name} must have n - 1 = {n - 1} entries (one per point p_1..p_{n - 1}), "
                             f"got {arr.shape[0]}")
    return Sequence(points, speeds, tolerances)


def check_hold_time(hold_time: float) -> float:
    """The hold time T of (4.17) in seconds as a float; ValueError unless 0 < T <= :data:`MAX_HOLD_TIME`.

    Parameters
    ----------
    hold_time : float
        T of (4.17), s.

    Returns
    -------
    float
        ``hold_time`` as a float.
    """
    return positive(hold_time, "hold_time", upper=MAX_HOLD_TIME)


class PathLike(Protocol):
    """What the path follower reads of a path: :class:`nonholo_ctrl.paths.Path` has these (``dwell`` optional).

    Attributes
    ----------
    points : numpy.ndarray
        The configurations p_1..p_n, shape (n, 3): x, y (m), theta (rad).
    speeds : numpy.ndarray
        The speeds v_1..v_{n-1} (m/s), signed: negative for a reversal.
    tolerances : numpy.ndarray
        The tolerances eps_i (m) of the switch rule.
    """

    @property
    def points(self) -> np.ndarray: ...

    @property
    def speeds(self) -> np.ndarray: ...

    @property
    def tolerances(self) -> np.ndarray: ...


def path_parts(path: Any, name: str = "path") -> tuple:
    """(points, speeds, tolerances, dwell) of a :class:`nonholo_ctrl.paths.Path`-like object (dwell may be None).

    Parameters
    ----------
    path : nonholo_ctrl.paths.Path
        Any object with ``points``, ``speeds`` and ``tolerances`` (and optionally ``dwell``) attributes.
    name : str, default "path"
        The argument's name in the error message.

    Returns
    -------
    tuple
        ``(points, speeds, tolerances, dwell)``.

    Raises
    ------
    TypeError
        Naming ``name``, when ``path`` lacks one of the attributes (e.g. None).
    """
    missing = [a for a in ("points", "speeds", "tolerances") if not hasattr(path, a)]
    if missing:
        raise TypeError(f"{name} must be a nonholo_ctrl.paths.Path (with points, speeds, tolerances), "
                        f"got {path!r} without {', '.join(missing)}")
    return path.points, path.speeds, path.tolerances, getattr(path, "dwell", None)


def arc_lengths(points: npt.ArrayLike) -> np.ndarray:
    """d_i = a(x_i^{i+1}, y_i^{i+1}) of (4.7): arc length of p_i in the frame of p_{i+1}.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The configurations p_1..p_n.

    Returns
    -------
    numpy.ndarray
        d_1..d_{n-1} in m, shape ``(n - 1,)``.
    """
    points = as_finite_array(points, "points", last_dim=3)
    q_e = geo.to_goal_frame(points[:-1], points[1:])
    return geo.arc_length(q_e[..., 0], q_e[..., 1])


def segment_theta_d(points: npt.ArrayLike) -> np.ndarray:
    """theta_d of p_i in the frame of p_{i+1} (4.6): the turning angle of each nominal arc.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The configurations p_1..p_n.

    Returns
    -------
    numpy.ndarray
        The angles in rad, shape ``(n - 1,)``.
    """
    points = as_finite_array(points, "points", last_dim=3)
    q_e = geo.to_goal_frame(points[:-1], points[1:])
    return geo.theta_d(q_e[..., 0], q_e[..., 1])


def arc_pose(sigma: npt.ArrayLike, kappa: npt.ArrayLike) -> np.ndarray:
    """Pose (x, y, theta) at signed arc length sigma on the circle of curvature kappa ending at the origin along x.

    Parameters
    ----------
    sigma : array_like
        Signed arc length, m.
    kappa : array_like
        Curvature, 1/m (broadcast against ``sigma``).

    Returns
    -------
    numpy.ndarray
        The poses, shape ``(..., 3)``.
    """
    sigma = np.asarray(sigma, dtype=float)
    u = np.asarray(kappa, dtype=float) * sigma
    return np.stack([sigma * geo.sinc(u), sigma * np.sin(0.5 * u) * geo.sinc(0.5 * u), u], axis=-1)


def _curvatures(d: np.ndarray, th_d: np.ndarray) -> np.ndarray:
    return np.where(d == 0.0, 0.0, th_d / np.where(d == 0.0, 1.0, d))


def validate_sequence(points: npt.ArrayLike, speeds: npt.ArrayLike, tolerances: npt.ArrayLike,
                      gamma: float | None = None, dwell: npt.ArrayLike | None = None) -> Sequence:
    """Check the assumptions of section 4.3; raise ValueError naming the first offending segment or point.

    Rejected: non-positive tolerances; a zero-length segment (d_i = 0); a segment whose nominal arc reaches the
    y-axis of its end point (abs(theta_d) of p_i in p_{i+1}'s frame reaching pi); speeds of opposite sign at the two
    ends of a segment; a segment driven against its arc length (v d_i > 0: the intended path crosses the y-axis of
    p_{i+1}, see :func:`split_segments`); a segment with zero speed at both ends (the profile (4.15)-(4.16) never
    moves; stand still with ``dwell`` instead); gamma <= -v_{n-1}/d_{n-1} (4.20); a dwell where the speed is not 0.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The configurations p_1..p_n, (x, y, theta) in (m, m, rad); n >= 2.
    speeds : array_like, shape (n - 1,)
        The speeds v_1..v_{n-1}, m/s.
    tolerances : array_like, shape (n - 1,)
        The switching tolerances eps_1..eps_{n-1}, m.
    gamma : float, optional
        The follower's gamma, 1/s, checked against (4.20) when given.
    dwell : array_like of n - 1 float, optional
        Stand-still times at the points, s (only where the speed is 0).

    Returns
    -------
    Sequence
        The checked sequence.

    Raises
    ------
    ValueError
        Naming the first offending segment or point.
    """
    seq = as_sequence(points, speeds, tolerances)
    pts, v, eps = seq
    n = pts.shape[0]
    for i, e in enumerate(eps):
        if e <= 0.0:
            raise ValueError(f"tolerances[{i}] (eps_{i + 1} of p_{i + 1}) must be positive, got {float(e)!r}")
    d = arc_lengths(pts)
    th_d = segment_theta_d(pts)
    for i in range(n - 1):
        if d[i] == 0.0:
            raise ValueError(f"{_seg(i)} has zero length: p_{i + 1} coincides with p_{i + 2}")
        if abs(th_d[i]) >= THETA_D_LIMIT:
            raise ValueError(f"{_seg(i)} reaches the y-axis of p_{i + 2}: |theta_d| = {abs(th_d[i]):.6g} >= pi; "
                             "insert intermediate points (split_segments)")
        ends = (v[i], v[i + 1]) if i + 1 < n - 1 else (v[i],)
        if len(ends) == 2 and ends[0] * ends[1] < 0.0:
            raise ValueError(f"{_seg(i)} has speeds of opposite sign at its ends ({ends[0]:g}, {ends[1]:g}); "
                             "separate forward and backward motion by a zero-speed point")
        for s in ends:
            if s * d[i] > 0.0:
                raise ValueError(f"{_seg(i)} is driven with speed {s:g} but d_{i + 1} = {d[i]:.6g} has the same "
                                 f"sign: the intended path crosses the y-axis of p_{i + 2} (split_segments)")
        if len(ends) == 2 and ends[0] == 0.0 and ends[1] == 0.0:
            raise ValueError(f"{_seg(i)} has zero speed at both ends, so the speed profile (4.15) never moves "
                             "the cart; give a non-zero speed (use dwell to stand still at a point)")
    if dwell is not None:
        dw = as_finite_array(dwell, "dwell").reshape(-1)
        if dw.shape != (n - 1,):
            raise ValueError(f"dwell must have n - 1 = {n - 1} entries, got {dw.shape[0]}")
        for i, t in enumerate(dw):
            if t < 0.0:
                raise ValueError(f"dwell[{i}] (at p_{i + 1}) must be non-negative, got {float(t)!r}")
            if t > 0.0 and v[i] != 0.0:
                raise ValueError(f"dwell[{i}] = {t:g} at p_{i + 1} needs speeds[{i}] = 0, got {v[i]:g}")
    if gamma is not None:
        bound = -v[-1] / d[-1]
        if not gamma > bound:
            raise ValueError(f"gamma = {gamma!r} must exceed -v_{n - 1}/d_{n - 1} = {bound:.6g} for the last "
                             f"{_seg(n - 2)} (4.20)")
    return seq


def split_segments(points: npt.ArrayLike, speeds: npt.ArrayLike, tolerances: npt.ArrayLike,
                   max_turn: float = np.pi / 2) -> Sequence:
    """Insert intermediate points so that no nominal arc turns by more than ``max_turn`` (< pi).

    A segment whose arc reaches the y-axis of its end point, or whose speeds drive it against d_i (the intended
    arc is the long way round the circle of P_{i+1}, crossing that y-axis), is cut into equal pieces of that
    circle, traversed in the direction of its speeds. Inserted points get speeds interpolated linearly in arc
    length and the smaller tolerance of the segment's ends. The result still goes through
    :func:`validate_sequence` for what splitting cannot fix (speed signs, tolerances).

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The configurations p_1..p_n, (x, y, theta) in (m, m, rad); n >= 2.
    speeds : array_like, shape (n - 1,)
        The speeds v_1..v_{n-1}, m/s.
    tolerances : array_like, shape (n - 1,)
        The switching tolerances eps_1..eps_{n-1}, m.
    max_turn : float, default pi/2
        Largest turn of one nominal arc, rad, in (0, pi).

    Returns
    -------
    Sequence
        A new (points, speeds, tolerances).

    Raises
    ------
    ValueError
        If ``max_turn`` is outside (0, pi) or a straight segment is driven away from its end point.
    """
    if not 0.0 < max_turn < np.pi:
        raise ValueError(f"max_turn must lie in (0, pi), got {max_turn!r}")
    pts, v, eps = as_sequence(points, speeds, tolerances)
    n = pts.shape[0]
    d = arc_lengths(pts)
    th_d = segment_theta_d(pts)
    kappa = _curvatures(d, th_d)
    new_pts, new_v, new_eps = [pts[0]], [], []
    for i in range(n - 1):
        v_a = v[i]
        v_b = v[i + 1] if i + 1 < n - 1 else 0.0
        e_i = min(eps[i], eps[i + 1]) if i + 1 < n - 1 else eps[i]
        direction = np.sign(v_a if v_a != 0.0 else v_b)
        sigma = d[i]
        if direction != 0.0 and sigma * direction > 0.0:
            if kappa[i] == 0.0:
                raise ValueError(f"{_seg(i)} is a straight line driven away from p_{i + 2} (speed sign "
                                 f"{direction:+.0f}, d = {d[i]:.6g}); splitting cannot fix it")
            sigma = sigma - np.sign(sigma) * 2.0 * np.pi / abs(kappa[i])
        m = max(1, int(np.ceil(abs(kappa[i] * sigma) / max_turn - 1e-12)))
        new_v.append(v_a)
        new_eps.append(eps[i])
        if m > 1:
            frac = np.arange(1, m) / m
            local = arc_pose(sigma * (1.0 - frac), kappa[i])
            new_pts.extend(geo.from_goal_frame(local, pts[i + 1]))
            new_v.extend(v_a + (v_b - v_a) * frac if i + 1 < n - 1 else np.full(m - 1, v_a))
            new_eps.extend([e_i] * (m - 1))
        new_pts.append(pts[i + 1])
    return Sequence(np.array(new_pts), np.array(new_v), np.array(new_eps))
