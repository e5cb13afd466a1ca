"""Reeds-Shepp and line/arc paths followed with stops and reversals (section 4.3)."""

from __future__ import annotations

import numpy as np
import pytest

from nonholo_ctrl import geometry as geo
from nonholo_ctrl.laws.path_follower import PathFollower
from nonholo_ctrl.laws.path_validation import segment_theta_d, validate_sequence
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.paths import from_waypoints, reeds_shepp, rs_moves
from nonholo_ctrl.simulate import simulate

GOAL = np.array([0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def rs_run():
    path = reeds_shepp((0, 0, 0), GOAL, turning_radius=1.0, speed=0.5, tolerance=0.001)
    follower = PathFollower.from_path(path, terminal_tolerance=0.0)
    result = simulate(Unicycle(), follower, (0.0, 0.0, 0.0), 30.0, 0.005, method="euler")
    return path, follower, result


def test_rs_path_structure(rs_run):
    path, _, _ = rs_run
    moves = rs_moves((0, 0, 0), GOAL, 1.0)
    assert sum(abs(s) for s, _ in moves) == pytest.approx(2.636232143305636, abs=1e-9)  # = OMPL's RS distance
    assert path.length == pytest.approx(sum(abs(s) for s, _ in moves), abs=1e-9)
    assert path.speeds[0] == 0.0
    assert len(path.cusps) == 2
    assert np.all(path.speeds[path.cusps] == 0.0)
    assert np.all(np.abs(segment_theta_d(path.points)) <= np.pi / 2 + 1e-12)
    np.testing.assert_array_equal(path.points[-1], GOAL)
    validate_sequence(path.points, path.speeds, path.tolerances, gamma=2.0)


def test_rs_cusps_followed_forward_stop_reverse(rs_run):
    path, _, r = rs_run
    v = r.inputs[:, 0]
    assert np.abs(np.diff(v)).max() <= 0.01
    assert not np.any(v[1:] * v[:-1] < 0.0)  # every sign change passes through a sample with v = 0
    moving = np.abs(v) > 1e-6
    signs = np.sign(v[moving])
    changes = np.flatnonzero(signs[1:] != signs[:-1])
    assert len(changes) == len(path.cusps) == 2
    assert signs[0] > 0  # forward first, then backward, then forward
    sample_of_change = np.flatnonzero(moving)[changes + 1] - 1  # last non-moving sample before the new sign
    assert np.all(np.abs(v[sample_of_change]) <= 1e-6)
    for c in path.cusps:
        dist = np.linalg.norm(r.states[:, :2] - path.points[c, :2], axis=1)
        assert dist.min() <= path.tolerances[c - 1]
        # the cart is near the cusp when it stops
        stop_samples = np.flatnonzero(np.abs(v) <= 1e-6)
        assert np.min(dist[stop_samples]) <= path.tolerances[c - 1]
    err = r.states[-1] - GOAL
    err[2] = geo.wrap_angle(err[2])
    assert np.abs(err).max() < 1e-3


def test_rs_long_arcs_are_split_and_goal_reached():
    path = reeds_shepp((0, 0, 0), (0.0, 2.0, np.pi), turning_radius=1.0, speed=0.5, tolerance=0.01)
    assert np.all(np.abs(segment_theta_d(path.points)) <= np.pi / 2 + 1e-12)
    assert any(abs(k * s) > np.pi / 2 for s, k in rs_moves((0, 0, 0), (0.0, 2.0, np.pi), 1.0))
    r = simulate(Unicycle(), PathFollower.from_path(path, terminal_tolerance=0.0), (0.0, 0.0, 0.0), 60.0, 0.01,
                 method="euler")
    err = r.states[-1] - np.array([0.0, 2.0, np.pi])
    err[2] = geo.wrap_angle(err[2])
    assert np.abs(err).max() < 1e-3
    assert np.abs(np.diff(r.inputs[:, 0])).max() <= 0.01


def test_from_waypoints_lines_and_arcs():
    moves = [(1.0, 0.0), (np.pi / 2, 1.0), (-1.0, 0.0), (-np.pi, -0.5)]
    path = from_waypoints((0, 0, 0), moves, speed=0.4, tolerance=0.005)
    # forward 1, left quarter circle of radius 1, back 1, then backwards along a right arc of radius 2
    end = path.points[-1]
    th = np.pi / 2 + (-np.pi) * (-0.5)
    assert geo.wrap_angle(end[2] - th) == pytest.approx(0.0, abs=1e-12)
    # position by integrating the moves numerically
    q = np.zeros(3)
    for s, k in moves:
        n = 20000
        for _ in range(n):
            q = q + (s / n) * np.array([np.cos(q[2] + k * s / n / 2), np.sin(q[2] + k * s / n / 2), k])
    assert np.abs(end[:2] - q[:2]).max() < 1e-6
    assert len(path.cusps) == 1 and path.speeds[0] == 0.0
    assert np.all(np.abs(path.speeds) <= 0.4)
    validate_sequence(path.points, path.speeds, path.tolerances, gamma=1.01)
    with pytest.raises(ValueError, match=r"moves\[1\] must be a pair"):
        from_waypoints((0, 0, 0), [(1.0, 0.0), (1.0,)], speed=0.5)
    with pytest.raises(ValueError, match="speed must be positive"):
        from_waypoints((0, 0, 0), moves, speed=0.0)
    with pytest.raises(ValueError, match="coincide"):
        reeds_shepp((1, 2, 0.3), (1, 2, 0.3), 1.0, 0.5)
