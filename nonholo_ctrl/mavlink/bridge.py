"""The MAVLink bridge: a registered cart law drives a ground rover (ArduPilot GUIDED or PX4 OFFBOARD) over MAVLink 2.

:class:`Bridge` connects, waits for the vehicle's HEARTBEAT (filtered on type and autopilot, so a GCS's or
MAVProxy's is not taken for it; ``target_system`` names the vehicle, without it a link on which two vehicles are
heard is refused), reads the vehicle's speed and turn-rate limits (PARAM_REQUEST_READ; 0, negative, NaN or absurd
count as unknown), asks for LOCAL_POSITION_NED and ATTITUDE at the control rate (MAV_CMD_SET_MESSAGE_INTERVAL),
switches to GUIDED (PX4: streams zero setpoints first, then OFFBOARD) and arms. Every COMMAND_LONG follows the
command protocol: retransmitted every ``command_period`` s with ``confirmation`` incremented, at most
``command_tries`` times, its COMMAND_ACK matched by command, source (the vehicle) and target (us), IN_PROGRESS
waited out; a mode change or arming also counts as done when a HEARTBEAT shows it (a lost ACK costs nothing).
Then it samples the law through the closed-loop stepper (:meth:`ClosedLoop.step_measured`, the one schedule:
measure -> switch -> output -> hold) on the latest pose and streams SET_POSITION_TARGET_LOCAL_NED in
MAV_FRAME_BODY_NED with MAVSDK's ``set_velocity_body`` mask (1479), vx = v, vy = 0, yaw_rate = -omega (frames
conversion in :mod:`nonholo_ctrl.mavlink.frames`), (v, omega) scaled by one factor into the limits in force
(:func:`nonholo_ctrl.mavlink.safety.saturate`, the curvature kept).

Timing: a sample runs as soon as a new pose (a LOCAL_POSITION_NED and an ATTITUDE newer than the last used) has
arrived, at most one per half period; it is sample i = round((time_boot_ms - time_boot_ms of the first pose) x
rate) of the schedule t_i = i / rate, so a time-varying law (the path follower's hold times) keeps the vehicle's
time even when a pose is late or lost. When no new pose has come 1.5 periods after the last sample, the last
setpoint is sent again (the stream keeps its rate) as long as the pose is younger than the staleness limit.

Safety: once the vehicle is in GUIDED / OFFBOARD, every way out is a safe stop (:meth:`Bridge._finish`): zero
setpoints, then HOLD, retried until a HEARTBEAT shows it (for the bridge's own faults only when ``on_exit`` is
"hold"), then a :class:`DriveResult` (goal, signal) or a :class:`BridgeError` whose ``cause`` maps to an exit code
(:data:`nonholo_ctrl.mavlink.safety.EXIT_CODES`). A HEARTBEAT showing the vehicle out of GUIDED / OFFBOARD or
disarmed (a pilot or a failsafe took over) stops the stream at once and commands nothing. A pose that is not
finite, older than the last of its kind or stamped in the future is never given to the law (counted in
``ignored``); a setpoint is never computed from a pose older than ``stale_after``.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import signal
import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from nonholo_ctrl.geometry import wrap_angle
from nonholo_ctrl.loop import ClosedLoop
from nonholo_ctrl.mavlink import autopilot as ap
from nonholo_ctrl.mavlink import frames
from nonholo_ctrl.mavlink.link import DatagramReader, check_url, mavutil
from nonholo_ctrl.mavlink.safety import (
    DEFAULT_MAX_SPEED,
    DEFAULT_MAX_TURN_RATE,
    SIGNAL_EXIT_BASE,
    OtherCommander,
    PoseTracker,
    armed,
    exit_code,
    limits_in_force,
    mode_name,
    saturate,
)
from nonholo_ctrl.protocol import Law
from nonholo_ctrl.registry import plant_for, spec_of

__all__ = ["Bridge", "BridgeError", "DriveLog", "DriveResult", "PoseTracker", "final_goal", "px4_velocity",
           "saturate"]

logger = logging.getLogger(__name__)

MAV_TYPE_GCS = 6
MAV_TYPE_GROUND_ROVER = 10
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_COMP_ID_ONBOARD_COMPUTER = 191
MAV_STATE_ACTIVE = 4
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
CMD_DO_SET_MODE = 176
CMD_COMPONENT_ARM_DISARM = 400
CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
#: MAV_RESULT names, for messages.
RESULTS = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
           5: "IN_PROGRESS", 6: "CANCELLED"}
AUTOPILOTS = {"ardupilot": ap.MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": ap.MAV_AUTOPILOT_PX4}
#: (mode to drive in, mode to stop in) as DO_SET_MODE (param2 custom / main mode, param3 sub mode).
MODES = {"ardupilot": ((ap.ARDUPILOT_MODES["GUIDED"], 0), (ap.ARDUPILOT_MODES["HOLD"], 0)),
         "px4": ((6, 0), (4, 3))}
#: Parameters read from the vehicle: (speed limit in m/s, turn-rate limit in deg/s, heading gain in 1/s or None).
LIMIT_PARAMS = {"ardupilot": ("WP_SPEED", "ATC_STR_RAT_MAX", None),
                "px4": ("RO_SPEED_LIM", "RO_YAW_RATE_LIM", "RO_YAW_P")}
#: Position deadband (m) the CLI gives laws that have one: LOCAL_POSITION_NED carries float32 (a resolution of
#: 6e-8 m at 1 m), so a pose on a path point or goal lands up to ~1e-7 m beside it, where theta_d is
#: ill-conditioned (3.4.2) and the law's default 1e-9 m deadband would let the rounding command turn rates of
#: 1000 rad/s (measured on a Reeds-Shepp drive).
WIRE_DEADBAND = 1e-6
#: Seconds of zero setpoints streamed before PX4 is asked for OFFBOARD (it wants > 2 Hz first).
PX4_PRESTREAM = 0.5
#: Seconds the bridge listens after the first vehicle HEARTBEAT for others before it commands anything (vehicles
#: heartbeat at 1 Hz), when no ``target_system`` names the vehicle.
DISCOVERY_WINDOW = 1.5
ON_EXIT = ("hold", "none")
_COUNT_WORDS = {2: "two", 3: "three", 4: "four", 5: "five"}


class BridgeError(RuntimeError):
    """A drive that could not start or had to stop: the message says why (the CLI's one line), ``cause`` is a key
    of :data:`nonholo_ctrl.mavlink.safety.EXIT_CODES` and ``code`` its exit code.

    Parameters
    ----------
    message : str
        Why, in one line.
    cause : str, default "vehicle"
        A key of :data:`~nonholo_ctrl.mavlink.safety.EXIT_CODES`.
    code : int, optional
        The exit code; None (the default): ``exit_code(cause)``.
    """

    def __init__(self, message: str, cause: str = "vehicle", code: int | None = None):
        super().__init__(message)
        self.cause = cause
        self.code = exit_code(cause) if code is None else code


@dataclass
class DriveResult:
    """How a drive ended: ``reason`` ("goal", a signal's name), samples run, the last pose and its errors to the
    goal, what was ignored, the exit code (0 at the goal, 128 + the signal number) and whether HOLD was shown.

    Parameters
    ----------
    reason : str
        "goal", or the name of the signal that stopped the drive (e.g. "SIGINT").
    samples : int
        Samples of the law run.
    pose : ndarray, shape (3,)
        The last pose (x, y, theta), (m, m, rad).
    position_error : float
        Distance of the last pose to the goal, m.
    heading_error : float
        Heading error of the last pose to the goal's, rad (wrapped).
    ignored : dict of str to int, default {}
        Messages ignored, per reason (foreign heartbeats, stale or non-finite poses, ...).
    code : int, default 0
        The exit code: 0 at the goal, 128 + the signal number after a signal.
    hold : bool, default True
        Whether a HEARTBEAT showed HOLD at the end.
    """

    reason: str
    samples: int
    pose: np.ndarray
    position_error: float
    heading_error: float
    ignored: dict[str, int] = field(default_factory=dict)
    code: int = 0
    hold: bool = True


def final_goal(law: Law) -> np.ndarray:
    """Where a law ends: the last path point of a path follower, else its goal (ValueError if it has neither).

    Parameters
    ----------
    law : Law
        A cart law with ``points`` (a path follower) or ``goal``.

    Returns
    -------
    ndarray, shape (3,)
        A copy of the final pose (x, y, theta), (m, m, rad).
    """
    points = getattr(law, "points", None)
    if points is not None:
        return np.asarray(points, dtype=float)[-1].copy()
    goal = getattr(law, "goal", None)
    if goal is None:
        raise ValueError(f"law {type(law).__name__} has no goal or path end: the bridge cannot tell when to stop")
    return np.asarray(goal, dtype=float).copy()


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
    ok = heading_gain > 0 and math.isfinite(heading_gain)
    phi = float(np.clip(omega / heading_gain, -np.pi / 2, np.pi / 2)) if ok else 0.0
    return v * math.cos(phi), -abs(v) * math.sin(phi)


class _Ending(Exception):
    """Internal: the drive loop ends for ``cause`` with ``message`` (a signal: ``code`` set)."""

    def __init__(self, cause: str, message: str, code: int | None = None):
        super().__init__(message)
        self.cause, self.message = cause, message
        self.code = exit_code(cause) if code is None else code


class DriveLog:
    """``poses.csv`` (every pose message received), ``setpoints.csv`` (every sample and what was sent),
    ``drive.tlog`` (every MAVLink message in and out, MAVProxy's format: 8-byte big-endian microseconds, then the
    packet) and ``drive.json`` (the law, its parameters, the rate and the limits) in a folder; or nothing.

    Parameters
    ----------
    folder : str or Path or None
        The folder (created if missing); None: log nothing.
    """

    POSE_FIELDS = ("wall_s", "kind", "time_boot_ms", "north", "east", "yaw", "accepted")
    SETPOINT_FIELDS = ("wall_s", "sample", "t", "pose_time_boot_ms", "pose_age_s", "x", "y", "theta", "x_law",
                       "y_law", "theta_law", "v_law",
                       "omega_law", "v", "omega", "vx", "vy", "yaw_rate")

    def __init__(self, folder: str | Path | None):
        self.folder = None if folder is None else Path(folder)
        self._files: list[IO] = []
        self.poses = self.setpoints = None
        self._tlog = None
        if self.folder is not None:
            self.folder.mkdir(parents=True, exist_ok=True)
            self.poses = self._writer("poses.csv", self.POSE_FIELDS)
            self.setpoints = self._writer("setpoints.csv", self.SETPOINT_FIELDS)
            self._tlog = (self.folder / "drive.tlog").open("wb")
            self._files.append(self._tlog)

    def _writer(self, name: str, header: tuple[str, ...]):
        fh = (self.folder / name).open("w", newline="")  # type: ignore[operator]  # called with a folder only
        self._files.append(fh)
        writer = csv.writer(fh)
        writer.writerow(header)
        return writer

    def meta(self, data: dict) -> None:
        """Write ``drive.json``."""
        if self.folder is not None:
            (self.folder / "drive.json").write_text(json.dumps(data, indent=1) + "\n")

    def raw(self, msg: Any) -> None:
        """One packet into the tlog, stamped with the wall clock (as MAVProxy does)."""
        if self._tlog is not None and msg.get_type() != "BAD_DATA":
            self._tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + msg.get_msgbuf())

    def pose(self, now: float, msg: Any, accepted: bool) -> None:
        """One received pose message."""
        if self.poses is not None:
            if msg.get_type() == "LOCAL_POSITION_NED":
                row = (msg.x, msg.y, "")
            else:
                row = ("", "", msg.yaw)
            self.poses.writerow((f"{now:.6f}", msg.get_type(), msg.time_boot_ms, *row, int(accepted)))

    def setpoint(self, row: tuple) -> None:
        """One sample."""
        if self.setpoints is not None:
            self.setpoints.writerow(row)

    def close(self) -> None:
        """Flush and close every file."""
        for fh in self._files:
            fh.close()
        self._files.clear()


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
    rate : float, default 50.0
        Control rate, Hz (the law is sampled with dt = 1 / rate); > 0.
    autopilot : {"ardupilot", "px4"}, default "ardupilot"
        The vehicle's autopilot: GUIDED (ArduPilot) or OFFBOARD (PX4).
    max_speed : float, default DEFAULT_MAX_SPEED
        Speed limit applied on top of the vehicle's, m/s, and the limit in force when the vehicle's is unknown
        (:data:`~nonholo_ctrl.mavlink.safety.DEFAULT_MAX_SPEED`); > 0.
    max_turn_rate : float, default DEFAULT_MAX_TURN_RATE
        Turn-rate limit, rad/s, as ``max_speed``
        (:data:`~nonholo_ctrl.mavlink.safety.DEFAULT_MAX_TURN_RATE`); > 0.
    position_tolerance : float, default 0.02
        The goal counts as reached within this distance, m, and ``heading_tolerance``; > 0.
    heading_tolerance : float, default 0.02
        Heading tolerance at the goal, rad; > 0.
    stale_after : float, default 0.5
        The oldest pose a setpoint may be computed from, s; > 0.
    heartbeat_timeout : float, default 3.0
        Vehicle silence that ends the drive, s; > 0.
    timeout : float, default 10.0
        Limit of each start-up step (heartbeat, parameters, a confirming HEARTBEAT), s; > 0.
    max_duration : float, default 600.0
        The drive ends (as a failure) if the goal is not reached by then, s; > 0.
    command_period : float, default 1.0
        COMMAND_LONG retransmission period, s; > 0.
    command_tries : int, default 5
        The most times a COMMAND_LONG is sent, 1..20.
    on_exit : {"hold", "none"}, default "hold"
        After the bridge's own faults: HOLD, or zero setpoints only.
    target_system : int, optional
        The vehicle's system id, 1..255; None (the default): the only vehicle heard.
    target_component : int, optional
        The vehicle's component id, 1..255; None (the default): 1.
    exclusive : bool, default False
        Stop safely when someone else commands the vehicle (else warn once).
    log_dir : str or Path, optional
        Folder for the :class:`DriveLog`; None (the default): no log.
    signing_key : bytes, optional
        32-byte MAVLink 2 signing key (outgoing signed, unsigned incoming rejected); None: no signing.
    meta : dict, optional
        Extra facts written to ``drive.json`` (shared: a law built at the start adds its parameters).
    predict : bool, default False
        Sample the law on the pose predicted one period ahead (the unicycle's exact step under the last command
        sent) instead of the measured one, compensating the one-period delay of a vehicle that reads a setpoint
        at its next loop tick after the pose it answers (as our simulator and ArduPilot's 50 Hz loop do).
    sysid : int, default 255
        Our MAVLink system id.
    compid : int, default MAV_COMP_ID_ONBOARD_COMPUTER
        Our MAVLink component id (191).
    clock : callable, default time.monotonic
        ``clock()`` -> seconds: the clock of every deadline and time stamp.

    Raises
    ------
    ValueError
        An argument out of its range (named in the message).
    TypeError
        ``law`` neither a Law nor a callable.
    """

    def __init__(self, url: str, law: Law | Callable[[np.ndarray], Law], rate: float = 50.0,
                 autopilot: str = "ardupilot",
                 max_speed: float = DEFAULT_MAX_SPEED, max_turn_rate: float = DEFAULT_MAX_TURN_RATE,
                 position_tolerance: float = 0.02, heading_tolerance: float = 0.02, stale_after: float = 0.5,
                 heartbeat_timeout: float = 3.0, timeout: float = 10.0, max_duration: float = 600.0,
                 command_period: float = 1.0, command_tries: int = 5, on_exit: str = "hold",
                 target_system: int | None = None, target_component: int | None = None, exclusive: bool = False,
                 log_dir: str | Path | None = None, signing_key: bytes | None = None, meta: dict | None = None,
                 predict: bool = False,
                 sysid: int = 255, compid: int = MAV_COMP_ID_ONBOARD_COMPUTER,
                 clock: Callable[[], float] = time.monotonic):
        if autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be one of {list(AUTOPILOTS)}, got {autopilot!r}")
        for name, value in (("rate", rate), ("position_tolerance", position_tolerance),
                            ("heading_tolerance", heading_tolerance), ("stale_after", stale_after),
                            ("heartbeat_timeout", heartbeat_timeout), ("timeout", timeout),
                            ("max_duration", max_duration), ("command_period", command_period),
                            ("max_speed", max_speed), ("max_turn_rate", max_turn_rate)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if not (isinstance(command_tries, int) and 1 <= command_tries <= 20):
            raise ValueError(f"command_tries must be an integer in 1..20, got {command_tries!r}")
        if on_exit not in ON_EXIT:
            raise ValueError(f"on_exit must be one of {list(ON_EXIT)}, got {on_exit!r}")
        # the loop variable of the checks above, reused for the (optional) ids
        for name, value in (("target_system", target_system),  # type: ignore[assignment]
                            ("target_component", target_component)):
            if value is not None and not (isinstance(value, int) and 1 <= value <= 255):
                raise ValueError(f"{name} must be an integer in 1..255, got {value!r}")
        check_url(url)
        self.rate, self.dt = float(rate), 1.0 / float(rate)
        if isinstance(law, Law):
            self._set_law(law)
            self._make_law: Callable[[np.ndarray], Law] = lambda q0: law
        elif callable(law):
            self.law: Law | None = None
            self._make_law = law
        else:
            raise TypeError(f"law must be a Law or a callable law(q0), got {type(law).__name__}")
        self.autopilot = autopilot
        self.user_limits = (float(max_speed), float(max_turn_rate))
        self.limits = self.user_limits
        self.heading_gain = 0.0
        self.position_tolerance, self.heading_tolerance = float(position_tolerance), float(heading_tolerance)
        self.stale_after, self.heartbeat_timeout = float(stale_after), float(heartbeat_timeout)
        self.timeout, self.max_duration = float(timeout), float(max_duration)
        self.command_period, self.command_tries = float(command_period), command_tries
        self.on_exit, self.exclusive = on_exit, bool(exclusive)
        self.wanted = (target_system, target_component)
        self.sysid, self.compid = sysid, compid
        self.clock = clock
        self.predict = bool(predict)
        self._sent = np.zeros(2)
        self._ms0: int | None = None  # time_boot_ms of the first sample's pose: sample 0 of the schedule
        self._last: np.ndarray | None = None
        self.meta = {} if meta is None else meta  # shared: a law built at the start adds its parameters
        self.poses = PoseTracker()
        # (system, component) of the vehicle and (arrival, message) of its latest HEARTBEAT: None until the first
        # HEARTBEAT, typed as set because every reader runs after start-up has waited for it (or checks for None)
        self.target: tuple[int, int] = None  # type: ignore[assignment]
        self.vehicle_heartbeat: tuple[float, Any] = None  # type: ignore[assignment]
        self.vehicles: dict[int, float] = {}  # system id -> when its rover HEARTBEAT was first heard
        self.ignored = {"foreign_heartbeat": 0, "foreign": 0}
        self.other = OtherCommander()
        self.warnings: list[str] = []
        self.sent_setpoints = 0
        self.resent = 0
        #: COMMAND_LONG sent: (time, command, confirmation), on ``clock``
        self.commands_sent: list[tuple[float, int, int]] = []
        #: (arrival of the pose's last message, setpoint sent) per sample, on ``clock``: the benchmark's latency
        self.timing: deque[tuple[float, float]] = deque(maxlen=1_000_000)
        #: when each setpoint (samples, repeats, zeros) was sent, on ``clock``: the stream's period jitter
        self.send_times: deque[float] = deque(maxlen=1_000_000)
        self._stop = threading.Event()
        self._starting = False
        self._engaged = False  # a drive mode was asked for: from here every way out is a safe stop
        self._stop_reason = ""
        self._stop_code = 0
        self._next_heartbeat = -math.inf
        self._stream_zero = False
        self._next_zero = -math.inf
        self._acks: list = []
        self._params: dict[str, float] = {}
        self._arrivals: dict[int, deque[float]] = {MSG_LOCAL_POSITION_NED: deque(maxlen=256),
                                                   MSG_ATTITUDE: deque(maxlen=256)}
        self.log = DriveLog(log_dir)
        try:
            mu = mavutil()
            self._mavlink = mu.mavlink
            self.link = mu.mavlink_connection(url, source_system=sysid, source_component=compid)
        except BaseException:
            self.log.close()
            raise
        if signing_key is not None:
            key = bytes(signing_key)
            if len(key) != 32:
                self.close()
                raise ValueError(f"signing_key must be 32 bytes, got {len(key)}")
            self.link.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)
        self.signing = signing_key is not None
        self.reader = DatagramReader(self.link)
        self.link.mav.set_send_callback(self.log.raw)

    def _set_law(self, law: Law) -> None:
        self.law = law
        self.spec = spec_of(law)
        self.plant = plant_for(law, "unicycle")  # the model of what is measured; the vehicle is the plant
        self.goal = final_goal(law)
        self.loop = ClosedLoop(self.plant, law, self.dt)

    # -- public ---------------------------------------------------------------------------------------------
    def request_stop(self, reason: str = "signal", code: int | None = None) -> None:
        """Ask the drive to stop safely (zero setpoints, HOLD) at its next sample; safe from a signal handler.
        ``code``: the exit code (default 128 + the signal number when ``reason`` names a signal, else 0)."""
        if code is None:
            sig = getattr(signal.Signals, reason, None) if reason.startswith("SIG") else None
            code = SIGNAL_EXIT_BASE + int(sig) if sig is not None else 0
        self._stop_reason, self._stop_code = reason, code
        self._stop.set()

    def close(self) -> None:
        """Close the link and the log files."""
        try:
            self.link.close()
        except OSError:
            pass
        self.log.close()

    def run(self) -> DriveResult:
        """Start up, drive to the goal and stop; BridgeError on any failure (after a safe stop once engaged)."""
        try:
            try:
                self.start_up()
            except BridgeError as exc:
                if self._engaged:
                    self._finish(_Ending(exc.cause, str(exc), exc.code))
                raise
            return self.drive()
        finally:
            self.close()

    def send_command(self, v: float, omega: float) -> tuple[float, float, float]:
        """Send one SET_POSITION_TARGET_LOCAL_NED for (v, omega), scaled into the limits in force (ValueError, and
        nothing sent, when not finite); returns (vx, vy, yaw_rate)."""
        v, omega = saturate(v, omega, *self.limits)
        if self.autopilot == "px4":
            vx, vy = px4_velocity(v, omega, self.heading_gain)
            yaw_rate = float(frames.yaw_rate_from_omega(omega))  # ignored by PX4 rovers, sent for the record
        else:
            vx, vy, yaw_rate = frames.body_setpoint_from_command(v, omega)
        sysid, compid = self.target or (1, 1)
        now = self.clock()
        ms = round(now * 1000.0) & 0xFFFFFFFF
        self.link.mav.set_position_target_local_ned_send(
            ms, sysid, compid, frames.MAV_FRAME_BODY_NED, frames.TYPE_MASK_VELOCITY_YAW_RATE,
            0.0, 0.0, 0.0, vx, vy, 0.0, 0.0, 0.0, 0.0, 0.0, yaw_rate)
        self.other.sending(now, v, omega)
        self.sent_setpoints += 1
        self.send_times.append(now)
        return vx, vy, yaw_rate

    # -- receiving ------------------------------------------------------------------------------------------
    def _is_vehicle(self, msg) -> bool:
        if msg.type != MAV_TYPE_GROUND_ROVER or msg.autopilot != AUTOPILOTS[self.autopilot]:
            return False
        system, component = self.wanted
        if system is not None and msg.get_srcSystem() != system:
            return False
        return msg.get_srcComponent() == (1 if component is None else component)

    def _from_vehicle(self, msg) -> bool:
        return self.target is not None and (msg.get_srcSystem(), msg.get_srcComponent()) == self.target

    def _pump(self, wait: float = 0.0) -> None:
        """Handle every message waiting (blocking up to ``wait`` s for the first), and the background duties."""
        deadline = self.clock() + wait
        while True:
            self._background()
            msgs = self.reader.read()
            if msgs is None:
                remaining = deadline - self.clock()
                if remaining <= 0:
                    return
                self.link.select(min(remaining, 0.005))
                continue
            now = self.clock()
            for msg in msgs:
                self.log.raw(msg)
                self._handle(msg, now)

    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if self._is_vehicle(msg):
                self.vehicles.setdefault(msg.get_srcSystem(), now)
                if self.target is None:
                    self.target = (msg.get_srcSystem(), msg.get_srcComponent())
                if (msg.get_srcSystem(), msg.get_srcComponent()) == self.target:
                    self.vehicle_heartbeat = (now, msg)
            else:
                self.ignored["foreign_heartbeat"] += 1
            return
        if not self._from_vehicle(msg):
            self.ignored["foreign"] += 1
            return
        if kind in ("LOCAL_POSITION_NED", "ATTITUDE"):
            self._arrivals[msg.get_msgId()].append(now)
            accepted = self.poses.add(msg, now)
            self.log.pose(now, msg, accepted)
            if accepted and kind == "LOCAL_POSITION_NED" and not self._starting:
                self._watch(self.other.motion(self.poses.velocity, now))
        elif kind == "POSITION_TARGET_LOCAL_NED":
            if not self._starting:
                self._watch(self.other.target(msg, now))
        elif kind == "COMMAND_ACK":
            self._acks.append(msg)
        elif kind == "PARAM_VALUE":
            self._params[msg.param_id] = float(msg.param_value)
        elif kind == "STATUSTEXT":
            logger.info("vehicle: %s", msg.text)

    def _watch(self, report: str | None) -> None:
        if report is None:
            return
        logger.warning("warning: %s", report)
        self.warnings.append(report)
        if self.exclusive:
            self._other_report: str | None = report

    def _background(self) -> None:
        now = self.clock()
        if now >= self._next_heartbeat:
            self.link.mav.heartbeat_send(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE)
            self._next_heartbeat = now + 1.0
        if self._stream_zero and now >= self._next_zero:
            self.send_command(0.0, 0.0)
            self._next_zero = now + self.dt

    def _wait_for(self, what: str, ready: Callable[[], object], timeout: float | None = None,
                  cause: str = "vehicle"):
        """Pump until ``ready()`` returns something truthy; BridgeError after ``timeout`` (default self.timeout)."""
        limit = self.timeout if timeout is None else timeout
        end = self.clock() + limit
        while True:
            if self._starting and self._stop.is_set():
                raise _Ending("signal", f"stopped ({self._stop_reason or 'signal'}) during start-up, waiting for "
                              f"{what}", self._stop_code)
            found = ready()
            if found:
                return found
            if self.clock() >= end:
                raise BridgeError(f"no {what} within {limit:g} s{self._signing_hint()}", cause)
            self._pump(0.01)

    def _signing_hint(self) -> str:
        signing = getattr(self.link.mav, "signing", None)
        bad = getattr(signing, "badsig_count", 0) if self.signing else 0
        return f" ({bad} packets signed with another key: not the vehicle's key)" if bad else ""

    # -- commands -------------------------------------------------------------------------------------------
    def _matching_ack(self, command: int):
        for ack in self._acks:
            to_system, to_component = getattr(ack, "target_system", 0), getattr(ack, "target_component", 0)
            if ack.command == command and to_system in (0, self.sysid) and to_component in (0, self.compid):
                self._acks.remove(ack)
                return ack
        return None

    def _command(self, command: int, what: str, *params: float, shown: Callable[[], bool] | None = None,
                 required: bool = True) -> bool:
        """COMMAND_LONG by the command protocol: sent up to ``command_tries`` times ``command_period`` apart with
        ``confirmation`` 0, 1, ...; done at an ACCEPTED COMMAND_ACK (IN_PROGRESS: wait on, up to ``timeout``) or
        when ``shown()`` (a HEARTBEAT shows the effect). BridgeError naming the MAV_RESULT on a refusal; on
        silence BridgeError when ``required``, else False."""
        p = [*params, 0, 0, 0, 0, 0, 0, 0][:7]
        self._acks = [a for a in self._acks if a.command != command]
        for confirmation in range(self.command_tries):
            self.link.mav.command_long_send(*self.target, command, confirmation, *p)
            self.commands_sent.append((self.clock(), command, confirmation))
            end = self.clock() + self.command_period
            while True:
                if self._starting and self._stop.is_set():
                    raise _Ending("signal", f"stopped ({self._stop_reason or 'signal'}) during start-up, waiting "
                                  f"for {what}", self._stop_code)
                ack = self._matching_ack(command)
                if ack is not None and ack.result == MAV_RESULT_IN_PROGRESS:
                    logger.info("%s in progress (%s %%)", what, getattr(ack, "progress", 0))
                    end = max(end, self.clock() + self.timeout)
                elif ack is not None and ack.result == MAV_RESULT_ACCEPTED:
                    return True
                elif ack is not None:
                    raise BridgeError(f"vehicle refused {what}: MAV_RESULT {ack.result} "
                                      f"({RESULTS.get(ack.result, 'unknown')})", "refused")
                if shown is not None and shown():
                    return True
                if self.clock() >= end:
                    break
                self._pump(0.005)
        if required:
            raise BridgeError(f"no COMMAND_ACK for {what} after {self.command_tries} tries "
                              f"{self.command_period:g} s apart{self._signing_hint()}", "vehicle")
        logger.warning("no COMMAND_ACK for %s after %d tries", what, self.command_tries)
        return False

    def _streaming(self, msg_id: int, span: float = 0.5) -> bool:
        """True when message ``msg_id`` arrived at >= 80 % of the control rate over the last ``span`` s (the
        SET_MESSAGE_INTERVAL took effect, whatever happened to its ACK)."""
        now, times = self.clock(), self._arrivals[msg_id]
        return sum(1 for t in times if t > now - span) >= max(3.0, 0.8 * self.rate * span)

    def _mode_value(self, which: int) -> int:
        """HEARTBEAT custom_mode of the drive mode (0) or the stop mode (1)."""
        mode, sub = MODES[self.autopilot][which]
        return mode if self.autopilot == "ardupilot" else ap.px4_custom_mode(mode, sub)

    @property
    def _drive_mode(self) -> int:
        return self._mode_value(0)

    def _shown_since(self, since: float, holds: Callable[[object], bool]) -> Callable[[], bool]:
        return lambda: self.vehicle_heartbeat[0] > since and holds(self.vehicle_heartbeat[1])

    def _confirm(self, what: str, since: float, holds: Callable[[object], bool]) -> None:
        """Wait (``timeout``) for a HEARTBEAT after ``since`` that shows ``what``."""
        try:
            self._wait_for(f"HEARTBEAT showing {what}", self._shown_since(since, holds))
        except BridgeError:
            hb = self.vehicle_heartbeat[1]
            raise BridgeError(f"vehicle acknowledged {what} but its HEARTBEAT does not show it within "
                              f"{self.timeout:g} s (custom_mode {hb.custom_mode}, base_mode {hb.base_mode})",
                              "refused") from None

    def _set_mode(self, which: int, name: str) -> None:
        mode, sub = MODES[self.autopilot][which]
        want = self._mode_value(which)
        since = self.clock()
        holds = lambda hb: hb.custom_mode == want  # noqa: E731
        self._command(CMD_DO_SET_MODE, f"mode {name}", ap.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, sub,
                      shown=self._shown_since(since, holds))
        self._confirm(f"mode {name}", since, holds)

    def _arm(self) -> None:
        since = self.clock()
        self._command(CMD_COMPONENT_ARM_DISARM, "arming", 1, shown=self._shown_since(since, armed))
        self._engaged = True  # accepted or shown: from here every way out is a safe stop
        self._confirm("arming", since, armed)

    # -- start-up -------------------------------------------------------------------------------------------
    def start_up(self) -> None:
        """Vehicle heartbeat, limits, message rates, mode, arming; each confirmed, BridgeError on failure."""
        self._starting = True
        try:
            self._start_up()
        except _Ending as end:
            raise BridgeError(end.message, end.cause, end.code) from None
        finally:
            self._starting = False

    def _one_vehicle(self) -> None:
        """Without ``target_system``: listen DISCOVERY_WINDOW s after the first HEARTBEAT; refuse several."""
        if self.wanted[0] is not None:
            return
        first = min(self.vehicles.values())
        while self.clock() < first + DISCOVERY_WINDOW:
            self._pump(0.01)
        if len(self.vehicles) > 1:
            ids = sorted(self.vehicles)
            count = _COUNT_WORDS.get(len(ids), str(len(ids)))
            raise BridgeError(f"{count} vehicles on this link: sysid {', '.join(map(str, ids))}; name one with "
                              f"--target-system", "vehicle")

    def _start_up(self) -> None:
        name = "ArduPilot" if self.autopilot == "ardupilot" else "PX4"
        who = "" if self.wanted[0] is None else f" system {self.wanted[0]}"
        try:
            self._wait_for(f"HEARTBEAT from a {name} ground rover{who} (MAV_TYPE_GROUND_ROVER)",
                           lambda: self.vehicle_heartbeat)
        except BridgeError as exc:
            raise BridgeError(str(exc), "bad_option" if self._signing_hint() else "vehicle") from None
        self._one_vehicle()  # before anything is asked: the first heartbeat heard may be the other vehicle's
        self._read_limits()
        logger.info("vehicle: system %d component %d", *self.target)
        interval_us = 1e6 / self.rate
        for msg_id in (MSG_LOCAL_POSITION_NED, MSG_ATTITUDE):  # unanswered: the pose stream decides
            self._command(CMD_SET_MESSAGE_INTERVAL, f"SET_MESSAGE_INTERVAL({msg_id})", msg_id, interval_us,
                          shown=lambda msg_id=msg_id: self._streaming(msg_id),  # type: ignore[misc]  # bound id
                          required=False)
        if self.autopilot == "px4":
            self._stream_zero = True  # PX4 takes OFFBOARD only while setpoints stream
            self._pump(PX4_PRESTREAM)
            self._set_mode(0, "OFFBOARD")
        else:
            self._set_mode(0, "GUIDED")
        self._arm()
        self._wait_for("LOCAL_POSITION_NED and ATTITUDE", lambda: self.poses.fresh, cause="link")

    def _read_limits(self) -> None:
        """PARAM_REQUEST_READ of the limits, repeated every ``command_period`` until ``timeout``."""
        speed, rate, gain = LIMIT_PARAMS[self.autopilot]
        names = [n for n in (speed, rate, gain) if n is not None]
        end = self.clock() + self.timeout
        while not all(n in self._params for n in names):
            if self.clock() >= end:
                missing = [n for n in names if n not in self._params]
                raise BridgeError(f"vehicle did not answer PARAM_REQUEST_READ for {', '.join(missing)} within "
                                  f"{self.timeout:g} s", "vehicle")
            for n in names:
                if n not in self._params:
                    self.link.mav.param_request_read_send(*self.target, n.encode(), -1)
            try:
                self._wait_for("PARAM_VALUE", lambda: all(n in self._params for n in names),
                               min(self.command_period, max(end - self.clock(), 0.0)))
            except BridgeError:
                continue
        self.apply_limits(self._params)
        logger.info("limits: |v| <= %g m/s, |omega| <= %g rad/s (%s = %g, %s = %g)", *self.limits,
                    speed, self._params[speed], rate, self._params[rate])

    def apply_limits(self, params: dict[str, float]) -> tuple[float, float]:
        """Set the limits in force from the vehicle's parameters (unknown: 0, negative, NaN, absurd, missing)
        and the user's; also PX4's heading gain. Returns (|v| limit, |omega| limit)."""
        speed, rate, gain = LIMIT_PARAMS[self.autopilot]
        self.limits = limits_in_force(params.get(speed), params.get(rate), *self.user_limits)
        if gain is not None:
            self.heading_gain = float(params.get(gain, 0.0))
        return self.limits

    # -- the drive ------------------------------------------------------------------------------------------
    def _errors(self, q: np.ndarray) -> tuple[float, float]:
        return (float(np.hypot(q[0] - self.goal[0], q[1] - self.goal[1])),
                float(abs(wrap_angle(q[2] - self.goal[2]))))

    def _zeros(self) -> None:
        """Three zero setpoints, one period apart."""
        self._stream_zero = False
        for _ in range(3):
            self.send_command(0.0, 0.0)
            self._pump(self.dt)

    def _hold(self) -> str:
        """HOLD until a HEARTBEAT shows it, zero setpoints streaming meanwhile: "hold"; "pilot" when a HEARTBEAT
        shows another mode (someone else chose it: nothing more is sent); "refused"; "unconfirmed" after
        ``command_tries`` periods or when the vehicle's HEARTBEAT is lost."""
        mode, sub = MODES[self.autopilot][1]
        hold, drive_mode = self._mode_value(1), self._drive_mode
        since = self.clock()
        self._acks = [a for a in self._acks if a.command != CMD_DO_SET_MODE]
        self._stream_zero = True
        try:
            for confirmation in range(self.command_tries):
                self.link.mav.command_long_send(*self.target, CMD_DO_SET_MODE, confirmation,
                                                ap.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, sub, 0, 0, 0, 0)
                self.commands_sent.append((self.clock(), CMD_DO_SET_MODE, confirmation))
                end = self.clock() + self.command_period
                while self.clock() < end:
                    self._pump(0.005)
                    seen, hb = self.vehicle_heartbeat
                    if seen > since and hb.custom_mode == hold:
                        return "hold"
                    if seen > since and hb.custom_mode != drive_mode:
                        self._stream_zero = False
                        return "pilot"
                    ack = self._matching_ack(CMD_DO_SET_MODE)
                    if ack is not None and ack.result not in (MAV_RESULT_ACCEPTED, MAV_RESULT_IN_PROGRESS):
                        return "refused"
                    if self.clock() - seen > self.heartbeat_timeout:
                        return "unconfirmed"
            return "unconfirmed"
        finally:
            self._stream_zero = False

    def _finish(self, end: _Ending) -> DriveResult:
        """The safe stop for ``end``: nothing more after a pilot's takeover; else zero setpoints and (at the goal,
        a signal, or with on_exit "hold") HOLD. Returns the DriveResult of a goal or a signal; raises
        BridgeError otherwise (also at a goal the vehicle never showed HOLD for)."""
        self._stream_zero = False
        if end.cause == "pilot":
            logger.error("%s: nothing more sent", end.message)
            raise BridgeError(end.message, "pilot", end.code)
        shown = "not asked"
        try:
            self._zeros()
            if end.cause == "goal" or self.on_exit == "hold":
                shown = self._hold()
        except Exception as exc:  # the stop itself failed (a closed socket): report the first cause
            logger.error("safe stop failed: %s", exc)
            shown = "failed"
        if shown == "pilot":
            took = f"pilot took over: mode {mode_name(self.autopilot, self.vehicle_heartbeat[1].custom_mode)}"
            if end.cause in ("goal", "signal"):
                raise BridgeError(took, "pilot")
            logger.error("%s; then %s", end.message, took)
        elif end.cause != "goal" or shown != "hold":
            logger.error("%s: zero setpoints sent, HOLD %s", end.message, shown)
        if end.cause == "goal" and shown != "hold":
            raise BridgeError(f"goal reached, but the vehicle did not show HOLD (HOLD {shown})", "refused")
        if end.cause in ("goal", "signal"):
            return self._result(end.message, end.code, shown == "hold")
        raise BridgeError(end.message, end.cause, end.code)

    def drive(self) -> DriveResult:
        """The control loop after :meth:`start_up`; see the module docstring for its timing and safety rules."""
        self._engaged = True
        self._other_report = None
        try:
            self._drive()
        except _Ending as end:
            return self._finish(end)
        except Exception as exc:  # the law, the plant model, the path planner: a fault, never a runaway
            logger.exception("fault in the drive loop")
            return self._finish(_Ending("fault", f"internal fault: {type(exc).__name__}: {exc}"))
        raise AssertionError("the drive loop ends only by _Ending")  # pragma: no cover

    def _check(self, now: float, started: float) -> None:
        """Raise _Ending for every reason the drive must end now (other than the goal)."""
        if self._stop.is_set():
            raise _Ending("signal", self._stop_reason or "signal", self._stop_code)
        silent = now - self.vehicle_heartbeat[0]
        if silent > self.heartbeat_timeout:
            raise _Ending("link", f"vehicle heartbeat lost: none for {silent:.2f} s "
                                  f"(limit {self.heartbeat_timeout:g} s)")
        hb = self.vehicle_heartbeat[1]
        if not armed(hb):
            raise _Ending("pilot", f"pilot took over: disarmed (mode {mode_name(self.autopilot, hb.custom_mode)})")
        if hb.custom_mode != self._drive_mode:
            raise _Ending("pilot", f"pilot took over: mode {mode_name(self.autopilot, hb.custom_mode)}")
        age = self.poses.age(now)
        if age > self.stale_after:
            raise _Ending("link", f"pose stale: no LOCAL_POSITION_NED/ATTITUDE for {age:.2f} s "
                                  f"(limit {self.stale_after:g} s)")
        if now - started > self.max_duration:
            raise _Ending("duration", f"goal not reached within {self.max_duration:g} s")
        if self._other_report is not None:
            raise _Ending("other", self._other_report)

    def _drive(self) -> None:
        self._stream_zero = False
        q0, _ = self.poses.pose()
        if self.law is None:
            self._set_law(self._make_law(q0))  # (the vehicle stands still until the first setpoint)
        self._ms0 = None  # the loop starts at the first sample's pose
        self.poses.offer_again()
        self.log.meta({**self.meta, "law": self.spec.name, "rate": self.rate, "autopilot": self.autopilot,
                       "predict": self.predict, "target": list(self.target),
                       "start": [float(c) for c in q0], "goal": [float(c) for c in self.goal],
                       "limits": list(self.limits),
                       "params": {k: v if math.isfinite(v) else str(v) for k, v in self._params.items()}})
        started = last = self.clock()
        while True:
            self._pump(0.0)
            now = self.clock()
            self._check(now, started)
            if self.poses.fresh and now - last >= 0.5 * self.dt:
                last = now
                if self._sample(now):
                    raise _Ending("goal", "goal")
            elif now - last >= 1.5 * self.dt:  # no new pose: keep the stream going with the last setpoint
                last = now
                self.send_command(*self._sent)
                self.resent += 1
            else:
                self.link.select(0.002)

    def _sample(self, now: float) -> bool:
        """One sample on the latest pose; True when the goal is reached (nothing is sent then)."""
        q, ms = self.poses.pose()
        age = self.poses.age(now)
        pos_err, head_err = self._errors(q)
        self._last = q
        if pos_err <= self.position_tolerance and head_err <= self.heading_tolerance:
            return True
        if self._ms0 is None:
            self._ms0 = ms
            self.loop.reset(q)
        # the sample of the schedule this pose belongs to, by the vehicle's clock (time_boot_ms)
        i = max(round((ms - self._ms0) / (1000.0 * self.dt)), self.loop.i)
        q_law = self.plant.step(i * self.dt, q, self._sent, self.dt) if self.predict else q
        s = self.loop.step_measured(q_law, i)
        v_law, w_law = float(s.u[0]), float(s.u[1])
        if not (math.isfinite(v_law) and math.isfinite(w_law)):
            raise _Ending("fault", f"internal fault: the law commanded ({v_law!r}, {w_law!r}) at sample {i}")
        v, w = saturate(v_law, w_law, *self.limits)
        vx, vy, yaw_rate = self.send_command(v, w)
        self.timing.append((self.poses.completed(), self.clock()))
        self._sent = np.array([v, w])
        self.log.setpoint((f"{now:.6f}", self.loop.i - 1, f"{s.t:.6f}", ms, f"{age:.6f}", *(f"{c:.17g}" for c in q),
                           *(f"{c:.17g}" for c in q_law), f"{v_law:.17g}", f"{w_law:.17g}", f"{v:.17g}", f"{w:.17g}",
                           f"{vx:.17g}", f"{vy:.17g}", f"{yaw_rate:.17g}"))
        return False

    def _result(self, reason: str, code: int, hold: bool) -> DriveResult:
        q = self._last
        if q is None and self.poses.position is not None and self.poses.attitude is not None:
            q = self.poses.pose()[0]
        if q is None:
            q = np.full(3, math.nan)
        pos_err, head_err = self._errors(q) if self.law is not None else (math.nan, math.nan)
        return DriveResult(reason, self.loop.i if self._ms0 is not None else 0, np.asarray(q), pos_err, head_err,
                           {**self.poses.ignored, **self.ignored, "bad_datagrams": self.reader.bad}, code, hold)
