"""The one frame conversion: our (x east, y north, theta CCW from east) against NED / clockwise yaw."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nonholo_ctrl.mavlink import frames, vehicles

angles = st.floats(-20.0, 20.0)
coords = st.floats(-1e4, 1e4)


@pytest.mark.parametrize(("theta", "yaw"), [(0.0, math.pi / 2), (math.pi / 2, 0.0), (-math.pi / 2, -math.pi),
                                            (math.pi / 4, math.pi / 4), (3 * math.pi / 4, -math.pi / 4)])
def test_compass_points(theta, yaw):
    # east is yaw +90 deg, north yaw 0, south yaw 180 deg (wrapped to -pi), north-east both 45 deg
    assert float(frames.yaw_from_theta(theta)) == pytest.approx(yaw, abs=1e-15)
    assert float(frames.theta_from_yaw(yaw)) == pytest.approx(theta, abs=1e-15)


def test_pose_and_velocity_components():
    q = frames.pose_from_ned(north=2.0, east=-1.0, yaw=0.25)
    assert q == pytest.approx([-1.0, 2.0, math.pi / 2 - 0.25], abs=1e-15)
    assert frames.ned_from_pose([-1.0, 2.0, math.pi / 2 - 0.25]) == pytest.approx([2.0, -1.0, 0.25], abs=1e-15)
    assert frames.ned_velocity(0.0, 2.0) == pytest.approx([0.0, 2.0])  # facing east: all east
    assert frames.ned_velocity(math.pi / 2, 2.0) == pytest.approx([2.0, 0.0], abs=1e-15)  # facing north


def test_command_and_setpoint():
    assert frames.body_setpoint_from_command(0.7, 0.3) == (0.7, 0.0, -0.3)  # CCW omega is negative yaw rate
    assert frames.command_from_body_setpoint(0.7, -0.3) == (0.7, 0.3)
    assert vehicles.TYPE_MASK_VELOCITY_YAW_RATE == 1479 and vehicles.ARDUPILOT.setpoint_frame == 8


def test_global_offsets():
    home = (60.0, 10.0, 100.0)
    lat, lon = frames.global_from_local(111.0, 50.0, home)
    assert lat - 60.0 == pytest.approx(math.degrees(111.0 / 6378137.0))
    assert (lon - 10.0) * math.cos(math.radians(60.0)) == pytest.approx(math.degrees(50.0 / 6378137.0))
    assert frames.local_from_global(lat, lon, home) == pytest.approx((111.0, 50.0), abs=1e-9)


@given(coords, coords, angles)
def test_round_trips(x, y, theta):
    ned = frames.ned_from_pose([x, y, theta])
    back = frames.pose_from_ned(ned[0], ned[1], ned[2])
    assert back[:2] == pytest.approx([x, y], abs=0)
    assert abs(float(np.angle(np.exp(1j * (back[2] - theta))))) < 1e-12
    assert -math.pi <= ned[2] < math.pi and -math.pi <= back[2] < math.pi
    v, w = frames.command_from_body_setpoint(*frames.body_setpoint_from_command(x, theta)[::2])
    assert (v, w) == (x, theta)


@given(angles, st.floats(-5, 5))
def test_velocity_matches_heading(theta, v):
    vn, ve = frames.ned_velocity(theta, v)
    yaw = float(frames.yaw_from_theta(theta))
    assert (vn, ve) == pytest.approx((v * math.cos(yaw), v * math.sin(yaw)), abs=1e-12)  # along NED yaw
