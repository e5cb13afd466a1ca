"""Point sequences for :class:`~nonholo_ctrl.laws.path_follower.PathFollower` from planned lines and arcs.

:func:`reeds_shepp` plans the Reeds-Shepp shortest path (Reeds & Shepp 1990) with ``rsplan`` and converts it;
:func:`from_waypoints` converts user-given lines and arcs. Both produce a :class:`Path` whose segments satisfy
the assumptions of section 4.3: a zero-speed point at the start and at every cusp (direction reversal), arcs cut
so that no segment turns by more than ``max_turn``, every run between stops cut at least once so that no
segment has zero speed at both ends, and a last segment short enough that (4.20) holds for gamma > 1.

Limits (checked up front, ValueError naming the argument): coordinates, arc lengths, speeds, tolerances and the
approach length at most :data:`MAX_LENGTH` = 1e6 (m, m/s), a turning radius in [:data:`MIN_TURNING_RADIUS`,
:data:`MAX_LENGTH`] = [1e-6, 1e6] m, and at most :data:`MAX_POINTS` = 100,000 points per path (a small
``max_turn`` on long arcs is refused before any point is built).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from nonholo_ctrl import geometry as geo
from nonholo_ctrl._validation import as_finite_array, finite, positive
from nonholo_ctrl.laws.path_validation import arc_pose, validate_sequence

#: Largest coordinate, arc length (m), speed (m/s), tolerance and approach length accepted.
MAX_LENGTH = 1e6
#: Smallest turning radius (m) accepted by :func:`reeds_shepp`.
MIN_TURNING_RADIUS = 1e-6
#: Largest number of points a path may have (bounds the work of building and following it).
MAX_POINTS = 100_000


def _check_max_turn(max_turn) -> float:
    max_turn = finite(max_turn, "max_turn")
    if not 0.0 < max_turn < np.pi:
        raise ValueError(f"max_turn must lie in (0, pi), got {max_turn!r}")
    return max_turn


def _check_pose(pose, name: str) -> np.ndarray:
    pose = as_finite_array(pose, name, last_dim=3)
    if pose.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {pose.shape}")
    if np.max(np.abs(pose[:2])) > MAX_LENGTH:
        raise ValueError(f"{name} must have |x|, |y| <= MAX_LENGTH = {MAX_LENGTH:g} m, got {pose.tolist()}")
    return pose


@dataclass(frozen=True)
class Path:
    """A point sequence for the path follower of section 4.3.

    Parameters
    ----------
    points : numpy.ndarray, shape (n, 3)
        The configurations p_1..p_n, (x, y, theta) in (m, m, rad).
    speeds : numpy.ndarray, shape (n - 1,)
        The speeds v_1..v_{n-1}, m/s.
    tolerances : numpy.ndarray, shape (n - 1,)
        The switching tolerances eps_1..eps_{n-1}, m.
    dwell : numpy.ndarray, shape (n - 1,), optional
        Stand-still times at zero-speed points, s.
    """

    points: np.ndarray
    speeds: np.ndarray
    tolerances: np.ndarray
    dwell: np.ndarray | None = None

    @property
    def cusps(self) -> np.ndarray:
        """0-based indices of the interior points where the direction of motion reverses."""
        v = self.speeds
        idx = []
        for i in range(1, len(v)):
            if v[i] == 0.0:
                before = next((s for s in v[i - 1::-1] if s != 0.0), 0.0)
                after = next((s for s in v[i + 1:] if s != 0.0), 0.0)
                if before * after < 0.0:
                    idx.append(i)
        return np.array(idx, dtype=int)

    @property
    def length(self) -> float:
        """Total arc length sum |d_i| of (4.7)."""
        from nonholo_ctrl.laws.path_validation import arc_lengths

        return float(np.sum(np.abs(arc_lengths(self.points))))


def _end_pose(start: np.ndarray, s: float, kappa: float) -> np.ndarray:
    """Pose after driving the signed arc length s with curvature kappa from ``start``."""
    return geo.from_goal_frame(arc_pose(s, kappa), start)


def from_waypoints(start: npt.ArrayLike, moves: Sequence[tuple[float, float]], speed: float, tolerance: float = 0.01,
                   max_turn: float = np.pi / 2,
                   approach_length: float | None = None) -> Path:
    """Path from ``start`` through consecutive lines and arcs ``moves`` = [(s, kappa), ...].

    The speed is ``speed`` in the direction of each move, zero at the start and at each reversal.

    Parameters
    ----------
    start : array_like of 3 float
        Start configuration (x, y, theta) in (m, m, rad).
    moves : sequence of (float, float)
        (s, kappa) pairs: s the signed arc length in m (negative: driven backwards), kappa the curvature in 1/m
        (0: straight line, > 0: turning left seen in the direction of the heading).
    speed : float
        Cruise speed, m/s; > 0.
    tolerance : float, default 0.01
        Every switching tolerance eps_i, m.
    max_turn : float, default pi/2
        Arcs turning by more than this (rad) are cut.
    approach_length : float, optional
        Cap on the length of the last segment, m (default ``speed``); the speed at its start is at most that
        length, so gamma > 1 satisfies (4.20).

    Returns
    -------
    Path
        The checked path.

    Raises
    ------
    ValueError
        On a malformed move or an argument beyond the limits of this module (naming it).
    """
    start = _check_pose(start, "start")
    speed = positive(speed, "speed", upper=MAX_LENGTH)
    tolerance = positive(tolerance, "tolerance", upper=MAX_LENGTH)
    max_turn = _check_max_turn(max_turn)
    approach = speed if approach_length is None else positive(approach_length, "approach_length", upper=MAX_LENGTH)
    checked: list[tuple[float, float, int]] = []
    total = 0.0
    for j, move in enumerate(moves):
        try:
            s, kappa = (float(m) for m in move)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"moves[{j}] must be a pair (s, kappa), got {move!r}") from exc
        if not (np.isfinite(s) and np.isfinite(kappa)):
            raise ValueError(f"moves[{j}] must be finite, got {move!r}")
        if abs(s) > MAX_LENGTH:
            raise ValueError(f"moves[{j}] has arc length |s| > MAX_LENGTH = {MAX_LENGTH:g} m, got {move!r}")
        if abs(s) < 1e-12:
            continue
        count = max(1.0, np.ceil(abs(kappa * s) / max_turn - 1e-12))  # a float: inf for absurd curvatures
        total += count
        if total > MAX_POINTS:
            raise ValueError(f"max_turn = {max_turn!r} cuts moves[:{j + 1}] into more than MAX_POINTS = "
                             f"{MAX_POINTS} segments; increase max_turn or use fewer, less curved moves")
        checked.append((s, kappa, int(count)))
    pieces: list[tuple[float, float]] = []
    for s, kappa, m in checked:
        pieces += [(s / m, kappa)] * m
    if not pieces:
        raise ValueError(f"moves must contain at least one move of non-zero length, got {moves!r}")
    # runs of equal direction; a run of one piece is cut in two so no segment has zero speed at both ends
    runs: list[list[tuple[float, float]]] = []
    for p in pieces:
        if runs and np.sign(runs[-1][-1][0]) == np.sign(p[0]):
            runs[-1].append(p)
        else:
            runs.append([p])
    for r in runs[:-1]:
        if len(r) == 1:
            s, kappa = r.pop()
            r += [(s / 2, kappa), (s / 2, kappa)]
    last = runs[-1]
    if len(last) == 1:
        s, kappa = last.pop()
        last += [(s / 2, kappa), (s / 2, kappa)]
    s, kappa = last[-1]
    if abs(s) > approach:
        last[-1:] = [(s - np.sign(s) * approach, kappa), (np.sign(s) * approach, kappa)]
    points, speeds = [start], []
    for r in runs:
        for p_idx, (s, kappa) in enumerate(r):
            speeds.append(0.0 if p_idx == 0 else float(np.sign(s) * speed))
            points.append(_end_pose(points[-1], s, kappa))
    s_fin = last[-1][0]
    speeds[-1] = float(np.sign(s_fin) * min(speed, abs(s_fin)))
    points = np.array(points)  # type: ignore[assignment]  # the list built above, as an array
    speeds = np.array(speeds)  # type: ignore[assignment]
    tolerances = np.full(len(speeds), tolerance)
    validate_sequence(points, speeds, tolerances)
    return Path(points, speeds, tolerances)  # type: ignore[arg-type]


def rs_moves(start: npt.ArrayLike, goal: npt.ArrayLike, turning_radius: float) -> list[tuple[float, float]]:
    """The Reeds-Shepp shortest path from start to goal as moves (s, kappa), planned with ``rsplan``.

    ``rsplan.path`` is called with ``length_tolerance=0`` so it returns the shortest path (its default prefers
    a path with fewer segments up to 2 m longer); segments shorter than 1e-7 turning radii are dropped.

    Parameters
    ----------
    start, goal : array_like of 3 float
        Configurations (x, y, theta) in (m, m, rad).
    turning_radius : float
        Smallest turning radius, m; >= MIN_TURNING_RADIUS.

    Returns
    -------
    list of (float, float)
        The moves (s in m, kappa in 1/m).
    """
    import rsplan

    radius = positive(turning_radius, "turning_radius", upper=MAX_LENGTH)
    if radius < MIN_TURNING_RADIUS:
        raise ValueError(f"turning_radius must be at least MIN_TURNING_RADIUS = {MIN_TURNING_RADIUS:g} m, "
                         f"got {turning_radius!r}")
    start = _check_pose(start, "start")
    goal = _check_pose(goal, "goal")
    plan = rsplan.path(tuple(map(float, start)), tuple(map(float, goal)), radius, 0.0, radius / 10,  # type: ignore[arg-type]
                       length_tolerance=0.0)
    curvature = {"left": 1.0 / radius, "right": -1.0 / radius, "straight": 0.0}
    return [(float(seg.direction * abs(seg.length)), curvature[seg.type]) for seg in plan.segments
            if abs(seg.length) > 1e-7 * radius]


def reeds_shepp(start: npt.ArrayLike, goal: npt.ArrayLike, turning_radius: float, speed: float, tolerance: float = 0.01,
                max_turn: float = np.pi / 2) -> Path:
    """:class:`Path` along the Reeds-Shepp shortest path from start to goal (rsplan), see :func:`from_waypoints`.

    Cusps become zero-speed points, arcs longer than ``max_turn`` are cut, the first speed is 0; the last point is
    exactly ``goal``.

    Parameters
    ----------
    start, goal : array_like of 3 float
        Configurations (x, y, theta) in (m, m, rad).
    turning_radius : float
        Smallest turning radius, m.
    speed : float
        Cruise speed, m/s; > 0.
    tolerance : float, default 0.01
        Every switching tolerance eps_i, m.
    max_turn : float, default pi/2
        Arcs turning by more than this (rad) are cut.

    Returns
    -------
    Path
        The path to follow.

    Raises
    ------
    ValueError
        When start and goal coincide, and for arguments beyond the limits of this module.
    """
    _check_max_turn(max_turn)
    moves = rs_moves(start, goal, turning_radius)
    if not moves:
        raise ValueError(f"start {start!r} and goal {goal!r} coincide: there is no path to follow")
    path = from_waypoints(start, moves, speed, tolerance, max_turn)
    end_err = np.abs(geo.to_goal_frame(path.points[-1], np.asarray(goal, dtype=float)))
    end_err[2] = abs(geo.wrap_angle(end_err[2]))
    if np.max(end_err) > 1e-6 * max(1.0, turning_radius):
        raise ValueError(f"rsplan's path ends {end_err.tolist()} away from the goal; refusing to follow it")
    # put the goal exactly at the end so the follower converges to it, not to the planner's round-off
    points = path.points.copy()
    points[-1] = np.asarray(goal, dtype=float)
    return Path(points, path.speeds, path.tolerances)
