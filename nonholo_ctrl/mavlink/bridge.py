"""The MAVLink bridge: a registered cart law drives a ground rover (ArduPilot GUIDED or PX4 OFFBOARD) over MAVLink 2.

:class:`Bridge` wires four parts, each its own module, and runs the start-up:

- the session (:mod:`nonholo_ctrl.mavlink.session`): the link, the vehicle's HEARTBEAT (filtered on type and
  autopilot, so a GCS's or MAVProxy's is not taken for it; ``target_system`` names the vehicle, without it a link
  on which two vehicles are heard is refused), our heartbeat, and the command protocol: every COMMAND_LONG
  retransmitted every ``command_period`` s with ``confirmation`` incremented, at most ``command_tries`` times, its
  COMMAND_ACK matched by command, source (the vehicle) and target (us), IN_PROGRESS waited out; a mode change or
  arming also counts as done when a HEARTBEAT shows it (a lost ACK costs nothing);
- the pose tracker (:mod:`nonholo_ctrl.mavlink.poses`): :class:`Pose` records, bad poses rejected;
- the drive loop (:mod:`nonholo_ctrl.mavlink.drive_loop`): the law through the closed-loop stepper
  (:meth:`ClosedLoop.step_measured`, the one schedule: measure -> switch -> output -> hold; with ``backend``
  "auto" or "c" the same sample in the law's C, :class:`~nonholo_ctrl.native.step.LawStep`) on the latest pose,
  SET_POSITION_TARGET_LOCAL_NED in the profile's frame and mask (MAV_FRAME_BODY_NED, MAVSDK's
  ``set_velocity_body`` mask), (v, omega) scaled by one factor into the limits in force
  (:func:`nonholo_ctrl.mavlink.safety.saturate`, the curvature kept), and the safe stop;
- the log (:mod:`nonholo_ctrl.mavlink.drive_log`).

Everything that differs between ArduPilot and PX4 is the :class:`~nonholo_ctrl.mavlink.vehicles.VehicleProfile`'s;
the options (defaults, units, help) are :data:`nonholo_ctrl.mavlink.options.BRIDGE_OPTIONS`, which
``nonholo-ctrl drive`` reads too.

Start-up: the vehicle's HEARTBEAT, its speed and turn-rate limits (PARAM_REQUEST_READ; 0, negative, NaN or absurd
count as unknown), LOCAL_POSITION_NED and ATTITUDE at the control rate (MAV_CMD_SET_MESSAGE_INTERVAL), the drive
mode (PX4: after streaming zero setpoints), arming, the first pose, and last the two pose streams seen at more than
half the rate (asked again if not: a COMMAND_ACK does not say which SET_MESSAGE_INTERVAL it answers, see
:meth:`Session.confirm_stream`).

Safety: once the drive mode was asked for, every way out is a safe stop (:meth:`DriveLoop.finish`): zero
setpoints, then HOLD, retried until a HEARTBEAT shows it (for the bridge's own faults only when ``on_exit`` is
"hold"), then a :class:`DriveResult` (goal, signal) or a :class:`BridgeError` whose ``cause`` maps to an exit code
(:data:`nonholo_ctrl.mavlink.safety.EXIT_CODES`). A HEARTBEAT showing the vehicle out of GUIDED / OFFBOARD or
disarmed (a pilot or a failsafe took over) stops the stream at once and commands nothing. A pose that is not
finite, older than the last of its kind or stamped in the future is never given to the law (counted in
``ignored``); a setpoint is never computed from a pose older than ``stale_after``.
"""

from __future__ import annotations

import logging
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from nonholo_ctrl.loop import ClosedLoop
from nonholo_ctrl.mavlink.drive_log import DriveLog
from nonholo_ctrl.mavlink.drive_loop import DriveLoop, DriveResult, Setpoint, final_goal
from nonholo_ctrl.mavlink.link import check_url
from nonholo_ctrl.mavlink.options import BridgeOptions
from nonholo_ctrl.mavlink.poses import Pose, PoseTracker
from nonholo_ctrl.mavlink.safety import SIGNAL_EXIT_BASE, armed, saturate
from nonholo_ctrl.mavlink.session import BridgeError, Ending, Session
from nonholo_ctrl.mavlink.vehicles import profile, px4_velocity
from nonholo_ctrl.protocol import Law

__all__ = ["Bridge", "BridgeError", "DriveLog", "DriveResult", "Pose", "PoseTracker", "Setpoint", "final_goal",
           "px4_velocity", "saturate"]

logger = logging.getLogger(__name__)

#: Position deadband (m) the CLI gives laws that have one: LOCAL_POSITION_NED carries float32 (a resolution of
#: 6e-8 m at 1 m), so a pose on a path point or goal lands up to ~1e-7 m beside it, where theta_d is
#: ill-conditioned (3.4.2) and the law's default 1e-9 m deadband would let the rounding command turn rates of
#: 1000 rad/s (measured on a Reeds-Shepp drive).
WIRE_DEADBAND = 1e-6


