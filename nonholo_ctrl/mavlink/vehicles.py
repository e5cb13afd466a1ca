"""The vehicles the bridge drives and the simulated rover plays: an ArduPilot Rover and a PX4 rover profile.

A :class:`VehicleProfile` holds every fact that differs between the two autopilots, so neither the bridge nor the
simulator branches on the autopilot's name: the HEARTBEAT ``autopilot`` value, the modes (HEARTBEAT
``custom_mode``) and how MAV_CMD_DO_SET_MODE encodes them, the mode that obeys setpoints (GUIDED / OFFBOARD) and the
one to stop in (HOLD / AUTO.LOITER), whether setpoints must stream before that mode is accepted, how a (v, omega)
command becomes a SET_POSITION_TARGET_LOCAL_NED (frame, type mask, and PX4's steering by the velocity's direction),
the names of the vehicle's limit parameters and its setpoint timeout.

Sources: ArduPilot ``Rover/mode.h`` (mode numbers, also pymavlink's ROVER_MODE enum, read from there),
``Rover/mode_guided.cpp`` (GUID_TIMEOUT); PX4 ``src/modules/commander/px4_custom_mode.h`` (main mode in bits 16-23
of custom_mode, sub mode in bits 24-31; PX4's numbers are not in the MAVLink dialect, so they are written here and
only here), ``docs/en/flight_modes/offboard.md`` (setpoints at > 2 Hz before OFFBOARD, COM_OF_LOSS_T) and
``src/modules/rover_*`` (RO_SPEED_LIM, RO_YAW_RATE_LIM, RO_YAW_P). Every MAVLink value comes from pymavlink's
``ardupilotmega`` dialect.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["ARDUPILOT", "PROFILES", "PX4", "TYPE_MASK_VELOCITY_YAW_RATE", "VehicleProfile", "profile",
           "px4_custom_mode", "px4_velocity"]

#: SET_POSITION_TARGET_LOCAL_NED type_mask "velocity + yaw rate": position, acceleration and yaw ignored (1479),
#: what MAVSDK's ``set_velocity_body`` sends in MAV_FRAME_BODY_NED.
TYPE_MASK_VELOCITY_YAW_RATE = (
    mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE)


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's HEARTBEAT custom_mode of a mode (px4_custom_mode.h).

    Parameters
    ----------
    main : int
        The main mode (PX4_CUSTOM_MAIN_MODE).
    sub : int, default 0
        The sub mode.

    Returns
    -------
    int
        main in bits 16-23, sub in bits 24-31.
    """
    return (int(main) << 16) | (int(sub) << 24)


def px4_velocity(v: float, omega: float, heading_gain: float) -> tuple[float, float]:
    """(vx, vy) in MAV_FRAME_BODY_NED for PX4, which ignores yaw rate and steers to the velocity's direction:
    the vector is turned by omega / heading_gain (at most a quarter turn) so that PX4's heading loop
    (turn rate = heading_gain x heading error) turns at about omega. Its length is |v|; a reverse v < 0 points
    it backwards, which PX4 answers by turning round, not by reversing (see the README).

    Parameters
    ----------
    v : float
        Forward speed, m/s.
    omega : float
        Turn rate (counter-clockwise positive, the law's), rad/s.
    heading_gain : float
        PX4's heading gain ``RO_YAW_P``, 1/s; 0, negative or not finite: no turn of the vector.

    Returns
    -------
    tuple of float
        (vx, vy) in MAV_FRAME_BODY_NED, m/s.
    """
    if heading_gain > 0 and math.isfinite(heading_gain):
        phi = min(max(omega / heading_gain, -math.pi / 2), math.pi / 2)
    else:
        phi = 0.0
    return v * math.cos(phi), -abs(v) * math.sin(phi)


#: ArduPilot Rover's modes by name (pymavlink's ROVER_MODE enum = Rover/mode.h), e.g. "GUIDED" -> 15.
_ARDUPILOT_MODES = {entry.name.removeprefix("ROVER_MODE_"): value
                    for value, entry in mavlink.enums["ROVER_MODE"].items() if not entry.name.endswith("ENUM_END")}
#: PX4's main modes (px4_custom_mode.h PX4_CUSTOM_MAIN_MODE) and the AUTO sub modes (PX4_CUSTOM_SUB_MODE_AUTO).
_PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED",
                   8: "RATTITUDE"}
_PX4_AUTO_MODES = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND"}
_PX4_MAIN = {name: main for main, name in _PX4_MAIN_MODES.items()}
_PX4_AUTO = {name: sub for sub, name in _PX4_AUTO_MODES.items()}


