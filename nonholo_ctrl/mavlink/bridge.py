"""The MAVLink bridge: a registered cart law drives a ground rover (ArduPilot GUIDED or PX4 OFFBOARD) over MAVLink 2.

:class:`Bridge` connects, waits for the vehicle's HEARTBEAT (filtered on type and autopilot, so a GCS's or
MAVProxy's is not taken for it), reads the vehicle's speed and turn-rate limits (PARAM_REQUEST_READ), asks for
LOCAL_POSITION_NED and ATTITUDE at the control rate (MAV_CMD_SET_MESSAGE_INTERVAL), switches to GUIDED (PX4:
streams zero setpoints first, then OFFBOARD) and arms, each step confirmed by its COMMAND_ACK and by the next
HEARTBEAT. Then it samples the law through the closed-loop stepper (:meth:`ClosedLoop.step_measured`, the one
schedule: measure -> switch -> output -> hold) on the latest pose and streams SET_POSITION_TARGET_LOCAL_NED in
MAV_FRAME_BODY_NED with MAVSDK's ``set_velocity_body`` mask (1479), vx = v, vy = 0, yaw_rate = -omega (frames
conversion in :mod:`nonholo_ctrl.mavlink.frames`), saturated to the given and the vehicle's limits.

Timing: a sample runs as soon as a new pose (a LOCAL_POSITION_NED and an ATTITUDE newer than the last used) has
arrived, at most one per half period; it is sample i = round((time_boot_ms - time_boot_ms of the first pose) x
rate) of the schedule t_i = i / rate, so a time-varying law (the path follower's hold times) keeps the vehicle's
time even when a pose is late or lost. When no new pose has come 1.5 periods after the last sample, the last
setpoint is sent again (the stream keeps its rate) as long as the pose is younger than the staleness limit.

Safety: goal reached (position and heading within the tolerances) or :meth:`request_stop` (SIGINT / SIGTERM in the
CLI) -> zero setpoints, HOLD, a :class:`DriveResult`; a pose older than ``stale_after``, no vehicle HEARTBEAT for
``heartbeat_timeout``, or a HEARTBEAT showing the vehicle disarmed or out of GUIDED / OFFBOARD (a pilot or a
failsafe took over) -> zero setpoints, :class:`BridgeError`. A setpoint is never computed from a
pose older than ``stale_after``; a pose message older (time_boot_ms) than the last one of its kind is ignored.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nonholo_ctrl.geometry import wrap_angle
from nonholo_ctrl.loop import ClosedLoop
from nonholo_ctrl.mavlink import autopilot as ap
from nonholo_ctrl.mavlink import frames
from nonholo_ctrl.mavlink.link import mavutil
from nonholo_ctrl.protocol import Law
from nonholo_ctrl.registry import plant_for, spec_of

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


class BridgeError(RuntimeError):
    """A drive that could not start or had to stop: the message says why (it is the CLI's one line)."""


@dataclass
class DriveResult:
    """How a drive ended: ``reason`` ("goal", "signal"), samples run, the last pose and its errors to the goal."""

    reason: str
    samples: int
    pose: np.ndarray
    position_error: float
    heading_error: float
    ignored: dict[str, int] = field(default_factory=dict)


def final_goal(law) -> np.ndarray:
    """Where a law ends: the last path point of a path follower, else its goal (ValueError if it has neither)."""
    points = getattr(law, "points", None)
    if points is not None:
        return np.asarray(points, dtype=float)[-1].copy()
    goal = getattr(law, "goal", None)
    if goal is None:
        raise ValueError(f"law {type(law).__name__} has no goal or path end: the bridge cannot tell when to stop")
    return np.asarray(goal, dtype=float).copy()


def saturate(v: float, omega: float, max_speed: float, max_turn_rate: float) -> tuple[float, float]:
    """(v, omega) clipped to |v| <= max_speed and |omega| <= max_turn_rate (inf: no limit)."""
    return float(np.clip(v, -max_speed, max_speed)), float(np.clip(omega, -max_turn_rate, max_turn_rate))


def px4_velocity(v: float, omega: float, heading_gain: float) -> tuple[float, float]:
    """(vx, vy) in MAV_FRAME_BODY_NED for PX4, which ignores yaw rate and steers to the velocity's direction:
    the vector is turned by omega / heading_gain (at most a quarter turn) so that PX4's heading loop
    (turn rate = heading_gain x heading error) turns at about omega. Its length is |v|; a reverse v < 0 points
    it backwards, which PX4 answers by turning round, not by reversing (see the README)."""
    phi = float(np.clip(omega / heading_gain, -np.pi / 2, np.pi / 2)) if heading_gain > 0 else 0.0
    return v * math.cos(phi), -abs(v) * math.sin(phi)


class PoseTracker:
    """The latest LOCAL_POSITION_NED and ATTITUDE, each with its time_boot_ms and its arrival time (s, the
    bridge's clock). A message not newer (time_boot_ms) than the last one of its kind is ignored and counted."""

    def __init__(self) -> None:
        self.position: tuple[int, float, float, float] | None = None  # (time_boot_ms, north, east, arrival)
        self.attitude: tuple[int, float, float] | None = None  # (time_boot_ms, yaw, arrival)
        self.ignored = {"out_of_order": 0}
        self._used = (-1, -1)

    def add(self, msg, now: float) -> bool:
        """Take a LOCAL_POSITION_NED or ATTITUDE message received at ``now``; False when it is ignored."""
        ms = int(msg.time_boot_ms)
        if msg.get_type() == "LOCAL_POSITION_NED":
            if self.position is not None and ms <= self.position[0]:
                self.ignored["out_of_order"] += 1
                return False
            self.position = (ms, float(msg.x), float(msg.y), now)
            return True
        if self.attitude is not None and ms <= self.attitude[0]:
            self.ignored["out_of_order"] += 1
            return False
        self.attitude = (ms, float(msg.yaw), now)
        return True

    def age(self, now: float) -> float:
        """Seconds since the older of the two latest messages arrived (inf before both have)."""
        if self.position is None or self.attitude is None:
            return math.inf
        return now - min(self.position[3], self.attitude[2])

    @property
    def fresh(self) -> bool:
        """True when both a position and an attitude newer than those last used have arrived."""
        return (self.position is not None and self.attitude is not None
                and self.position[0] > self._used[0] and self.attitude[0] > self._used[1])

    def offer_again(self) -> None:
        """Count the latest messages as not used yet (the drive's first sample takes the pose start-up saw)."""
        self._used = (-1, -1)

    def completed(self) -> float:
        """Arrival time of the later of the two latest messages: when the latest pose became complete."""
        assert self.position is not None and self.attitude is not None
        return max(self.position[3], self.attitude[2])

    def pose(self) -> tuple[np.ndarray, int]:
        """(our pose (x, y, theta), the position's time_boot_ms), marking both messages as used."""
        assert self.position is not None and self.attitude is not None
        self._used = (self.position[0], self.attitude[0])
        return frames.pose_from_ned(self.position[1], self.position[2], self.attitude[1]), self.position[0]


class DriveLog:
    """``poses.csv`` (every pose message received), ``setpoints.csv`` (every sample and what was sent),
    ``drive.tlog`` (every MAVLink message in and out, MAVProxy's format: 8-byte big-endian microseconds, then the
    packet) and ``drive.json`` (the law, its parameters, the rate and the limits) in a folder; or nothing."""

    POSE_FIELDS = ("wall_s", "kind", "time_boot_ms", "north", "east", "yaw", "accepted")
    SETPOINT_FIELDS = ("wall_s", "sample", "t", "pose_time_boot_ms", "pose_age_s", "x", "y", "theta", "x_law",
                       "y_law", "theta_law", "v_law",
                       "omega_law", "v", "omega", "vx", "vy", "yaw_rate")

    def __init__(self, folder: str | Path | None):
        self.folder = None if folder is None else Path(folder)
        self._files = []
        self.poses = self.setpoints = None
        self._tlog = None
        if self.folder is not None:
            self.folder.mkdir(parents=True, exist_ok=True)
            self.poses = self._writer("poses.csv", self.POSE_FIELDS)
            self.setpoints = self._writer("setpoints.csv", self.SETPOINT_FIELDS)
            self._tlog = (self.folder / "drive.tlog").open("wb")
            self._files.append(self._tlog)

    def _writer(self, name: str, header: tuple[str, ...]):
        fh = (self.folder / name).open("w", newline="")
        self._files.append(fh)
        writer = csv.writer(fh)
        writer.writerow(header)
        return writer

    def meta(self, data: dict) -> None:
        """Write ``drive.json``."""
        if self.folder is not None:
            (self.folder / "drive.json").write_text(json.dumps(data, indent=1) + "\n")

    def raw(self, msg) -> None:
        """One packet into the tlog, stamped with the wall clock (as MAVProxy does)."""
        if self._tlog is not None and msg.get_type() != "BAD_DATA":
            self._tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + msg.get_msgbuf())

    def pose(self, now: float, msg, accepted: bool) -> None:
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

    ``rate`` (Hz): the control rate (the law is sampled with dt = 1 / rate); ``autopilot``: "ardupilot" or "px4";
    ``max_speed`` (m/s), ``max_turn_rate`` (rad/s): limits applied on top of the vehicle's; ``position_tolerance``
    (m) and ``heading_tolerance`` (rad): the goal counts as reached within both; ``stale_after`` (s): the oldest
    pose a setpoint may be computed from; ``heartbeat_timeout`` (s): vehicle silence that ends the drive;
    ``timeout`` (s): each start-up step (heartbeat, parameter, ACK, confirming HEARTBEAT); ``max_duration`` (s):
    the drive ends (as a failure) if the goal is not reached by then; ``log_dir``: folder for
    :class:`DriveLog`; ``signing_key``: 32-byte MAVLink 2 key (outgoing signed, unsigned incoming rejected);
    ``meta``: extra facts written to ``drive.json`` (the CLI puts the law's name and parameters there);
    ``predict``: sample the law on the pose predicted one period ahead (the unicycle's exact step under the last
    command sent) instead of the measured one, compensating the one-period delay of a vehicle that reads a
    setpoint at its next loop tick after the pose it answers (as our simulator and ArduPilot's 50 Hz loop do).
    """

    def __init__(self, url: str, law, rate: float = 50.0, autopilot: str = "ardupilot",
                 max_speed: float | None = None, max_turn_rate: float | None = None,
                 position_tolerance: float = 0.02, heading_tolerance: float = 0.02, stale_after: float = 0.5,
                 heartbeat_timeout: float = 3.0, timeout: float = 10.0, max_duration: float = 600.0,
                 log_dir: str | Path | None = None, signing_key: bytes | None = None, meta: dict | None = None,
                 predict: bool = False,
                 sysid: int = 255, compid: int = MAV_COMP_ID_ONBOARD_COMPUTER,
                 clock: Callable[[], float] = time.monotonic):
        if autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be one of {list(AUTOPILOTS)}, got {autopilot!r}")
        for name, value in (("rate", rate), ("position_tolerance", position_tolerance),
                            ("heading_tolerance", heading_tolerance), ("stale_after", stale_after),
                            ("heartbeat_timeout", heartbeat_timeout), ("timeout", timeout),
                            ("max_duration", max_duration)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        for name, value in (("max_speed", max_speed), ("max_turn_rate", max_turn_rate)):
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.rate, self.dt = float(rate), 1.0 / float(rate)
        if isinstance(law, Law):
            self._set_law(law)
            self._make_law: Callable[[np.ndarray], Law] = lambda q0: law
        elif callable(law):
            self.law = None
            self._make_law = law
        else:
            raise TypeError(f"law must be a Law or a callable law(q0), got {type(law).__name__}")
        self.autopilot = autopilot
        self.user_limits = (math.inf if max_speed is None else float(max_speed),
                            math.inf if max_turn_rate is None else float(max_turn_rate))
        self.limits = self.user_limits
        self.heading_gain = 0.0
        self.position_tolerance, self.heading_tolerance = float(position_tolerance), float(heading_tolerance)
        self.stale_after, self.heartbeat_timeout = float(stale_after), float(heartbeat_timeout)
        self.timeout, self.max_duration = float(timeout), float(max_duration)
        self.clock = clock
        self.predict = bool(predict)
        self._sent = np.zeros(2)
        self._ms0: int | None = None  # time_boot_ms of the first sample's pose: sample 0 of the schedule
        self._last: np.ndarray | None = None
        self.meta = {} if meta is None else meta  # shared: a law built at the start adds its parameters
        self.log = DriveLog(log_dir)
        self.poses = PoseTracker()
        self.target: tuple[int, int] | None = None
        self.vehicle_heartbeat: tuple[float, object] | None = None
        self.ignored = {"foreign_heartbeat": 0}
        self.sent_setpoints = 0
        self.resent = 0
        #: (arrival of the pose's last message, setpoint sent) per sample, on ``clock``: the benchmark's latency
        self.timing: deque[tuple[float, float]] = deque(maxlen=1_000_000)
        #: when each setpoint (samples, repeats, zeros) was sent, on ``clock``: the stream's period jitter
        self.send_times: deque[float] = deque(maxlen=1_000_000)
        self._stop = threading.Event()
        self._starting = False
        self._stop_reason = ""
        self._next_heartbeat = -math.inf
        self._stream_zero = False
        self._next_zero = -math.inf
        self._acks: list = []
        self._params: dict[str, float] = {}
        mu = mavutil()
        self._mavlink = mu.mavlink
        self.link = mu.mavlink_connection(url, source_system=sysid, source_component=compid)
        if signing_key is not None:
            key = bytes(signing_key)
            if len(key) != 32:
                raise ValueError(f"signing_key must be 32 bytes, got {len(key)}")
            self.link.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)
        self.link.mav.set_send_callback(self.log.raw)

    def _set_law(self, law: Law) -> None:
        self.law = law
        self.spec = spec_of(law)
        self.plant = plant_for(law, "unicycle")  # the model of what is measured; the vehicle is the plant
        self.goal = final_goal(law)
        self.loop = ClosedLoop(self.plant, law, self.dt)

    # -- public ---------------------------------------------------------------------------------------------
    def request_stop(self, reason: str = "signal") -> None:
        """Ask the drive to stop safely (zero setpoints, HOLD) at its next sample; safe from a signal handler."""
        self._stop_reason = reason
        self._stop.set()

    def close(self) -> None:
        """Close the link and the log files."""
        try:
            self.link.close()
        except OSError:
            pass
        self.log.close()

    def run(self) -> DriveResult:
        """Start up, drive to the goal and stop; BridgeError on any failure (after zero setpoints)."""
        try:
            self.start_up()
            return self.drive()
        finally:
            self.close()

    def send_command(self, v: float, omega: float) -> tuple[float, float, float]:
        """Send one SET_POSITION_TARGET_LOCAL_NED for (v, omega) (already saturated); returns (vx, vy, yaw_rate)."""
        if self.autopilot == "px4":
            vx, vy = px4_velocity(v, omega, self.heading_gain)
            yaw_rate = float(frames.yaw_rate_from_omega(omega))  # ignored by PX4 rovers, sent for the record
        else:
            vx, vy, yaw_rate = frames.body_setpoint_from_command(v, omega)
        sysid, compid = self.target or (1, 1)
        ms = round(self.clock() * 1000.0) & 0xFFFFFFFF
        self.link.mav.set_position_target_local_ned_send(
            ms, sysid, compid, frames.MAV_FRAME_BODY_NED, frames.TYPE_MASK_VELOCITY_YAW_RATE,
            0.0, 0.0, 0.0, vx, vy, 0.0, 0.0, 0.0, 0.0, 0.0, yaw_rate)
        self.sent_setpoints += 1
        self.send_times.append(self.clock())
        return vx, vy, yaw_rate

    # -- receiving ------------------------------------------------------------------------------------------
    def _is_vehicle(self, msg) -> bool:
        if msg.type != MAV_TYPE_GROUND_ROVER or msg.autopilot != AUTOPILOTS[self.autopilot]:
            return False
        if self.target is not None:
            return (msg.get_srcSystem(), msg.get_srcComponent()) == self.target
        return msg.get_srcComponent() == 1

    def _from_vehicle(self, msg) -> bool:
        return self.target is not None and (msg.get_srcSystem(), msg.get_srcComponent()) == self.target

    def _pump(self, wait: float = 0.0) -> None:
        """Handle every message waiting (blocking up to ``wait`` s for the first), and the background duties."""
        deadline = self.clock() + wait
        while True:
            self._background()
            msg = self.link.recv_msg()
            if msg is None:
                remaining = deadline - self.clock()
                if remaining <= 0:
                    return
                self.link.select(min(remaining, 0.005))
                continue
            self.log.raw(msg)
            self._handle(msg, self.clock())

    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if self._is_vehicle(msg):
                if self.target is None:
                    self.target = (msg.get_srcSystem(), msg.get_srcComponent())
                self.vehicle_heartbeat = (now, msg)
            else:
                self.ignored["foreign_heartbeat"] += 1
            return
        if not self._from_vehicle(msg):
            return
        if kind in ("LOCAL_POSITION_NED", "ATTITUDE"):
            self.log.pose(now, msg, self.poses.add(msg, now))
        elif kind == "COMMAND_ACK":
            self._acks.append(msg)
        elif kind == "PARAM_VALUE":
            self._params[msg.param_id] = float(msg.param_value)
        elif kind == "STATUSTEXT":
            logger.info("vehicle: %s", msg.text)

    def _background(self) -> None:
        now = self.clock()
        if now >= self._next_heartbeat:
            self.link.mav.heartbeat_send(MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID, 0, 0, MAV_STATE_ACTIVE)
            self._next_heartbeat = now + 1.0
        if self._stream_zero and now >= self._next_zero:
            self.send_command(0.0, 0.0)
            self._next_zero = now + self.dt

    def _wait_for(self, what: str, ready: Callable[[], object], timeout: float | None = None):
        """Pump until ``ready()`` returns something truthy; BridgeError after ``timeout`` (default self.timeout)."""
        end = self.clock() + (self.timeout if timeout is None else timeout)
        while True:
            if self._starting and self._stop.is_set():
                raise BridgeError(f"stopped ({self._stop_reason or 'signal'}) during start-up, waiting for {what}")
            found = ready()
            if found:
                return found
            if self.clock() >= end:
                raise BridgeError(f"no {what} within {self.timeout if timeout is None else timeout:g} s")
            self._pump(0.01)

    # -- start-up -------------------------------------------------------------------------------------------
    def start_up(self) -> None:
        """Vehicle heartbeat, limits, message rates, mode, arming; each confirmed, BridgeError on failure."""
        self._starting = True
        try:
            self._start_up()
        finally:
            self._starting = False

    def _start_up(self) -> None:
        name = "ArduPilot" if self.autopilot == "ardupilot" else "PX4"
        self._wait_for(f"HEARTBEAT from a {name} ground rover (MAV_TYPE_GROUND_ROVER)",
                       lambda: self.vehicle_heartbeat)
        logger.info("vehicle: system %d component %d", *self.target)
        self._read_limits()
        interval_us = 1e6 / self.rate
        for msg_id in (MSG_LOCAL_POSITION_NED, MSG_ATTITUDE):
            self._command(CMD_SET_MESSAGE_INTERVAL, f"SET_MESSAGE_INTERVAL({msg_id})", msg_id, interval_us)
        drive_mode, _ = MODES[self.autopilot]
        if self.autopilot == "px4":
            self._stream_zero = True  # PX4 takes OFFBOARD only while setpoints stream
            self._pump(PX4_PRESTREAM)
            self._set_mode(*drive_mode, "OFFBOARD")
            self._arm()
        else:
            self._set_mode(*drive_mode, "GUIDED")
            self._arm()
        self._wait_for("LOCAL_POSITION_NED and ATTITUDE", lambda: self.poses.fresh)

    def _read_limits(self) -> None:
        speed, rate, gain = LIMIT_PARAMS[self.autopilot]
        names = [n for n in (speed, rate, gain) if n is not None]
        for attempt in range(3):
            for n in names:
                if n not in self._params:
                    self.link.mav.param_request_read_send(*self.target, n.encode(), -1)
            try:
                self._wait_for("PARAM_VALUE", lambda: all(n in self._params for n in names), self.timeout / 3)
                break
            except BridgeError:
                if attempt == 2:
                    missing = [n for n in names if n not in self._params]
                    raise BridgeError(f"vehicle did not answer PARAM_REQUEST_READ for {', '.join(missing)} within "
                                      f"{self.timeout:g} s") from None
        vmax = self._params[speed] if self._params[speed] > 0 else math.inf
        wmax = math.radians(self._params[rate]) if self._params[rate] > 0 else math.inf
        self.limits = (min(vmax, self.user_limits[0]), min(wmax, self.user_limits[1]))
        if gain is not None:
            self.heading_gain = self._params[gain]
        logger.info("limits: |v| <= %g m/s, |omega| <= %g rad/s (%s = %g, %s = %g)", *self.limits,
                    speed, self._params[speed], rate, self._params[rate])

    def _command(self, command: int, what: str, *params: float) -> None:
        """COMMAND_LONG and its COMMAND_ACK; BridgeError naming the result code unless ACCEPTED."""
        p = [*params, 0, 0, 0, 0, 0, 0, 0][:7]
        self._acks.clear()
        self.link.mav.command_long_send(*self.target, command, 0, *p)
        ack = self._wait_for(f"COMMAND_ACK for {what}",
                             lambda: next((a for a in self._acks if a.command == command), None))
        if ack.result != 0:
            raise BridgeError(f"vehicle refused {what}: MAV_RESULT {ack.result} "
                              f"({RESULTS.get(ack.result, 'unknown')})")

    def _next_heartbeat_where(self, what: str, holds: Callable[[object], bool]) -> None:
        since = self.clock()
        hb = self._wait_for(f"HEARTBEAT confirming {what}",
                            lambda: self.vehicle_heartbeat if self.vehicle_heartbeat[0] > since else None)
        if not holds(hb[1]):
            raise BridgeError(f"vehicle acknowledged {what} but its next HEARTBEAT does not show it "
                              f"(custom_mode {hb[1].custom_mode}, base_mode {hb[1].base_mode})")

    @property
    def _drive_mode(self) -> int:
        """HEARTBEAT custom_mode of GUIDED (PX4: OFFBOARD)."""
        mode, sub = MODES[self.autopilot][0]
        return mode if self.autopilot == "ardupilot" else ap.px4_custom_mode(mode, sub)

    def _set_mode(self, mode: int, sub: int, name: str) -> None:
        self._command(CMD_DO_SET_MODE, f"mode {name}", ap.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, sub)
        want = mode if self.autopilot == "ardupilot" else ap.px4_custom_mode(mode, sub)
        self._next_heartbeat_where(f"mode {name}", lambda hb: hb.custom_mode == want)

    def _arm(self) -> None:
        self._command(CMD_COMPONENT_ARM_DISARM, "arming", 1)
        self._next_heartbeat_where("arming", lambda hb: bool(hb.base_mode & ap.MAV_MODE_FLAG_SAFETY_ARMED))

    # -- the drive ------------------------------------------------------------------------------------------
    def _errors(self, q: np.ndarray) -> tuple[float, float]:
        return (float(np.hypot(q[0] - self.goal[0], q[1] - self.goal[1])),
                float(abs(wrap_angle(q[2] - self.goal[2]))))

    def _stop_vehicle(self, hold: bool) -> None:
        """Zero setpoints (three, one period apart), then HOLD (confirmed by its ACK when ``hold``)."""
        self._stream_zero = False
        for _ in range(3):
            self.send_command(0.0, 0.0)
            self._pump(self.dt)
        _, (mode, sub) = MODES[self.autopilot]
        if hold:
            self._command(CMD_DO_SET_MODE, "mode HOLD", ap.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode, sub)
        else:
            self.link.mav.command_long_send(*self.target, CMD_DO_SET_MODE, 0, ap.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                                            mode, sub, 0, 0, 0, 0)

    def _fail(self, message: str) -> None:
        logger.error("%s: zero setpoints sent", message)
        self._stop_vehicle(hold=False)
        raise BridgeError(message)

    def drive(self) -> DriveResult:
        """The control loop after :meth:`start_up`; see the module docstring for its timing and safety rules."""
        self._stream_zero = False
        q0, _ = self.poses.pose()
        if self.law is None:
            self._set_law(self._make_law(q0))  # (the vehicle stands still until the first setpoint)
        self._ms0 = None  # the loop starts at the first sample's pose
        self.poses.offer_again()
        self.log.meta({**self.meta, "law": self.spec.name, "rate": self.rate, "autopilot": self.autopilot,
                       "predict": self.predict,
                       "start": [float(c) for c in q0], "goal": [float(c) for c in self.goal],
                       "limits": [None if math.isinf(x) else x for x in self.limits], "params": self._params})
        started = last = self.clock()
        while True:
            self._pump(0.0)
            now = self.clock()
            if self._stop.is_set():
                self._stop_vehicle(hold=True)
                return self._result(self._stop_reason or "signal")
            if now - self.vehicle_heartbeat[0] > self.heartbeat_timeout:
                self._fail(f"vehicle heartbeat lost: none for {now - self.vehicle_heartbeat[0]:.2f} s "
                           f"(limit {self.heartbeat_timeout:g} s)")
            hb = self.vehicle_heartbeat[1]
            if not hb.base_mode & ap.MAV_MODE_FLAG_SAFETY_ARMED or hb.custom_mode != self._drive_mode:
                self._fail(f"vehicle left the drive (custom_mode {hb.custom_mode}, "
                           f"{'armed' if hb.base_mode & ap.MAV_MODE_FLAG_SAFETY_ARMED else 'disarmed'}): "
                           f"a pilot or a failsafe took over")
            age = self.poses.age(now)
            if age > self.stale_after:
                self._fail(f"pose stale: no LOCAL_POSITION_NED/ATTITUDE for {age:.2f} s (limit {self.stale_after:g} s)")
            if now - started > self.max_duration:
                self._fail(f"goal not reached within {self.max_duration:g} s")
            if self.poses.fresh and now - last >= 0.5 * self.dt:
                last = now
                if self._sample(now):
                    self._stop_vehicle(hold=True)
                    return self._result("goal")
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
        v, w = saturate(v_law, w_law, *self.limits)
        vx, vy, yaw_rate = self.send_command(v, w)
        self.timing.append((self.poses.completed(), self.clock()))
        self._sent = np.array([v, w])
        self.log.setpoint((f"{now:.6f}", self.loop.i - 1, f"{s.t:.6f}", ms, f"{age:.6f}", *(f"{c:.17g}" for c in q),
                           *(f"{c:.17g}" for c in q_law), f"{v_law:.17g}", f"{w_law:.17g}", f"{v:.17g}", f"{w:.17g}",
                           f"{vx:.17g}", f"{vy:.17g}", f"{yaw_rate:.17g}"))
        return False

    def _result(self, reason: str) -> DriveResult:
        q = self._last
        if q is None:
            q = self.poses.pose()[0]
        pos_err, head_err = self._errors(q)
        return DriveResult(reason, self.loop.i if self._ms0 is not None else 0, np.asarray(q), pos_err, head_err,
                           {**self.poses.ignored, **self.ignored})
