"""The one conversion between our frame and MAVLink's: used by the simulated rover and by the bridge.

Ours (the thesis's): x east, y north, theta counter-clockwise from east, omega counter-clockwise positive.
MAVLink's: local NED (x north, y east, z down), yaw clockwise from north, yaw rate clockwise positive
(LOCAL_POSITION_NED, ATTITUDE, SET_POSITION_TARGET_LOCAL_NED; the body frame of MAV_FRAME_BODY_NED has x forward,
y right). So x = north_east[1], y = north_east[0], theta = wrap(pi/2 - yaw), omega = -yawspeed; a (v, omega)
command is vx = v, vy = 0, yaw_rate = -omega in MAV_FRAME_BODY_NED (8).

Every function is vectorised (numpy broadcasting) and returns floats or arrays of floats.
"""

from __future__ import annotations

import numpy as np

from nonholo_ctrl.geometry import wrap_angle

#: SET_POSITION_TARGET_LOCAL_NED type_mask for "velocity + yaw rate": position, acceleration and yaw ignored
#: (bits 0-2, 6-8, 10). MAVSDK's ``set_velocity_body`` sends this mask in MAV_FRAME_BODY_NED.
TYPE_MASK_VELOCITY_YAW_RATE = 0b0000_0101_1100_0111  # 1479
#: MAV_FRAME_BODY_NED: velocity in the vehicle's body axes (x forward, y right), yaw rate clockwise.
MAV_FRAME_BODY_NED = 8

#: Mean Earth radius used for the flat-Earth offset of a home position (m).
EARTH_RADIUS = 6378137.0


def theta_from_yaw(yaw):
    """Our heading theta (counter-clockwise from east) from a NED yaw (clockwise from north), in [-pi, pi)."""
    return wrap_angle(np.pi / 2 - np.asarray(yaw, dtype=float))


def yaw_from_theta(theta):
    """NED yaw (clockwise from north, in [-pi, pi)) from our heading theta."""
    return wrap_angle(np.pi / 2 - np.asarray(theta, dtype=float))


def pose_from_ned(north, east, yaw) -> np.ndarray:
    """Our pose (x, y, theta) from LOCAL_POSITION_NED (x = north, y = east) and ATTITUDE.yaw; shape (..., 3)."""
    north, east = np.asarray(north, dtype=float), np.asarray(east, dtype=float)
    theta = theta_from_yaw(yaw)
    north, east, theta = np.broadcast_arrays(north, east, theta)
    return np.stack([east, north, theta], axis=-1)


def ned_from_pose(q) -> np.ndarray:
    """(north, east, yaw) of a pose q = (x, y, theta); shape (..., 3)."""
    q = np.asarray(q, dtype=float)
    return np.stack([q[..., 1], q[..., 0], yaw_from_theta(q[..., 2])], axis=-1)


def omega_from_yaw_rate(yaw_rate):
    """Our turn rate (counter-clockwise positive) from a NED yaw rate / ATTITUDE.yawspeed (clockwise positive)."""
    return -np.asarray(yaw_rate, dtype=float)


def yaw_rate_from_omega(omega):
    """NED yaw rate (clockwise positive) from our turn rate omega."""
    return -np.asarray(omega, dtype=float)


def body_setpoint_from_command(v, omega) -> tuple[float, float, float]:
    """(vx, vy, yaw_rate) of a MAV_FRAME_BODY_NED velocity + yaw-rate setpoint commanding (v, omega)."""
    return float(v), 0.0, float(yaw_rate_from_omega(omega))


def command_from_body_setpoint(vx, yaw_rate) -> tuple[float, float]:
    """(v, omega) meant by a MAV_FRAME_BODY_NED setpoint with forward speed vx and yaw rate yaw_rate."""
    return float(vx), float(omega_from_yaw_rate(yaw_rate))


def ned_velocity(theta, v) -> np.ndarray:
    """(v_north, v_east) of a cart with heading theta moving at forward speed v; shape (..., 2)."""
    theta, v = np.asarray(theta, dtype=float), np.asarray(v, dtype=float)
    return np.stack([v * np.sin(theta), v * np.cos(theta)], axis=-1)


def global_from_local(north, east, home) -> tuple[float, float]:
    """(lat, lon) in degrees of a local NED offset from ``home`` = (lat, lon, alt), flat-Earth approximation."""
    lat0, lon0 = float(home[0]), float(home[1])
    lat = lat0 + np.degrees(float(north) / EARTH_RADIUS)
    lon = lon0 + np.degrees(float(east) / (EARTH_RADIUS * np.cos(np.radians(lat0))))
    return float(lat), float(lon)


def local_from_global(lat, lon, home) -> tuple[float, float]:
    """(north, east) in metres of (lat, lon) relative to ``home``, the inverse of :func:`global_from_local`."""
    lat0, lon0 = float(home[0]), float(home[1])
    north = np.radians(float(lat) - lat0) * EARTH_RADIUS
    east = np.radians(float(lon) - lon0) * EARTH_RADIUS * np.cos(np.radians(lat0))
    return float(north), float(east)