@dataclass(frozen=True)
class VehicleProfile:
    """One autopilot's facts, for the bridge (what to send, what to expect) and the simulated rover (what to be).

    Parameters
    ----------
    name : str
        The ``--autopilot`` value ("ardupilot", "px4").
    label : str
        For messages ("ArduPilot", "PX4").
    autopilot : int
        HEARTBEAT ``autopilot`` (MAV_AUTOPILOT_*).
    modes : mapping of str to int
        The modes the simulator models, name -> HEARTBEAT custom_mode.
    drive_mode : str
        The mode that obeys setpoints (a key of ``modes``).
    stop_mode : str
        The mode the bridge stops in (a key of ``modes``).
    initial_mode : str
        The mode the simulated rover boots in (a key of ``modes``).
    packed_modes : bool
        True: custom_mode packs (main, sub) as :func:`px4_custom_mode` and DO_SET_MODE carries main in param2,
        sub in param3 (PX4); False: DO_SET_MODE param2 is the custom_mode itself (ArduPilot).
    prestream : float
        Seconds of zero setpoints streamed before the drive mode is asked for (PX4 accepts OFFBOARD only while
        setpoints arrive at > 2 Hz); 0: none.
    steers_by_velocity : bool
        True: the vehicle ignores yaw rate and steers to the velocity's direction (PX4 rovers), so a (v, omega)
        is sent as :func:`px4_velocity` with the heading gain ``heading_gain_param``.
    speed_param : str
        The vehicle's speed limit parameter, m/s.
    turn_rate_param : str
        The vehicle's turn-rate limit parameter, deg/s.
    heading_gain_param : str
        The vehicle's heading-error to turn-rate gain, 1/s.
    lateral_g_param : str or None
        The vehicle's lateral-acceleration limit, g; None when it has none.
    setpoint_timeout_param : str
        How long (s) the vehicle keeps a setpoint (GUID_TIMEOUT) or the drive mode (COM_OF_LOSS_T) without one.
    mission_home_first : bool
        Whether mission item 0 is home (ArduPilot) rather than the first uploaded item (PX4).
    setpoint_frame : int, default MAV_FRAME_BODY_NED
        The frame of the bridge's SET_POSITION_TARGET_LOCAL_NED.
    setpoint_mask : int, default TYPE_MASK_VELOCITY_YAW_RATE
        Its type_mask.
    """

    name: str
    label: str
    autopilot: int
    modes: Mapping[str, int]
    drive_mode: str
    stop_mode: str
    initial_mode: str
    packed_modes: bool
    prestream: float
    steers_by_velocity: bool
    speed_param: str
    turn_rate_param: str
    heading_gain_param: str
    lateral_g_param: str | None
    setpoint_timeout_param: str
    mission_home_first: bool
    setpoint_frame: int = mavlink.MAV_FRAME_BODY_NED
    setpoint_mask: int = TYPE_MASK_VELOCITY_YAW_RATE

    @property
    def drive_custom_mode(self) -> int:
        """HEARTBEAT custom_mode of the drive mode."""
        return self.modes[self.drive_mode]

    @property
    def stop_custom_mode(self) -> int:
        """HEARTBEAT custom_mode of the stop mode."""
        return self.modes[self.stop_mode]

    @property
    def limit_params(self) -> tuple[str, ...]:
        """The parameters the bridge reads: the speed and turn-rate limits, and the heading gain when it
        steers by the velocity's direction."""
        gain = (self.heading_gain_param,) if self.steers_by_velocity else ()
        return (self.speed_param, self.turn_rate_param, *gain)

    def set_mode_params(self, custom_mode: int) -> tuple[int, int]:
        """(param2, param3) of the MAV_CMD_DO_SET_MODE that asks for ``custom_mode``.

        Parameters
        ----------
        custom_mode : int
            A HEARTBEAT custom_mode.

        Returns
        -------
        tuple of int
            (custom or main mode, sub mode).
        """
        if self.packed_modes:
            return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        return int(custom_mode), 0

    def custom_mode_of(self, param2: float, param3: float) -> int:
        """The HEARTBEAT custom_mode a MAV_CMD_DO_SET_MODE's (param2, param3) asks for (the inverse of
        :meth:`set_mode_params`; PX4's sub mode counts only for AUTO, as commander reads it).

        Parameters
        ----------
        param2 : float
            Custom mode (ArduPilot) or main mode (PX4).
        param3 : float
            Sub mode (PX4).

        Returns
        -------
        int
            The custom_mode.
        """
        if not self.packed_modes:
            return int(param2)
        main = int(param2)
        return px4_custom_mode(main, int(param3) if main == _PX4_MAIN["AUTO"] else 0)

    def mode_name(self, custom_mode: int) -> str:
        """The name of a HEARTBEAT custom_mode ("MANUAL", "AUTO.LOITER"), or "custom_mode N" when unknown.

        Parameters
        ----------
        custom_mode : int
            The HEARTBEAT's ``custom_mode``.

        Returns
        -------
        str
            The mode's name.
        """
        if self.packed_modes:
            main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
            name = _PX4_MAIN_MODES.get(main)
            if name == "AUTO" and sub in _PX4_AUTO_MODES:
                return f"AUTO.{_PX4_AUTO_MODES[sub]}"
            return name or f"custom_mode {custom_mode}"
        for name, value in _ARDUPILOT_MODES.items():
            if value == custom_mode:
                return name
        return f"custom_mode {custom_mode}"

    def encode(self, v: float, omega: float, heading_gain: float) -> tuple[float, float, float]:
        """(vx, vy, yaw_rate) of the SET_POSITION_TARGET_LOCAL_NED commanding (v, omega) in ``setpoint_frame``:
        (v, 0, -omega) (MAVLink's yaw rate is clockwise), or PX4's :func:`px4_velocity` (the yaw rate, ignored by
        PX4 rovers, is sent for the record).

        Parameters
        ----------
        v : float
            Forward speed, m/s.
        omega : float
            Turn rate (counter-clockwise positive), rad/s.
        heading_gain : float
            The vehicle's heading gain, 1/s (used when it steers by the velocity's direction).

        Returns
        -------
        tuple of float
            (vx, vy, yaw_rate) in (m/s, m/s, rad/s).
        """
        if self.steers_by_velocity:
            vx, vy = px4_velocity(v, omega, heading_gain)
            return vx, vy, -omega
        return v, 0.0, -omega


