"""What the simulated rover's autopilot does with each command and setpoint: modes, arming, targets, timeouts.

No I/O and no clock of its own: every handler gets the pose ``q = (x, y, theta)`` (our frame) and the time ``now``
(seconds) from :class:`~nonholo_ctrl.mavlink.sim_rover.SimRover`, so the behaviour is a deterministic function of
the messages and their arrival times. Two personalities:

- :class:`ArduPilotRover`: Rover's GUIDED mode as in ``Rover/GCS_MAVLink_Rover.cpp`` (which setpoints are
  accepted and what they mean: ``handle_set_position_target_local_ned`` / ``_global_int``,
  ``handle_command_int_do_reposition``, ``handle_guided_request``), ``Rover/mode_guided.cpp`` (the GUID_TIMEOUT
  stop, ``set_desired_location``), ``Rover/defines.h`` (the type_mask groups) and
  ``libraries/GCS_MAVLink/GCS_Common.cpp`` (DO_SET_MODE, ARM_DISARM results).
- :class:`PX4Rover`: PX4's offboard rules from its documentation (``flight_modes/offboard``): setpoints must stream
  at > 2 Hz before OFFBOARD is accepted, OFFBOARD is left COM_OF_LOSS_T after the last one, rovers ignore yaw and
  yaw rate; DO_REPOSITION drives to the point in Hold (the navigator's reposition).

Position targets are driven by :meth:`RoverAutopilot.position_command`, a simple ArduPilot-like controller (the
behaviour of ``libraries/AR_WPNav/AR_WPNav.cpp``, not its S-curves): P heading control to the bearing of the
point, speed max(cos e, 0) of the limit and at most sqrt(2 a d), stop within the arrival radius.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from nonholo_ctrl.geometry import wrap_angle
from nonholo_ctrl.mavlink import frames
from nonholo_ctrl.mavlink.link import mavutil
from nonholo_ctrl.mavlink.params import ARDUPILOT_PARAMS, GRAVITY, PX4_PARAMS, ParamStore
from nonholo_ctrl.mavlink.vehicles import ARDUPILOT, PX4, VehicleProfile

if TYPE_CHECKING:
    import numpy as np

logger = logging.getLogger(__name__)

# MAVLink enum values used here, from pymavlink's dialect (common.xml), named as there.
_MAV = mavutil().mavlink
MAV_RESULT_ACCEPTED = _MAV.MAV_RESULT_ACCEPTED
MAV_RESULT_TEMPORARILY_REJECTED = _MAV.MAV_RESULT_TEMPORARILY_REJECTED
MAV_RESULT_DENIED = _MAV.MAV_RESULT_DENIED
MAV_RESULT_UNSUPPORTED = _MAV.MAV_RESULT_UNSUPPORTED
MAV_RESULT_FAILED = _MAV.MAV_RESULT_FAILED
MAV_AUTOPILOT_ARDUPILOTMEGA = _MAV.MAV_AUTOPILOT_ARDUPILOTMEGA
MAV_AUTOPILOT_PX4 = _MAV.MAV_AUTOPILOT_PX4
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = _MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
MAV_MODE_FLAG_GUIDED_ENABLED = _MAV.MAV_MODE_FLAG_GUIDED_ENABLED
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = _MAV.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
MAV_MODE_FLAG_SAFETY_ARMED = _MAV.MAV_MODE_FLAG_SAFETY_ARMED
MAV_STATE_STANDBY = _MAV.MAV_STATE_STANDBY
MAV_STATE_ACTIVE = _MAV.MAV_STATE_ACTIVE
MAV_SEVERITY_CRITICAL = _MAV.MAV_SEVERITY_CRITICAL
MAV_SEVERITY_WARNING = _MAV.MAV_SEVERITY_WARNING
MAV_SEVERITY_INFO = _MAV.MAV_SEVERITY_INFO
MAV_FRAME_LOCAL_NED = _MAV.MAV_FRAME_LOCAL_NED
MAV_FRAME_LOCAL_OFFSET_NED = _MAV.MAV_FRAME_LOCAL_OFFSET_NED
MAV_FRAME_BODY_NED = _MAV.MAV_FRAME_BODY_NED
MAV_FRAME_BODY_OFFSET_NED = _MAV.MAV_FRAME_BODY_OFFSET_NED
#: Frames of SET_POSITION_TARGET_GLOBAL_INT that Rover accepts (``handle_set_position_target_global_int``).
GLOBAL_FRAMES = (_MAV.MAV_FRAME_GLOBAL, _MAV.MAV_FRAME_GLOBAL_INT, _MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                 _MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, _MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                 _MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
#: Deceleration (m/s^2) of the position controller's approach, v <= sqrt(2 a d) (ours, not an ArduPilot value).
POSITION_DECEL = 1.0

# SET_POSITION_TARGET_* type_mask groups as Rover/defines.h tests them: a group is ignored if ANY of its bits is
# set (so VY_IGNORE alone ignores the whole velocity). The z components play no part.
POS_IGNORE = _MAV.POSITION_TARGET_TYPEMASK_X_IGNORE | _MAV.POSITION_TARGET_TYPEMASK_Y_IGNORE
VEL_IGNORE = _MAV.POSITION_TARGET_TYPEMASK_VX_IGNORE | _MAV.POSITION_TARGET_TYPEMASK_VY_IGNORE
ACC_IGNORE = _MAV.POSITION_TARGET_TYPEMASK_AX_IGNORE | _MAV.POSITION_TARGET_TYPEMASK_AY_IGNORE
YAW_IGNORE = _MAV.POSITION_TARGET_TYPEMASK_YAW_IGNORE
YAW_RATE_IGNORE = _MAV.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
# SET_ATTITUDE_TARGET type_mask bits (Rover/defines.h).
ATT_YAW_RATE_IGNORE = _MAV.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
ATT_THROTTLE_IGNORE = _MAV.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE

#: ArduPilot Rover mode numbers (custom_mode) this simulator models (the profile's).
ARDUPILOT_MODES = ARDUPILOT.modes
_PX4_MODES = PX4.modes


@dataclass(frozen=True)
class Target:
    """A guided target in our frame.

    Parameters
    ----------
    kind : {"rate", "heading", "position"}
        "rate": speed + turn rate; "heading": speed + heading; "position": a point to drive to.
    speed : float, default 0.0
        Forward speed, m/s (position targets: the speed limit; 0 for the autopilot's default).
    omega : float, default 0.0
        Turn rate, rad/s ("rate").
    theta : float, default 0.0
        Heading, rad ("heading").
    point : tuple of float, default (0.0, 0.0)
        (x, y), m ("position").
    time : float, default 0.0
        When the target arrived, s.
    """

    kind: str
    speed: float = 0.0  # position targets: the speed limit (0: the autopilot's default)
    omega: float = 0.0
    theta: float = 0.0
    point: tuple[float, float] = (0.0, 0.0)
    time: float = 0.0


def _quaternion_yaw(q) -> float:
    """Yaw (NED, clockwise from north) of a quaternion (w, x, y, z)."""
    w, x, y, z = (float(c) for c in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class RoverAutopilot:
    """Shared state and limits of an autopilot personality; subclasses decide which messages are accepted and what they
    mean.

    Parameters
    ----------
    params : ParamStore
        The autopilot's parameters.
    """

    #: The autopilot's facts (modes, parameter names): :mod:`nonholo_ctrl.mavlink.vehicles`.
    profile: VehicleProfile
    #: AUTOPILOT_VERSION capabilities: only what this personality implements.
    capabilities = 0

    def __init__(self, params: ParamStore):
        self.params = params
        self.mode = 0
        self.armed = False
        self.target: Target | None = None
        #: Our (x, y) of the last position target, kept after arrival (what POSITION_TARGET_GLOBAL_INT reports).
        self.destination: tuple[float, float] | None = None
        self.texts: list[tuple[int, str]] = []

    # -- state reported in HEARTBEAT -------------------------------------------------------------------------
    @property
    def guided(self) -> bool:
        """True in the mode that obeys setpoints (GUIDED / OFFBOARD)."""
        raise NotImplementedError

    def base_mode(self) -> int:
        """HEARTBEAT base_mode: custom mode flag, guided flag in GUIDED/OFFBOARD, armed bit."""
        flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.guided:
            flags |= MAV_MODE_FLAG_GUIDED_ENABLED
        if self.armed:
            flags |= MAV_MODE_FLAG_SAFETY_ARMED
        return flags

    def system_status(self) -> int:
        """HEARTBEAT system_status: ACTIVE when armed, STANDBY otherwise."""
        return MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY

    # -- commands --------------------------------------------------------------------------------------------
    def arm_disarm(self, param1: float, now: float) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM: 1 arms, 0 disarms (and drops the target), anything else is UNSUPPORTED."""
        if param1 == 1.0:
            self.armed = True
            return MAV_RESULT_ACCEPTED
        if param1 == 0.0:
            self.armed = False
            self.target = None
            return MAV_RESULT_ACCEPTED
        return MAV_RESULT_UNSUPPORTED

    def set_mode(self, base_mode: float, custom: float, sub: float, now: float) -> int:
        """MAV_CMD_DO_SET_MODE; returns the MAV_RESULT."""
        raise NotImplementedError

    @property
    def moving(self) -> bool:
        """True when the autopilot obeys its target now: armed, in GUIDED / OFFBOARD."""
        return self.armed and self.guided

    def position_target(self, msg: Any, q: np.ndarray, now: float) -> bool:
        """SET_POSITION_TARGET_LOCAL_NED; True when it set a target."""
        raise NotImplementedError

    def global_target(self, msg: Any, point: tuple[float, float], q: np.ndarray, now: float) -> bool:
        """SET_POSITION_TARGET_GLOBAL_INT whose lat/lon is our ``point``; True when it set a target."""
        return False

    def reposition(self, point: tuple[float, float], speed: float, change_mode: bool, now: float) -> int:
        """MAV_CMD_DO_REPOSITION to our ``point`` (``speed`` > 0 sets the speed limit); returns the MAV_RESULT."""
        return MAV_RESULT_UNSUPPORTED

    def guided_goto(self, point: tuple[float, float], now: float) -> bool:
        """MISSION_ITEM(_INT) with current = 2 (a guided waypoint); True when accepted."""
        return False

    def _go_to(self, point: tuple[float, float], now: float, speed: float = 0.0) -> None:
        self.target = Target("position", speed=max(float(speed), 0.0), point=(float(point[0]), float(point[1])),
                             time=now)
        self.destination = self.target.point

    def attitude_target(self, msg: Any, q: np.ndarray, now: float) -> bool:
        """SET_ATTITUDE_TARGET; True when it set a target."""
        return False

    def update(self, q: np.ndarray, now: float) -> None:
        """Timeouts and arrival checks, once per loop tick before :meth:`command`."""
        t = self.target
        if t is not None and t.kind == "position":
            if math.hypot(t.point[0] - q[0], t.point[1] - q[1]) <= self.arrival_radius():
                self.target = None  # arrived: stop, keep reporting the destination

    def arrival_radius(self) -> float:
        """Distance (m) within which a position target counts as reached."""
        return 0.5

    # -- the (v, omega) sent to the plant ----------------------------------------------------------------------
    def limit(self, v: float, omega: float) -> tuple[float, float]:
        """Apply the speed, turn-rate and lateral-acceleration limits to a command."""
        lateral = self.profile.lateral_g_param
        vmax = self.params[self.profile.speed_param]
        v = min(max(v, -vmax), vmax)
        rate_max = math.radians(self.params[self.profile.turn_rate_param])
        if rate_max > 0.0:
            omega = min(max(omega, -rate_max), rate_max)
        if lateral is not None and self.params[lateral] > 0.0 and v != 0.0:
            w_lat = self.params[lateral] * GRAVITY / abs(v)
            omega = min(max(omega, -w_lat), w_lat)
        return v, omega

    def command(self, q: np.ndarray) -> tuple[float, float]:
        """The (v, omega) the autopilot applies now: zero unless armed, guided and holding a target."""
        t = self.target
        if not self.moving or t is None:
            return 0.0, 0.0
        gain = self.params[self.profile.heading_gain_param]
        if t.kind == "rate":
            return self.limit(t.speed, t.omega)
        if t.kind == "heading":
            return self.limit(t.speed, gain * float(wrap_angle(t.theta - q[2])))
        return self.position_command(t, q)

    def position_command(self, t: Target, q: np.ndarray) -> tuple[float, float]:
        """The position controller: turn rate P x heading error e to the bearing of the point; speed the limit
        (the target's, else the speed parameter) times max(cos e, 0) (a turn on the spot when the point is
        abeam or behind), at most sqrt(2 a d) with a = POSITION_DECEL so it slows down over the last metres."""
        dx, dy = t.point[0] - q[0], t.point[1] - q[1]
        error = float(wrap_angle(math.atan2(dy, dx) - q[2]))
        vmax = t.speed if t.speed > 0.0 else self.params[self.profile.speed_param]
        v = min(vmax, math.sqrt(2.0 * POSITION_DECEL * math.hypot(dx, dy))) * max(math.cos(error), 0.0)
        return self.limit(v, self.params[self.profile.heading_gain_param] * error)

    def _heading_target(self, vx: float, vy: float, body: bool, q) -> float:
        """Our theta of a velocity vector's direction (NED components; ``body``: rotated by the yaw)."""
        yaw = math.atan2(vy, vx)
        if body:
            yaw += float(frames.yaw_from_theta(q[2]))
        return float(frames.theta_from_yaw(yaw))

    def _point_target(self, msg, q) -> tuple[float, float]:
        """Our (x, y) of a position setpoint in frame 1, 7, 8 or 9 (Rover/GCS_MAVLink_Rover.cpp)."""
        if msg.coordinate_frame in (MAV_FRAME_BODY_NED, MAV_FRAME_BODY_OFFSET_NED):
            yaw = float(frames.yaw_from_theta(q[2]))
            north = msg.x * math.cos(yaw) - msg.y * math.sin(yaw)
            east = msg.x * math.sin(yaw) + msg.y * math.cos(yaw)
            return float(q[0] + east), float(q[1] + north)
        if msg.coordinate_frame == MAV_FRAME_LOCAL_OFFSET_NED:
            return float(q[0] + msg.y), float(q[1] + msg.x)
        return float(msg.y), float(msg.x)


class ArduPilotRover(RoverAutopilot):
    """ArduPilot Rover: MANUAL / HOLD / GUIDED, velocity, yaw-rate, heading and position targets in GUIDED.

    Parameters
    ----------
    params : dict of str to float, optional
        Overrides of ArduPilot's parameter defaults (by name, in their units).
    """

    profile = ARDUPILOT
    capabilities = (_MAV.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | _MAV.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                    | _MAV.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | _MAV.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                    | _MAV.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                    | _MAV.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                    | _MAV.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                    | _MAV.MAV_PROTOCOL_CAPABILITY_MAVLINK2)

    def __init__(self, params: dict[str, float] | None = None):
        super().__init__(ParamStore(ARDUPILOT_PARAMS, params))
        self.mode = self.profile.modes[self.profile.initial_mode]

    def arrival_radius(self) -> float:
        """WP_RADIUS."""
        return self.params["WP_RADIUS"]

    @property
    def guided(self) -> bool:
        """True in GUIDED (custom_mode 15)."""
        return self.mode == self.profile.drive_custom_mode

    def set_mode(self, base_mode: float, custom: float, sub: float, now: float) -> int:
        """DO_SET_MODE as GCS_Common.cpp's _set_mode_common: custom modes only; an unknown mode FAILED."""
        if not int(base_mode) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return MAV_RESULT_UNSUPPORTED
        mode = int(custom)
        if mode != custom or mode not in ARDUPILOT_MODES.values():
            return MAV_RESULT_FAILED
        if mode != self.mode:
            # ModeGuided::_enter starts in the Stop sub-mode: no target until a setpoint arrives.
            self.mode = mode
            self.target = self.destination = None
        return MAV_RESULT_ACCEPTED

    def position_target(self, msg: Any, q: np.ndarray, now: float) -> bool:
        """GCS_MAVLINK_Rover::handle_set_position_target_local_ned, with its mask rules."""
        if not self.guided:
            return False
        frame = msg.coordinate_frame
        if frame not in (MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_OFFSET_NED, MAV_FRAME_BODY_NED,
                         MAV_FRAME_BODY_OFFSET_NED):
            return False
        point = None if msg.type_mask & POS_IGNORE else self._point_target(msg, q)
        return self._setpoint(msg, point, frame in (MAV_FRAME_BODY_NED, MAV_FRAME_BODY_OFFSET_NED), q, now,
                              "SET_POSITION_TARGET_LOCAL_NED")

    def global_target(self, msg: Any, point: tuple[float, float] | None, q: np.ndarray, now: float) -> bool:
        """GCS_MAVLINK_Rover::handle_set_position_target_global_int: the same mask rules, NED velocities."""
        if not self.guided or msg.coordinate_frame not in GLOBAL_FRAMES:
            return False
        point = None if msg.type_mask & POS_IGNORE else point
        return self._setpoint(msg, point, False, q, now, "SET_POSITION_TARGET_GLOBAL_INT")

    def reposition(self, point: tuple[float, float], speed: float, change_mode: bool, now: float) -> int:
        """GCS_MAVLINK_Rover::handle_command_int_do_reposition: DENIED outside GUIDED unless the change-mode
        flag is set (then GUIDED is entered), speed > 0 sets the speed, then the destination."""
        if not self.guided and not change_mode:
            return MAV_RESULT_DENIED
        if not self.guided:
            self.set_mode(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, ARDUPILOT_MODES["GUIDED"], 0, now)
        self._go_to(point, now, speed)
        return MAV_RESULT_ACCEPTED

    def guided_goto(self, point: tuple[float, float], now: float) -> bool:
        """GCS_MAVLINK_Rover::handle_guided_request: only in GUIDED."""
        if not self.guided:
            return False
        self._go_to(point, now)
        return True

    def _setpoint(self, msg, point, body: bool, q, now: float, name: str) -> bool:
        """The mask rules of Rover's SET_POSITION_TARGET_* handlers; ``point`` None when position is ignored."""
        mask = msg.type_mask
        vel_ignore, acc_ignore = bool(mask & VEL_IGNORE), bool(mask & ACC_IGNORE)
        yaw_ignore, rate_ignore = bool(mask & YAW_IGNORE), bool(mask & YAW_RATE_IGNORE)
        if not acc_ignore:
            self.texts.append((MAV_SEVERITY_INFO, f"Ignoring {name}; set ACC_IGNORE in mask"))
            return False
        if point is not None:
            self._go_to(point, now)
            return True
        speed, theta = 0.0, float(q[2])
        if not vel_ignore:
            speed = min(math.hypot(msg.vx, msg.vy), self.params[self.profile.speed_param])
            theta = self._heading_target(msg.vx, msg.vy, body, q)
        if not yaw_ignore:
            yaw = msg.yaw + (float(frames.yaw_from_theta(q[2])) if body else 0.0)
            theta = float(frames.theta_from_yaw(yaw))
        # With a yaw or yaw rate beside the velocity, the sign of vx says forward or reverse.
        if not vel_ignore and (not yaw_ignore or not rate_ignore) and msg.vx < 0.0:
            speed = -speed
        omega = float(frames.omega_from_yaw_rate(msg.yaw_rate))
        if not vel_ignore and yaw_ignore and rate_ignore:
            self.target = Target("heading", speed=speed, theta=theta, time=now)
        elif not vel_ignore and yaw_ignore and not rate_ignore:
            self.target = Target("rate", speed=speed, omega=omega, time=now)
        elif not vel_ignore and not yaw_ignore and rate_ignore:
            self.target = Target("heading", speed=speed, theta=theta, time=now)
        elif vel_ignore and not yaw_ignore and rate_ignore:
            self.target = Target("heading", speed=0.0, theta=theta, time=now)
        elif vel_ignore and yaw_ignore and not rate_ignore:
            self.target = Target("rate", speed=0.0, omega=omega, time=now)
        else:  # every other combination (e.g. velocity + yaw + yaw rate) is consumed by no branch
            return False
        self.destination = None  # a speed target has no desired location (Mode::get_desired_location)
        return True

    def attitude_target(self, msg: Any, q: np.ndarray, now: float) -> bool:
        """GCS_MAVLINK_Rover::handle_set_attitude_target: thrust x WP_SPEED, body yaw rate or quaternion heading."""
        if not self.guided or msg.type_mask & ATT_THROTTLE_IGNORE:
            return False
        speed = self.params[self.profile.speed_param] * min(max(float(msg.thrust), -1.0), 1.0)
        if msg.type_mask & ATT_YAW_RATE_IGNORE:
            theta = float(frames.theta_from_yaw(_quaternion_yaw(msg.q)))
            self.target = Target("heading", speed=speed, theta=theta, time=now)
        else:
            self.target = Target("rate", speed=speed, omega=float(frames.omega_from_yaw_rate(msg.body_yaw_rate)),
                                 time=now)
        self.destination = None
        return True

    def update(self, q: np.ndarray, now: float) -> None:
        """ModeGuided::update: stop (and say so) GUID_TIMEOUT after the last velocity/turn-rate/heading target."""
        t = self.target
        timeout = max(self.params["GUID_TIMEOUT"], 0.1)
        if t is not None and t.kind in ("rate", "heading") and now - t.time > timeout:
            self.texts.append((MAV_SEVERITY_WARNING, f"target not received last {timeout:.1f} secs, stopping"))
            self.target = None
        super().update(q, now)


class PX4Rover(RoverAutopilot):
    """PX4 rover: MANUAL / POSCTL / HOLD / OFFBOARD; offboard velocity setpoints steer to their direction.

    Parameters
    ----------
    params : dict of str to float, optional
        Overrides of PX4's parameter defaults (by name, in their units).
    """

    profile = PX4
    capabilities = (_MAV.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | _MAV.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                    | _MAV.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | _MAV.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                    | _MAV.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                    | _MAV.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                    | _MAV.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
    #: Setpoints needed in the last second (and the newest younger than 0.5 s) for the stream to count as > 2 Hz.
    stream_count = 3

    def __init__(self, params: dict[str, float] | None = None):
        super().__init__(ParamStore(PX4_PARAMS, params))
        self.mode = self.profile.modes[self.profile.initial_mode]
        self._setpoint_times: deque[float] = deque(maxlen=self.stream_count)

    @property
    def guided(self) -> bool:
        """True in OFFBOARD (main mode 6)."""
        return self.mode == self.profile.drive_custom_mode

    @property
    def moving(self) -> bool:
        """Armed, and in OFFBOARD, or in Hold with a DO_REPOSITION destination (PX4's navigator repositions)."""
        repositioning = self.mode == _PX4_MODES["HOLD"] and self.target is not None and self.target.kind == "position"
        return self.armed and (self.guided or repositioning)

    def streaming(self, now: float) -> bool:
        """True when setpoints are arriving at more than 2 Hz (offboard 'proof of life')."""
        times = self._setpoint_times
        return len(times) == self.stream_count and now - times[0] <= 1.0 and now - times[-1] < 0.5

    def set_mode(self, base_mode: float, custom: float, sub: float, now: float) -> int:
        """DO_SET_MODE with PX4's (main, sub) in param2/param3; OFFBOARD only while setpoints stream."""
        if not int(base_mode) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return MAV_RESULT_UNSUPPORTED
        mode = self.profile.custom_mode_of(custom, sub)
        if mode not in _PX4_MODES.values():
            return MAV_RESULT_DENIED
        if mode == _PX4_MODES["OFFBOARD"] and not self.streaming(now):
            logger.info("OFFBOARD refused: no setpoint stream")
            return MAV_RESULT_TEMPORARILY_REJECTED
        if mode != self.mode:
            self.mode = mode
            if not self.guided:
                self.target = self.destination = None
        return MAV_RESULT_ACCEPTED

    def position_target(self, msg: Any, q: np.ndarray, now: float) -> bool:
        """Offboard setpoint in LOCAL_NED or BODY_NED: every one is proof of life; applied in OFFBOARD only."""
        frame = msg.coordinate_frame
        if frame not in (MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_NED):
            return False
        point = None if msg.type_mask & POS_IGNORE else self._point_target(msg, q)
        return self._offboard(msg, point, frame == MAV_FRAME_BODY_NED, q, now)

    def global_target(self, msg: Any, point: tuple[float, float], q: np.ndarray, now: float) -> bool:
        """Offboard SET_POSITION_TARGET_GLOBAL_INT (GLOBAL_INT or GLOBAL_RELATIVE_ALT_INT): as the local one."""
        if msg.coordinate_frame not in (_MAV.MAV_FRAME_GLOBAL_INT, _MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            return False
        return self._offboard(msg, None if msg.type_mask & POS_IGNORE else point, False, q, now)

    def reposition(self, point: tuple[float, float], speed: float, change_mode: bool, now: float) -> int:
        """DO_REPOSITION: with the change-mode flag (or already in Hold) Hold is entered and the navigator drives
        to the point; otherwise DENIED."""
        if not change_mode and self.mode != _PX4_MODES["HOLD"]:
            return MAV_RESULT_DENIED
        self.mode = _PX4_MODES["HOLD"]
        self._go_to(point, now, speed)
        return MAV_RESULT_ACCEPTED

    def _offboard(self, msg, point, body: bool, q, now: float) -> bool:
        """Every offboard setpoint is proof of life; position or velocity applied in OFFBOARD only."""
        self._setpoint_times.append(now)
        if point is not None:
            target = Target("position", point=point, time=now)
        elif not msg.type_mask & VEL_IGNORE:
            speed = min(math.hypot(msg.vx, msg.vy), self.params[self.profile.speed_param])
            target = Target("heading", speed=speed, theta=self._heading_target(msg.vx, msg.vy, body, q), time=now)
        else:
            return False
        if self.guided:
            self.target = target
            self.destination = point
        return self.guided

    def update(self, q: np.ndarray, now: float) -> None:
        """Leave OFFBOARD for HOLD COM_OF_LOSS_T after the last setpoint."""
        last = self._setpoint_times[-1] if self._setpoint_times else -math.inf
        if self.guided and now - last > self.params["COM_OF_LOSS_T"]:
            self.mode = _PX4_MODES["HOLD"]
            self.target = None
            self.texts.append((MAV_SEVERITY_CRITICAL, "Offboard control lost: switching to Hold"))
        super().update(q, now)


def make_autopilot(name: str, params: dict[str, float] | None = None) -> RoverAutopilot:
    """An autopilot personality with optional parameter overrides.

    Parameters
    ----------
    name : {"ardupilot", "px4"}
        The personality.
    params : dict of str to float, optional
        Parameter overrides.

    Returns
    -------
    RoverAutopilot
        :class:`ArduPilotRover` or :class:`PX4Rover`.

    Raises
    ------
    ValueError
        For another name, or an unknown or out-of-range parameter.
    """
    for personality in (ArduPilotRover, PX4Rover):
        if name == personality.profile.name:
            return personality(params)
    raise ValueError(f"autopilot must be 'ardupilot' or 'px4', got {name!r}")
