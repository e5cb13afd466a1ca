"""The one conversion between our frame and MAVLink's: used by the simulated rover and by the bridge.

Ours (the thesis's): x east, y north, theta counter-clockwise from east, omega counter-clockwise positive.
MAVLink's: local NED (x north, y east, z down), yaw clockwise from north, yaw rate clockwise positive
(LOCAL_POSITION_NED, ATTITUDE, SET_POSITION_TARGET_LOCAL_NED; the body frame of MAV_FRAME_BODY_NED has x forward,
y right). So x = north_east[1], y = north_east[0], theta = wrap(pi/2 - yaw), omega = -yawspeed; a (v, omega)
command is vx = v, vy = 0, yaw_rate = -omega in MAV_FRAME_BODY_NED (the type mask:
:data:`nonholo_ctrl.mavlink.vehicles.TYPE_MASK_VELOCITY_YAW_RATE`).

Every function is vectorised (numpy broadcasting) and returns floats or arrays of floats.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from nonholo_ctrl.geometry import wrap_angle

#: Mean Earth radius used for the flat-Earth offset of a home position (m).
EARTH_RADIUS = 6378137.0


def theta_from_yaw(yaw: npt.ArrayLike) -> Any:
    """Our heading theta (counter-clockwise from east) from a NED yaw (clockwise from north).

    Parameters
    ----------
    yaw : float or array_like
        NED yaw, rad.

    Returns
    -------
    float or ndarray
        theta = wrap(pi/2 - yaw) in [-pi, pi), rad.
    """
    return wrap_angle(np.pi / 2 - np.asarray(yaw, dtype=float))


def yaw_from_theta(theta: npt.ArrayLike) -> Any:
    """NED yaw (clockwise from north) from our heading theta.

    Parameters
    ----------
    theta : float or array_like
        Our heading, rad.

    Returns
    -------
    float or ndarray
        yaw = wrap(pi/2 - theta) in [-pi, pi), rad.
    """
    return wrap_angle(np.pi / 2 - np.asarray(theta, dtype=float))


def pose_from_ned(north: npt.ArrayLike, east: npt.ArrayLike, yaw: npt.ArrayLike) -> np.ndarray:
    """Our pose from LOCAL_POSITION_NED (x = north, y = east) and ATTITUDE.yaw.

    Parameters
    ----------
    north, east : float or array_like
        NED position, m.
    yaw : float or array_like
        NED yaw, rad.

    Returns
    -------
    ndarray, shape (..., 3)
        (x, y, theta) = (east, north, wrap(pi/2 - yaw)) in (m, m, rad).
    """
    north, east = np.asarray(north, dtype=float), np.asarray(east, dtype=float)
    theta = theta_from_yaw(yaw)
    north, east, theta = np.broadcast_arrays(north, east, theta)
    return np.stack([east, north, theta], axis=-1)


def ned_from_pose(q: npt.ArrayLike) -> np.ndarray:
    """The NED position and yaw of a pose.

    Parameters
    ----------
    q : array_like, shape (..., 3)
        (x, y, theta) in (m, m, rad).

    Returns
    -------
    ndarray, shape (..., 3)
        (north, east, yaw) in (m, m, rad).
    """
    q = np.asarray(q, dtype=float)
    return np.stack([q[..., 1], q[..., 0], yaw_from_theta(q[..., 2])], axis=-1)


def omega_from_yaw_rate(yaw_rate: npt.ArrayLike) -> np.ndarray:
    """Our turn rate (counter-clockwise positive) from a NED yaw rate / ATTITUDE.yawspeed (clockwise positive).

    Parameters
    ----------
    yaw_rate : float or array_like
        NED yaw rate, rad/s.

    Returns
    -------
    ndarray
        omega = -yaw_rate, rad/s.
    """
    return -np.asarray(yaw_rate, dtype=float)


def yaw_rate_from_omega(omega: npt.ArrayLike) -> np.ndarray:
    """NED yaw rate (clockwise positive) from our turn rate.

    Parameters
    ----------
    omega : float or array_like
        Our turn rate, rad/s.

    Returns
    -------
    ndarray
        yaw_rate = -omega, rad/s.
    """
    return -np.asarray(omega, dtype=float)


def body_setpoint_from_command(v: float, omega: float) -> tuple[float, float, float]:
    """The MAV_FRAME_BODY_NED velocity + yaw-rate setpoint commanding (v, omega).

    Parameters
    ----------
    v : float
        Forward speed, m/s.
    omega : float
        Turn rate (counter-clockwise positive), rad/s.

    Returns
    -------
    tuple of float
        (vx, vy, yaw_rate) = (v, 0, -omega) in (m/s, m/s, rad/s).
    """
    return float(v), 0.0, float(yaw_rate_from_omega(omega))


def command_from_body_setpoint(vx: float, yaw_rate: float) -> tuple[float, float]:
    """The (v, omega) meant by a MAV_FRAME_BODY_NED setpoint.

    Parameters
    ----------
    vx : float
        Forward speed, m/s.
    yaw_rate : float
        Yaw rate (clockwise positive), rad/s.

    Returns
    -------
    tuple of float
        (v, omega) = (vx, -yaw_rate) in (m/s, rad/s).
    """
    return float(vx), float(omega_from_yaw_rate(yaw_rate))


def ned_velocity(theta: npt.ArrayLike, v: npt.ArrayLike) -> np.ndarray:
    """The NED velocity of a cart.

    Parameters
    ----------
    theta : float or array_like
        Heading, rad.
    v : float or array_like
        Forward speed, m/s.

    Returns
    -------
    ndarray, shape (..., 2)
        (v_north, v_east) = (v sin(theta), v cos(theta)), m/s.
    """
    theta, v = np.asarray(theta, dtype=float), np.asarray(v, dtype=float)
    return np.stack([v * np.sin(theta), v * np.cos(theta)], axis=-1)


def global_from_local(north: float, east: float, home: Sequence[float]) -> tuple[float, float]:
    """Latitude and longitude of a local NED offset from ``home`` (flat-Earth approximation, radius
    :data:`EARTH_RADIUS`).

    Parameters
    ----------
    north, east : float
        The offset, m.
    home : sequence of float
        (lat, lon, alt) of home in (deg, deg, m).

    Returns
    -------
    tuple of float
        (lat, lon), degrees.
    """
    lat0, lon0 = float(home[0]), float(home[1])
    lat = lat0 + np.degrees(float(north) / EARTH_RADIUS)
    lon = lon0 + np.degrees(float(east) / (EARTH_RADIUS * np.cos(np.radians(lat0))))
    return float(lat), float(lon)


def local_from_global(lat: float, lon: float, home: Sequence[float]) -> tuple[float, float]:
    """The local NED offset of (lat, lon) from ``home``, the inverse of :func:`global_from_local`.

    Parameters
    ----------
    lat, lon : float
        The position, degrees.
    home : sequence of float
        (lat, lon, alt) of home in (deg, deg, m).

    Returns
    -------
    tuple of float
        (north, east), m.
    """
    lat0, lon0 = float(home[0]), float(home[1])
    north = np.radians(float(lat) - lat0) * EARTH_RADIUS
    east = np.radians(float(lon) - lon0) * EARTH_RADIUS * np.cos(np.radians(lat0))
    return float(north), float(east)
