"""Angles, SE(2) frame changes and the arc coordinates a, alpha, theta_d of (3.8)-(3.12), (4.2)-(4.9).

Every function is vectorised over leading batch axes: a configuration is an array of shape ``(..., 3)``
holding ``(x, y, theta)``.

Conventions (thesis section 3.2):

* ``sgn(x, y)`` of (3.9) is +1 for x > 0 or (x = 0, y < 0) and -1 otherwise, so the origin has sgn -1;
* theta_d of (3.8) lies in [-pi, pi) and is 0 at the origin; on the y-axis (x = 0, y != 0) it is -pi;
* alpha of (3.12) lies in [-pi, pi).

The half angle ``h = theta_d / 2`` is computed as ``atan2(y * sgn, |x|)`` (both forms of (3.8) at once, via
(3.43)), and every quantity that the thesis writes with a quotient is evaluated in a bounded form
(Lemma 3.2), so nothing divides by zero on the y-axis, at beta = y/x -> 0 or at the goal.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from nonholo_ctrl._validation import as_finite_array

TWO_PI = 2.0 * np.pi

#: Upper bound of b1 over all states: max over alpha of cos(alpha) + (pi/2)|sin(alpha)| (Lemma 3.2, 1).
B1_MAX = float(np.sqrt(1.0 + np.pi**2 / 4.0))
#: Bound of |b2 * a| (Lemma 3.2, 4).
B2A_MAX = float(np.pi)


def wrap_angle(angle: npt.ArrayLike) -> np.ndarray:
    """Map angles to [-pi, pi): the alpha = e - 2 pi n(e) of (3.12).

    Parameters
    ----------
    angle : array_like
        Angles in rad, any shape.

    Returns
    -------
    numpy.ndarray
        The angles wrapped into the half-open interval [-pi, pi) (rad), same shape.
    """
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, TWO_PI) - np.pi
    # np.mod can round a tiny negative argument up to exactly 2*pi: keep the half-open interval.
    return np.where(wrapped >= np.pi, wrapped - TWO_PI, wrapped)


def sgn(x: npt.ArrayLike, y: npt.ArrayLike) -> np.ndarray:
    """The sign function sgn(x, y) of (3.9): +1 for x > 0 or (x = 0, y < 0), -1 otherwise.

    Parameters
    ----------
    x, y : array_like
        Position coordinates in m (broadcast together).

    Returns
    -------
    numpy.ndarray
        +1.0 or -1.0 per element; -1 at the origin.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return np.where((x > 0.0) | ((x == 0.0) & (y < 0.0)), 1.0, -1.0)


