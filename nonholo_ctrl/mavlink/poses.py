"""The bridge's pose tracker: the latest LOCAL_POSITION_NED and ATTITUDE as small records, what is rejected and why.

A pose is complete when both a position and an attitude newer than those last used have arrived; the tracker hands
it out as a :class:`Pose` in our frame (x east, y north, theta counter-clockwise from east, as
:func:`nonholo_ctrl.mavlink.frames.pose_from_ned`, computed on floats: one state per message, no arrays).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["FUTURE_SLACK_MS", "Attitude", "Pose", "PoseTracker", "Position", "theta_from_yaw", "wrap"]

#: A pose stamped more than this (ms) beyond what the vehicle's clock can have reached since the last one is a
#: spoofed or corrupt future timestamp (it would make every true pose after it look out of order).
FUTURE_SLACK_MS = 1000.0
_TWO_PI = 2.0 * math.pi


def wrap(angle: float) -> float:
    """An angle in [-pi, pi): the float twin of :func:`nonholo_ctrl.geometry.wrap_angle` (the same operations).

    Parameters
    ----------
    angle : float
        rad.

    Returns
    -------
    float
        The wrapped angle, rad.
    """
    wrapped = (angle + math.pi) % _TWO_PI - math.pi
    return wrapped - _TWO_PI if wrapped >= math.pi else wrapped


def theta_from_yaw(yaw: float) -> float:
    """Our heading of a NED yaw, wrap(pi/2 - yaw) in [-pi, pi): the float twin of
    :func:`nonholo_ctrl.mavlink.frames.theta_from_yaw` (the same operations, so the same bits).

    Parameters
    ----------
    yaw : float
        NED yaw (clockwise from north), rad.

    Returns
    -------
    float
        theta, rad.
    """
    return wrap(math.pi / 2 - yaw)


@dataclass(frozen=True, slots=True)
class Position:
    """A LOCAL_POSITION_NED taken.

    Parameters
    ----------
    time_boot_ms : int
        The vehicle's stamp, ms.
    north, east : float
        Position, m.
    arrival : float
        When it arrived, s (the bridge's clock).
    velocity : tuple of float or None
        (v_north, v_east), m/s; None when not finite.
    """

    time_boot_ms: int
    north: float
    east: float
    arrival: float
    velocity: tuple[float, float] | None


@dataclass(frozen=True, slots=True)
class Attitude:
    """An ATTITUDE taken.

    Parameters
    ----------
    time_boot_ms : int
        The vehicle's stamp, ms.
    yaw : float
        NED yaw, rad.
    arrival : float
        When it arrived, s (the bridge's clock).
    """

    time_boot_ms: int
    yaw: float
    arrival: float


@dataclass(frozen=True, slots=True)
class Pose:
    """A complete pose in our frame.

    Parameters
    ----------
    x : float
        East, m.
    y : float
        North, m.
    theta : float
        Heading, counter-clockwise from east, rad.
    time_boot_ms : int
        The position's stamp, ms (the vehicle's clock: the sample the pose belongs to).
    completed : float
        Arrival of the later of its two messages, s (the bridge's clock).
    """

    x: float
    y: float
    theta: float
    time_boot_ms: int
    completed: float

    @property
    def q(self) -> tuple[float, float, float]:
        """(x, y, theta)."""
        return self.x, self.y, self.theta


class PoseTracker:
    """The latest :class:`Position` and :class:`Attitude`. A message is ignored and counted when it is not newer
    (time_boot_ms) than the last one of its kind ("out_of_order"), stamped in the future ("future"), or carries a
    NaN or inf ("non_finite")."""

    def __init__(self) -> None:
        self.position: Position | None = None
        self.attitude: Attitude | None = None
        self.ignored = {"out_of_order": 0, "future": 0, "non_finite": 0}
        self._used = (-1, -1)

    @property
    def velocity(self) -> tuple[float, float] | None:
        """(v_north, v_east) of the latest position, None when unknown or not finite."""
        return None if self.position is None else self.position.velocity

    def _reject(self, ms: int, last: Position | Attitude | None, now: float) -> str | None:
        if last is None:
            return None
        if ms <= last.time_boot_ms:
            return "out_of_order"
        if ms > last.time_boot_ms + (now - last.arrival) * 1000.0 + FUTURE_SLACK_MS:
            return "future"
        return None

    def add_position(self, msg: Any, now: float) -> bool:
        """Take a LOCAL_POSITION_NED received at ``now``; False when it is ignored."""
        ms, north, east = int(msg.time_boot_ms), float(msg.x), float(msg.y)
        why = "non_finite" if not (math.isfinite(north) and math.isfinite(east)) else \
            self._reject(ms, self.position, now)
        if why is not None:
            self.ignored[why] += 1
            return False
        vn, ve = float(getattr(msg, "vx", math.nan)), float(getattr(msg, "vy", math.nan))
        self.position = Position(ms, north, east, now, (vn, ve) if math.isfinite(vn) and math.isfinite(ve) else None)
        return True

    def add_attitude(self, msg: Any, now: float) -> bool:
        """Take an ATTITUDE received at ``now``; False when it is ignored."""
        ms, yaw = int(msg.time_boot_ms), float(msg.yaw)
        why = "non_finite" if not math.isfinite(yaw) else self._reject(ms, self.attitude, now)
        if why is not None:
            self.ignored[why] += 1
            return False
        self.attitude = Attitude(ms, yaw, now)
        return True

    def add(self, msg: Any, now: float) -> bool:
        """Take a LOCAL_POSITION_NED or ATTITUDE message received at ``now``; False when it is ignored."""
        if msg.get_type() == "LOCAL_POSITION_NED":
            return self.add_position(msg, now)
        return self.add_attitude(msg, now)

    def age(self, now: float) -> float:
        """Seconds since the older of the two latest messages arrived (inf before both have)."""
        if self.position is None or self.attitude is None:
            return math.inf
        return now - min(self.position.arrival, self.attitude.arrival)

    @property
    def fresh(self) -> bool:
        """True when both a position and an attitude newer than those last used have arrived."""
        return (self.position is not None and self.attitude is not None
                and self.position.time_boot_ms > self._used[0] and self.attitude.time_boot_ms > self._used[1])

    def offer_again(self) -> None:
        """Count the latest messages as not used yet (the drive's first sample takes the pose start-up saw)."""
        self._used = (-1, -1)

    def pose(self) -> Pose:
        """The latest pose, marking both messages as used."""
        p, a = self.position, self.attitude
        assert p is not None and a is not None
        self._used = (p.time_boot_ms, a.time_boot_ms)
        return Pose(p.east, p.north, theta_from_yaw(a.yaw), p.time_boot_ms, max(p.arrival, a.arrival))