class Bridge:
    """Drive a vehicle on the pymavlink connection ``url`` with a registered cart ``law``: a Law instance, or a
    callable ``law(q0)`` returning one, built from the vehicle's first pose (a path planned from where it is).

    Parameters
    ----------
    url : str
        pymavlink connection string, loopback or a serial device (checked by
        :func:`~nonholo_ctrl.mavlink.link.check_url`), e.g. ``"udpin:127.0.0.1:14550"``.
    law : Law or callable
        A registered cart law, or ``law(q0)`` returning one from the first pose q0 = (x, y, theta) in (m, m, rad).
    log_dir : str or Path, optional
        Folder for the :class:`DriveLog`; None (the default): no log.
    signing_key : bytes, optional
        32-byte MAVLink 2 signing key (outgoing signed, unsigned incoming rejected); None: no signing.
    meta : dict, optional
        Extra facts written to ``drive.json`` (shared: a law built at the start adds its parameters).
    sysid : int, default 255
        Our MAVLink system id.
    compid : int, default MAV_COMP_ID_ONBOARD_COMPUTER
        Our MAVLink component id (191).
    clock : callable, default time.monotonic
        ``clock()`` -> seconds: the clock of every deadline and time stamp.
    **options
        The options of :data:`~nonholo_ctrl.mavlink.options.BRIDGE_OPTIONS` by name (``rate``, ``autopilot``,
        ``max_speed``, ...), each defaulting to the table's.

    Raises
    ------
    ValueError
        An option out of its range (named in the message); ``backend="c"`` for a law without a C model.
    TypeError
        ``law`` neither a Law nor a callable, or an unknown option.
    RuntimeError
        ``backend="c"`` without a C compiler (NoCompilerError) or when the law's C step cannot be built.
    """

    def __init__(self, url: str, law: Law | Callable[[np.ndarray], Law], log_dir: str | Path | None = None,
                 signing_key: bytes | None = None, meta: dict | None = None, sysid: int = 255,
                 compid: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER, clock: Callable[[], float] = time.monotonic,
                 **options: Any):
        self.options = BridgeOptions.from_values(**options)
        self.profile = profile(self.options.autopilot)
        check_url(url)
        if not (isinstance(law, Law) or callable(law)):
            raise TypeError(f"law must be a Law or a callable law(q0), got {type(law).__name__}")
        self.meta = {} if meta is None else meta  # shared: a law built at the start adds its parameters
        self.clock = clock
        self.poses = PoseTracker()
        self.log = DriveLog(log_dir)
        self._engaged = False  # a drive mode was asked for: from here every way out is a safe stop
        try:
            self.session = Session(url, self.profile, self.options, self.log, self._on_message, signing_key,
                                   sysid, compid, clock)
        except BaseException:
            self.log.close()
            raise
        try:  # a Law's C step is built here, before anything is sent
            self.drive = DriveLoop(self.session, self.poses, self.log, self.options, self.profile, law, self.meta)
        except BaseException:
            self.close()
            raise

    def _on_message(self, msg: Any, kind: str, now: float) -> None:
        self.drive.on_message(msg, kind, now)

    @property
    def loop(self) -> ClosedLoop:
        """The law's closed-loop stepper (:class:`~nonholo_ctrl.loop.ClosedLoop`)."""
        return self.drive.loop

    # -- public ---------------------------------------------------------------------------------------------
    def request_stop(self, reason: str = "signal", code: int | None = None) -> None:
        """Ask the drive to stop safely (zero setpoints, HOLD) at its next sample; safe from a signal handler.
        ``code``: the exit code (default 128 + the signal number when ``reason`` names a signal, else 0)."""
        if code is None:
            sig = getattr(signal.Signals, reason, None) if reason.startswith("SIG") else None
            code = SIGNAL_EXIT_BASE + int(sig) if sig is not None else 0
        self.session.stop_reason, self.session.stop_code = reason, code
        self.session.stop.set()

    def close(self) -> None:
        """Close the link and the log files."""
        self.session.close()
        self.log.close()

    def run(self) -> DriveResult:
        """Start up, drive to the goal and stop; BridgeError on any failure (after a safe stop once engaged)."""
        try:
            try:
                self.start_up()
            except BridgeError as exc:
                if self._engaged:
                    self.drive.finish(Ending(exc.cause, str(exc), exc.code))
                raise
            self._engaged = True
            return self.drive.run()
        finally:
            self.close()

    def send_command(self, v: float, omega: float) -> Setpoint:
        """Send one setpoint for (v, omega) (:meth:`DriveLoop.send_command`); returns what was sent."""
        return self.drive.send_command(v, omega)

    # -- start-up -------------------------------------------------------------------------------------------
    def start_up(self) -> None:
        """Vehicle heartbeat, limits, message rates, mode, arming; each confirmed, BridgeError on failure."""
        s = self.session
        s.starting = True
        try:
            self._start_up()
        except Ending as end:
            raise BridgeError(end.message, end.cause, end.code) from None
        finally:
            s.starting = False

    def _start_up(self) -> None:
        s, p = self.session, self.profile
        s.find_vehicle()  # before anything is asked: the first heartbeat heard may be the other vehicle's
        params = s.read_params(p.limit_params)
        limits = self.drive.apply_limits(params)
        logger.info("vehicle: system %d component %d", *s.target)
        logger.info("limits: |v| <= %g m/s, |omega| <= %g rad/s (%s = %g, %s = %g)", *limits,
                    p.speed_param, params[p.speed_param], p.turn_rate_param, params[p.turn_rate_param])
        pose_ids = (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mavlink.MAVLINK_MSG_ID_ATTITUDE)
        for msg_id in pose_ids:
            s.stream(msg_id, self.options.rate)  # unanswered: the pose stream decides
        if p.prestream > 0:
            self.drive.stream_zeros(True)  # PX4 takes OFFBOARD only while setpoints stream
            s.pump(p.prestream)
        s.set_mode(p.drive_custom_mode, p.drive_mode)
        since = self.clock()
        s.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, "arming", 1, shown=s.shown_since(since, armed))
        self._engaged = True  # accepted or shown: from here every way out is a safe stop
        s.confirm("arming", since, armed)
        s.wait_for("LOCAL_POSITION_NED and ATTITUDE", lambda: self.poses.fresh, cause="link")
        for msg_id in pose_ids:
            s.confirm_stream(msg_id, self.options.rate)  # an ACK alone cannot tell which message it was for