ARDUPILOT = VehicleProfile(
    name="ardupilot", label="ArduPilot", autopilot=mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
    modes=MappingProxyType({name: _ARDUPILOT_MODES[name] for name in ("MANUAL", "HOLD", "GUIDED")}),
    drive_mode="GUIDED", stop_mode="HOLD", initial_mode="MANUAL", packed_modes=False, prestream=0.0,
    steers_by_velocity=False, speed_param="WP_SPEED", turn_rate_param="ATC_STR_RAT_MAX",
    heading_gain_param="ATC_STR_ANG_P", lateral_g_param="ATC_TURN_MAX_G", setpoint_timeout_param="GUID_TIMEOUT",
    mission_home_first=True)
"""ArduPilot Rover: GUIDED to drive, HOLD to stop; body-frame velocity + yaw rate (Rover/GCS_MAVLink_Rover.cpp)."""

PX4 = VehicleProfile(
    name="px4", label="PX4", autopilot=mavlink.MAV_AUTOPILOT_PX4,
    modes=MappingProxyType({"MANUAL": px4_custom_mode(_PX4_MAIN["MANUAL"]),
                            "POSCTL": px4_custom_mode(_PX4_MAIN["POSCTL"]),
                            "HOLD": px4_custom_mode(_PX4_MAIN["AUTO"], _PX4_AUTO["LOITER"]),
                            "OFFBOARD": px4_custom_mode(_PX4_MAIN["OFFBOARD"])}),
    drive_mode="OFFBOARD", stop_mode="HOLD", initial_mode="MANUAL", packed_modes=True, prestream=0.5,
    steers_by_velocity=True, speed_param="RO_SPEED_LIM", turn_rate_param="RO_YAW_RATE_LIM",
    heading_gain_param="RO_YAW_P", lateral_g_param=None, setpoint_timeout_param="COM_OF_LOSS_T",
    mission_home_first=False)
"""PX4 rover: OFFBOARD to drive (after 0.5 s of streamed setpoints), Hold (AUTO.LOITER) to stop."""

#: The profiles by ``--autopilot`` name.
PROFILES: Mapping[str, VehicleProfile] = MappingProxyType({p.name: p for p in (ARDUPILOT, PX4)})


def profile(name: str) -> VehicleProfile:
    """The profile of ``--autopilot`` ``name`` (ValueError naming the choices for another).

    Parameters
    ----------
    name : str
        "ardupilot" or "px4".

    Returns
    -------
    VehicleProfile
        Its profile.
    """
    if name not in PROFILES:
        raise ValueError(f"autopilot must be one of {list(PROFILES)}, got {name!r}")
    return PROFILES[name]