def rotation(theta_r: npt.ArrayLike) -> np.ndarray:
    """The frame-change matrix T(theta_r) of (4.3).

    Parameters
    ----------
    theta_r : array_like
        Goal headings in rad, shape ``(...)``.

    Returns
    -------
    numpy.ndarray
        The matrices, shape ``(..., 3, 3)``.
    """
    c, s = np.cos(theta_r), np.sin(theta_r)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack(
        [np.stack([c, s, z], -1), np.stack([-s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def to_goal_frame(q: npt.ArrayLike, goal: npt.ArrayLike) -> np.ndarray:
    """The error configuration q_e = T(theta_r)(q - q_r) of (4.2); theta_e is not wrapped.

    Parameters
    ----------
    q : array_like
        Configurations (x, y, theta) in (m, m, rad), shape ``(..., 3)``.
    goal : array_like
        Goal configurations q_r, shape ``(..., 3)``, broadcast against ``q``.

    Returns
    -------
    numpy.ndarray
        q_e, shape ``(..., 3)``.
    """
    q = np.asarray(q, dtype=float)
    goal = np.asarray(goal, dtype=float)
    dx = q[..., 0] - goal[..., 0]
    dy = q[..., 1] - goal[..., 1]
    c, s = np.cos(goal[..., 2]), np.sin(goal[..., 2])
    return np.stack([c * dx + s * dy, -s * dx + c * dy, q[..., 2] - goal[..., 2]], axis=-1)


def from_goal_frame(q_e: npt.ArrayLike, goal: npt.ArrayLike) -> np.ndarray:
    """Inverse of :func:`to_goal_frame`: q = q_r + T(theta_r)^T q_e.

    Parameters
    ----------
    q_e : array_like
        Error configurations in the goal frame, shape ``(..., 3)``.
    goal : array_like
        Goal configurations q_r, shape ``(..., 3)``.

    Returns
    -------
    numpy.ndarray
        q in the world frame, shape ``(..., 3)``.
    """
    q_e = np.asarray(q_e, dtype=float)
    goal = np.asarray(goal, dtype=float)
    c, s = np.cos(goal[..., 2]), np.sin(goal[..., 2])
    x = goal[..., 0] + c * q_e[..., 0] - s * q_e[..., 1]
    y = goal[..., 1] + s * q_e[..., 0] + c * q_e[..., 1]
    return np.stack([x, y, q_e[..., 2] + goal[..., 2]], axis=-1)


def half_theta_d(x: npt.ArrayLike, y: npt.ArrayLike) -> np.ndarray:
    """h = theta_d / 2 of (3.8) through (3.43): atan2(y sgn(x, y), abs(x)), in [-pi/2, pi/2]; 0 at the origin.

    Parameters
    ----------
    x, y : array_like
        Position in m (broadcast together).

    Returns
    -------
    numpy.ndarray
        h in rad.
    """
    return arc_terms(x, y).h


def theta_d(x: npt.ArrayLike, y: npt.ArrayLike) -> np.ndarray:
    """Desired orientation theta_d(x, y) of (3.8), the tangent of the circle of (3.7), in [-pi, pi).

    Parameters
    ----------
    x, y : array_like
        Position in m (broadcast together).

    Returns
    -------
    numpy.ndarray
        theta_d in rad.
    """
    return wrap_angle(2.0 * half_theta_d(x, y))


def sinc(z: npt.ArrayLike) -> np.ndarray:
    """sinc(z) = sin(z)/z with sinc(0) = 1 (the unnormalised sinc of (3.11)).

    Parameters
    ----------
    z : array_like
        Arguments in rad.

    Returns
    -------
    numpy.ndarray
        sinc(z), same shape.
    """
    return np.sinc(np.asarray(z, dtype=float) / np.pi)


class ArcTerms(NamedTuple):
    """Intermediate terms of (3.8)-(3.11) for a position (x, y), computed once."""

    h: np.ndarray  # theta_d / 2
    a: np.ndarray  # arc length (3.11)
    r: np.ndarray  # ||(x, y)||
    sinc_h: np.ndarray  # sinc(theta_d / 2), in [2/pi, 1]


def arc_terms(x: npt.ArrayLike, y: npt.ArrayLike) -> ArcTerms:
    """h = theta_d/2, a, ||(x, y)|| and sinc(h) of (3.8)-(3.11), sharing sgn(x, y) and atan2.

    Parameters
    ----------
    x, y : array_like
        Position in m (broadcast together).

    Returns
    -------
    ArcTerms
        ``(h, a, r, sinc_h)``: h in rad, the arc length a and the distance r in m, sinc(h) in [2/pi, 1].
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    s = sgn(x, y)
    r = np.hypot(x, y)
    h = np.where(r == 0.0, 0.0, np.arctan2(y * s, np.abs(x)))
    sinc_h = sinc(h)
    return ArcTerms(h, s * r / sinc_h, r, sinc_h)


def arc_length(x: npt.ArrayLike, y: npt.ArrayLike) -> np.ndarray:
    """Arc length a(x, y) of (3.11): ||(x, y)|| / sinc(theta_d / 2) * sgn(x, y).

    Parameters
    ----------
    x, y : array_like
        Position in m (broadcast together).

    Returns
    -------
    numpy.ndarray
        a in m (signed: negative where sgn(x, y) = -1).
    """
    return arc_terms(x, y).a


class ArcCoordinates(NamedTuple):
    """The coordinates z = (a, alpha) of (3.14) together with theta_d."""

    a: np.ndarray
    alpha: np.ndarray
    theta_d: np.ndarray


class GoalFrameTerms(NamedTuple):
    """q_e of (4.2) and every term of (3.8)-(3.12) in the goal frame, computed once."""

    q_e: np.ndarray
    h: np.ndarray  # theta_d / 2
    a: np.ndarray
    r: np.ndarray  # ||(x_e, y_e)||
    sinc_h: np.ndarray
    theta_d: np.ndarray
    alpha: np.ndarray


def goal_frame_terms(q: npt.ArrayLike, goal: npt.ArrayLike) -> GoalFrameTerms:
    """q_e = T(theta_r)(q - q_r) (4.2) with h, a, r, sinc h, theta_d and alpha of (4.6)-(4.8); no input checks.

    Parameters
    ----------
    q : array_like
        Configurations (x, y, theta), shape ``(..., 3)``.
    goal : array_like
        Goal configurations, shape ``(..., 3)``.

    Returns
    -------
    GoalFrameTerms
        ``(q_e, h, a, r, sinc_h, theta_d, alpha)``, each of shape ``(...)`` (q_e ``(..., 3)``).
    """
    q_e = to_goal_frame(q, goal)
    h, a, r, sinc_h = arc_terms(q_e[..., 0], q_e[..., 1])
    th_d = wrap_angle(2.0 * h)
    return GoalFrameTerms(q_e, h, a, r, sinc_h, th_d, wrap_angle(q_e[..., 2] - th_d))


def goal_distance(q: npt.ArrayLike, goal: npt.ArrayLike) -> np.ndarray:
    """||(x_e, y_e)||, the r of :func:`goal_frame_terms` (the same operations), without the other terms.

    Parameters
    ----------
    q : array_like
        Configurations (x, y, theta), shape ``(..., 3)``.
    goal : array_like
        Goal configurations, shape ``(..., 3)``.

    Returns
    -------
    numpy.ndarray
        The distance in m, shape ``(...)``.
    """
    q_e = to_goal_frame(q, goal)
    return np.hypot(q_e[..., 0], q_e[..., 1])


def arc_coordinates(q: npt.ArrayLike, goal: npt.ArrayLike = (0.0, 0.0, 0.0)) -> ArcCoordinates:
    """(a, alpha, theta_d) of (3.8)-(3.12) for q of shape (..., 3), in the frame of ``goal`` (4.2)-(4.9).

    Parameters
    ----------
    q : array_like
        Configurations (x, y, theta) in (m, m, rad), shape ``(..., 3)``; finite.
    goal : array_like, default (0, 0, 0)
        Goal configuration(s), shape ``(..., 3)``.

    Returns
    -------
    ArcCoordinates
        ``(a, alpha, theta_d)``: the arc length in m, alpha and theta_d in rad, each of shape ``(...)``.

    Raises
    ------
    ValueError
        If ``q`` or ``goal`` is not finite or its last axis is not 3.
    """
    q = as_finite_array(q, "q", last_dim=3)
    goal = as_finite_array(goal, "goal", last_dim=3)
    terms = goal_frame_terms(q, goal)
    return ArcCoordinates(terms.a, terms.alpha, terms.theta_d)


def big_b(h: npt.ArrayLike) -> np.ndarray:
    """B of (3.21) as a function of h = theta_d / 2: (sin h cos h - h) / sin^2 h, with B(0) = 0.

    The quotient cancels near h = 0, where the series -2h/3 - 4h^3/45 - 4h^5/315 - ... (to h^9) is used instead
    (abs(B) <= pi/2, Lemma 3.2).

    Parameters
    ----------
    h : array_like
        Half angles theta_d / 2 in rad.

    Returns
    -------
    numpy.ndarray
        B(h), same shape.
    """
    h = np.asarray(h, dtype=float)
    small = np.abs(h) < 0.1
    hs = np.where(small, 1.0, h)  # keep the exact branch away from 0/0
    exact = (np.sin(hs) * np.cos(hs) - hs) / np.sin(hs) ** 2
    h2 = h * h
    series = -h * (2 / 3 + h2 * (4 / 45 + h2 * (4 / 315 + h2 * (8 / 4725 + h2 * (4 / 18711)))))
    return np.where(small, series, exact)


def b1(alpha: npt.ArrayLike, h: npt.ArrayLike) -> np.ndarray:
    """b1 = cos(alpha) + B sin(alpha) of (3.18)/(3.20), bounded by Lemma 3.2 (1).

    Parameters
    ----------
    alpha : array_like
        alpha of (3.12) in rad.
    h : array_like
        theta_d / 2 in rad.

    Returns
    -------
    numpy.ndarray
        b1, at most ``B1_MAX`` in absolute value.
    """
    alpha = np.asarray(alpha, dtype=float)
    return np.cos(alpha) + big_b(h) * np.sin(alpha)


def b2a(theta_e: npt.ArrayLike, h: npt.ArrayLike, sinc_h: np.ndarray | float | None = None) -> np.ndarray:
    """The product b2 * a of (3.19) and (3.11) in the bounded form 2 sin(h - theta) / sinc(h) (Lemma 3.2, 4).

    Parameters
    ----------
    theta_e : array_like
        Heading in the goal frame, rad.
    h : array_like
        theta_d / 2 in rad.
    sinc_h : array_like, optional
        sinc(h) when already computed (default: computed here).

    Returns
    -------
    numpy.ndarray
        b2 a, bounded by ``B2A_MAX`` = pi.
    """
    sinc_h = sinc(h) if sinc_h is None else sinc_h
    return 2.0 * np.sin(h - np.asarray(theta_e, dtype=float)) / sinc_h


def b2(q_e: npt.ArrayLike) -> np.ndarray:
    """b2 of (3.19) as 2 sgn(x, y) sin(h - theta) / ||(x, y)||; unbounded at the origin, where 0 is returned.

    Parameters
    ----------
    q_e : array_like
        Error configurations (x, y, theta), shape ``(..., 3)``.

    Returns
    -------
    numpy.ndarray
        b2 in 1/m, shape ``(...)``.
    """
    q_e = np.asarray(q_e, dtype=float)
    x, y, th = q_e[..., 0], q_e[..., 1], q_e[..., 2]
    r = np.hypot(x, y)
    at_origin = r == 0.0
    h = half_theta_d(x, y)
    return np.where(at_origin, 0.0, 2.0 * sgn(x, y) * np.sin(h - th) / np.where(at_origin, 1.0, r))
