"""A simulated MAVLink 2 ground rover: one of our plants stepped at a fixed rate behind an autopilot personality.

Each tick k (simulated time t_k = k / rate, counted, never accumulated) does, in order: read every pending MAVLink
message and handle those due (commands, setpoints, parameters); run the autopilot's timeouts; compute the held
command u_k = (v, omega); send the telemetry due at t_k (pose q_k, velocity u_k); integrate q_{k+1} =
plant.step(t_k, q_k, u_k, 1 / rate). A setpoint read at tick k therefore acts on [t_k, t_k+1) and later.

On a UDP server link the rover answers only active clients: every datagram's sender is one, and a client silent
for CLIENT_TIMEOUT seconds of simulated time is dropped (the most recently heard one always stays), as a GCS link
would be. Which telemetry goes out when is :class:`~nonholo_ctrl.mavlink.streams.StreamSchedule`'s; the mission
protocol is :class:`~nonholo_ctrl.mavlink.mission.MissionStore`'s.

:meth:`SimRover.step_once` runs one tick and :meth:`SimRover.advance` many, as fast as possible (deterministic,
for tests); :meth:`SimRover.run` paces ticks on a clock (injectable ``clock`` and ``sleep``), and
:meth:`SimRover.start` runs that in a thread.
"""

from __future__ import annotations

import errno
import logging
import math
import socket
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from nonholo_ctrl._validation import as_finite_array, positive
from nonholo_ctrl.mavlink import autopilot as ap
from nonholo_ctrl.mavlink import frames
from nonholo_ctrl.mavlink.link import link_address, mavutil
from nonholo_ctrl.mavlink.mission import GLOBAL_FRAMES as MISSION_GLOBAL_FRAMES
from nonholo_ctrl.mavlink.mission import MissionStore
from nonholo_ctrl.mavlink.options import Option
from nonholo_ctrl.mavlink.streams import StreamSchedule
from nonholo_ctrl.mavlink.vehicles import PROFILES
from nonholo_ctrl.protocol import Closable
from nonholo_ctrl.registry import PLANTS as REGISTERED_PLANTS

if TYPE_CHECKING:
    from nonholo_ctrl.protocol import Plant

logger = logging.getLogger(__name__)

_MAV = mavutil().mavlink
#: Messages read per tick at most (a burst beyond that waits for the next tick).
MAX_MESSAGES_PER_TICK = 5000
#: A UDP client silent for this long (s, simulated time) is sent nothing more, as a GCS link would drop it;
#: the most recently heard client is always kept.
CLIENT_TIMEOUT = 5.0
UDP_MAX_PACKET_LEN = 65535
#: SYS_STATUS sensors reported present, enabled and healthy (those a GCS checks before arming a rover); the
#: geofence is absent but healthy (not breached), as ArduPilot reports it (GCS_Common.cpp sensor flags).
SENSORS = (_MAV.MAV_SYS_STATUS_SENSOR_3D_GYRO | _MAV.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | _MAV.MAV_SYS_STATUS_SENSOR_3D_MAG | _MAV.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
           | _MAV.MAV_SYS_STATUS_SENSOR_GPS | _MAV.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
           | _MAV.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | _MAV.MAV_SYS_STATUS_SENSOR_YAW_POSITION
           | _MAV.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | _MAV.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
           | _MAV.MAV_SYS_STATUS_AHRS | _MAV.MAV_SYS_STATUS_PREARM_CHECK)
#: EKF_STATUS_REPORT flags of a healthy, GPS-aided estimate.
EKF_FLAGS = (_MAV.EKF_ATTITUDE | _MAV.EKF_VELOCITY_HORIZ | _MAV.EKF_VELOCITY_VERT | _MAV.EKF_POS_HORIZ_REL
             | _MAV.EKF_POS_HORIZ_ABS | _MAV.EKF_POS_VERT_ABS | _MAV.EKF_PRED_POS_HORIZ_REL
             | _MAV.EKF_PRED_POS_HORIZ_ABS)
#: Default home (lat, lon, alt): Oslo, 20 m above mean sea level (a zero altitude reads as "no fix" to DroneKit).
DEFAULT_HOME = (59.9139, 10.7522, 20.0)
#: POSITION_TARGET_* type_mask bits (common.xml POSITION_TARGET_TYPEMASK).
_IGNORE_POS = (_MAV.POSITION_TARGET_TYPEMASK_X_IGNORE | _MAV.POSITION_TARGET_TYPEMASK_Y_IGNORE
               | _MAV.POSITION_TARGET_TYPEMASK_Z_IGNORE)
_IGNORE_VEL = (_MAV.POSITION_TARGET_TYPEMASK_VX_IGNORE | _MAV.POSITION_TARGET_TYPEMASK_VY_IGNORE
               | _MAV.POSITION_TARGET_TYPEMASK_VZ_IGNORE)
_IGNORE_ACC = (_MAV.POSITION_TARGET_TYPEMASK_AX_IGNORE | _MAV.POSITION_TARGET_TYPEMASK_AY_IGNORE
               | _MAV.POSITION_TARGET_TYPEMASK_AZ_IGNORE)
_IGNORE_YAW = _MAV.POSITION_TARGET_TYPEMASK_YAW_IGNORE
_IGNORE_RATE = _MAV.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE

#: Registered plants (``nonholo_ctrl.registry.PLANTS``) the rover can drive: cart plants, input (v, omega).
PLANTS = ("unicycle", "dynamic_unicycle")

#: The rover's options, once: :class:`SimRover`'s defaults and ``nonholo-ctrl sim-rover``'s options.
ROVER_OPTIONS: tuple[Option, ...] = (
    Option("plant", str, "unicycle", "", "physics: a registered cart plant with its registry defaults",
           choices=PLANTS),
    Option("start", tuple, (0.0, 0.0, 0.0), "m, m, rad", "start pose: x east, y north, theta counter-clockwise "
           "from east", metavar="X,Y,THETA"),
    Option("autopilot", str, "ardupilot", "", "personality", choices=tuple(PROFILES)),
    Option("noise", float, 0.0, "m, rad", "std of reported x, y and heading", metavar="SIGMA"),
    Option("latency", float, 0.0, "s", "delay of every message, each direction", metavar="S"),
    Option("rate", float, 50.0, "Hz", "loop rate", metavar="HZ"),
    Option("home", tuple, DEFAULT_HOME, "deg, deg, m above mean sea level", "local origin and home (a zero "
           "altitude reads as no fix to DroneKit)", metavar="LAT,LON,ALT"),
    Option("seed", int, 0, "", "noise seed"),
)
_DEFAULT = {o.name: o.default for o in ROVER_OPTIONS}


def make_plant(plant: str | Plant) -> Plant:
    """The rover's physics.

    Parameters
    ----------
    plant : str or Plant
        A name in :data:`PLANTS` (built with its registry defaults), or a plant instance whose states start
        (x, y, theta) and whose input is (v, omega) (the Plant protocol of ``nonholo_ctrl.models``).

    Returns
    -------
    Plant
        The plant.

    Raises
    ------
    ValueError
        For an unknown name.
    TypeError
        For an instance without ``step``, states (x, y, theta, ...) and 2 inputs.
    """
    if isinstance(plant, str):
        if plant not in PLANTS:
            raise ValueError(f"plant must be one of {list(PLANTS)}, got {plant!r}")
        return REGISTERED_PLANTS[plant].build()
    names = tuple(getattr(plant, "state_names", ()))[:3]
    if not callable(getattr(plant, "step", None)) or names != ("x", "y", "theta") or \
            getattr(plant, "n_inputs", None) != 2:
        raise TypeError(f"plant must have step(), states starting (x, y, theta) and 2 inputs (v, omega), "
                        f"got {type(plant).__name__}")
    return plant


class SimRover:
    """A simulated ground rover speaking MAVLink 2 on a pymavlink connection ``url``. The defaults are
    :data:`ROVER_OPTIONS`'.

    Parameters
    ----------
    url : str
        The pymavlink connection string (e.g. "udpin:127.0.0.1:0", "tcpin:127.0.0.1:5760").
    plant : str or Plant, default "unicycle"
        "unicycle", "dynamic_unicycle" or a plant instance (see :func:`make_plant`); a plant that is
        :class:`~nonholo_ctrl.protocol.Closable` (an FMU plant) is the rover's to close when it stops.
    start : sequence of float, default (0.0, 0.0, 0.0)
        (x, y, theta) in our frame (x east, y north, theta counter-clockwise from east), (m, m, rad).
    autopilot : {"ardupilot", "px4"}, default "ardupilot"
        The autopilot personality.
    noise : float, default 0.0
        Standard deviation of the Gaussian noise on reported x, y (m) and heading (rad); >= 0.
    latency : float, default 0.0
        Seconds each message waits in each direction; >= 0.
    rate : float, default 50.0
        Loop rate, Hz; > 0.
    signing_key : bytes, optional
        32-byte MAVLink 2 secret (unsigned packets are then rejected).
    home : sequence of float, default DEFAULT_HOME
        (lat, lon, alt) of the local origin in (deg, deg, m).
    params : dict of str to float, optional
        Autopilot parameter overrides.
    seed : int or None, default 0
        Seed of the reported noise.
    sysid, compid : int, default 1
        The rover's MAVLink system and component ids.
    clock : callable, default time.monotonic
        The time source, s.
    sleep : callable, default time.sleep
        How the loop waits, s.

    Raises
    ------
    ValueError
        On a bad value (naming it).
    OSError
        If the connection cannot be opened.
    """

    def __init__(self, url: str, plant: str | Plant = _DEFAULT["plant"], start: Sequence[float] = _DEFAULT["start"],
                 autopilot: str = _DEFAULT["autopilot"], noise: float = _DEFAULT["noise"],
                 latency: float = _DEFAULT["latency"], rate: float = _DEFAULT["rate"],
                 signing_key: bytes | None = None, home: Sequence[float] = _DEFAULT["home"],
                 params: dict[str, float] | None = None, seed: int | None = _DEFAULT["seed"],
                 sysid: int = 1, compid: int = 1, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        self.plant = make_plant(plant)
        q0 = as_finite_array(start, "start")
        if q0.shape != (3,):
            raise ValueError(f"start must be (x, y, theta), got {start!r}")
        self.state = np.zeros(self.plant.n_states)
        self.state[:3] = q0
        self.autopilot = ap.make_autopilot(autopilot, params)
        self.noise = float(noise)
        if not math.isfinite(self.noise) or self.noise < 0.0:
            raise ValueError(f"noise must be a finite number >= 0, got {noise!r}")
        self.latency = float(latency)
        if not math.isfinite(self.latency) or self.latency < 0.0:
            raise ValueError(f"latency must be a finite number >= 0, got {latency!r}")
        self.rate = positive(rate, "rate")
        self.dt = 1.0 / self.rate
        home_arr = as_finite_array(home, "home")
        if home_arr.shape != (3,) or abs(home_arr[0]) > 90.0 or abs(home_arr[1]) > 180.0:
            raise ValueError(f"home must be (lat, lon, alt) with |lat| <= 90 and |lon| <= 180, got {home!r}")
        self.home = tuple(float(h) for h in home_arr)
        self.sysid, self.compid = int(sysid), int(compid)
        self.clock, self.sleep = clock, sleep
        self._rng = np.random.default_rng(seed)
        self.ticks = 0
        self.command = (0.0, 0.0)
        self.counts: dict[str, int] = {"received": 0, "bad": 0, "foreign": 0, "handled": 0, "errors": 0}
        self.statustexts: list[tuple[float, str]] = []
        self.tick_lateness: deque[float] = deque(maxlen=1_000_000)
        self._text_id = 0
        self._inbox: deque[tuple[float, object]] = deque()
        self._outbox: deque[tuple[float, object]] = deque()
        self.streams = StreamSchedule(self.dt)
        self.mission = MissionStore(home_first=self.autopilot.profile.mission_home_first)
        self._clients: dict[tuple, float] = {}  # UDP client address -> simulated time last heard
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        mu = mavutil()
        self._mavlink = mu.mavlink
        _refuse_busy_udp_port(url)
        self.link = mu.mavlink_connection(url, source_system=self.sysid, source_component=self.compid, input=True)
        self._udp_server = bool(getattr(self.link, "udp_server", False))
        if signing_key is not None:
            key = bytes(signing_key)
            if len(key) != 32:
                raise ValueError(f"signing_key must be 32 bytes, got {len(key)}")
            self.link.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)
        self.signing = signing_key is not None

    # -- properties -----------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time of the next tick (s since boot): ticks / rate."""
        return self.ticks / self.rate

    @property
    def address(self) -> tuple[str, int] | None:
        """(host, port) the link listens on, for udpin/tcpin URLs (the OS-assigned port with port 0); None for
        links that do not listen (udpout, tcp, serial)."""
        if hasattr(self.link, "udp_server") and not self._udp_server:
            return None
        return link_address(self.link)

    @property
    def clients(self) -> list[tuple]:
        """UDP client addresses the rover sends to now (heard within CLIENT_TIMEOUT, or the latest one)."""
        return sorted(self.link.clients) if self._udp_server else []

    @property
    def pose(self) -> np.ndarray:
        """True (noise-free) pose (x, y, theta) in our frame."""
        return np.array(self.state[:3])

    # -- the loop -------------------------------------------------------------------------------------------
    def step_once(self) -> float:
        """Run one tick at the current simulated time; return that time."""
        k = self.ticks
        now = k / self.rate
        self._receive(now)
        while self._inbox and self._inbox[0][0] <= now + 1e-9:
            self._handle(self._inbox.popleft()[1], now)
        q = self.pose
        self.autopilot.update(q, now)
        self.command = self.autopilot.command(q)
        for severity, text in self.autopilot.texts:
            self.statustexts.append((now, text))
            self._statustext(now, severity, text)
        self.autopilot.texts.clear()
        self._telemetry(k, now)
        while self._outbox and self._outbox[0][0] <= now + 1e-9:
            self._write(self._outbox.popleft()[1])
        self.state = np.asarray(self.plant.step(now, self.state, np.asarray(self.command), self.dt), dtype=float)
        self.ticks = k + 1
        return now

    def advance(self, duration: float) -> None:
        """Run ticks without pacing until ``duration`` more seconds of simulated time have passed."""
        end = self.ticks + round(float(duration) * self.rate)
        while self.ticks < end:
            self.step_once()

    def run(self, until: float | None = None) -> None:
        """Pace ticks on ``clock`` (tick k at start + k / rate) until simulated time ``until`` or :meth:`stop`."""
        origin = self.clock() - self.time
        while not self._stop.is_set() and (until is None or self.time < until - 1e-9):
            due = origin + self.time
            wait = due - self.clock()
            if wait > 0:
                self.sleep(min(wait, 0.05))
                continue
            if -wait > 1.0:  # more than a second behind (a stalled machine): re-anchor rather than race
                logger.warning("sim-rover fell %.2f s behind; re-anchoring its clock", -wait)
                origin = self.clock() - self.time
                wait = 0.0
            self.tick_lateness.append(-wait)
            try:
                self.step_once()
            except Exception:  # one bad tick must not kill a long run
                self.counts["errors"] += 1
                logger.exception("sim-rover tick failed")

    def start(self) -> SimRover:
        """Run :meth:`run` in a daemon thread; returns self."""
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self.run, name="sim-rover", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread (if any) and close the link."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        try:
            self.link.close()
        except OSError:
            pass
        if isinstance(self.plant, Closable):  # a plant holding a resource (an FMU plant)
            self.plant.close()

    def __enter__(self) -> SimRover:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- input ----------------------------------------------------------------------------------------------
    def _reset_parser(self) -> None:
        """Forget a partial packet: on UDP every datagram holds whole packets, so a truncated one must not
        swallow the start of the next datagram (pymavlink's parser would keep waiting for its missing bytes)."""
        mav = self.link.mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = self._mavlink.HEADER_LEN_V1 + 2

    def _receive(self, now: float) -> None:
        try:
            self._read(now, hasattr(self.link, "udp_server"))
        finally:
            if self._udp_server:
                self._expire_clients(now)

    def _recv_datagram(self, now: float) -> bytes:
        """One datagram (b"" when none), noting its sender as an active client on a UDP server."""
        if not self._udp_server:
            return self.link.recv()
        try:
            data, addr = self.link.port.recvfrom(UDP_MAX_PACKET_LEN)
        except (BlockingIOError, InterruptedError, ConnectionRefusedError):
            return b""
        self._clients.pop(addr, None)
        self._clients[addr] = now  # insertion order: the most recently heard is last
        return data

    def _expire_clients(self, now: float) -> None:
        """Send only to clients heard within CLIENT_TIMEOUT, and always to the most recently heard one."""
        clients = self._clients
        for addr in [a for a, t in clients.items() if now - t > CLIENT_TIMEOUT][:max(len(clients) - 1, 0)]:
            del clients[addr]
        self.link.clients = set(clients)

    def _read(self, now: float, udp: bool) -> None:
        count = 0
        while count < MAX_MESSAGES_PER_TICK:
            try:
                if udp:  # one datagram at a time, parsed on its own
                    data = self._recv_datagram(now)
                    if not data:
                        return
                    self._reset_parser()
                    msgs = self.link.mav.parse_buffer(bytearray(data)) or []
                    if self.link.mav.buf_len() > 0:  # a truncated packet at the end of the datagram
                        self.counts["bad"] += 1
                    self._reset_parser()
                else:  # a byte stream (TCP, serial): the parser carries partial packets over
                    msg = self.link.recv_msg()
                    if msg is None:
                        return
                    msgs = [msg]
            except Exception as exc:  # a broken frame must never stop the loop
                self.counts["bad"] += 1
                count += 1
                logger.debug("receive error: %s", exc)
                continue
            for msg in msgs:
                count += 1
                self.counts["received"] += 1
                kind = msg.get_type()
                if kind == "BAD_DATA" or kind.startswith("UNKNOWN"):
                    self.counts["bad"] += 1
                    continue
                self._inbox.append((now + self.latency, msg))

    def _for_us(self, msg) -> bool:
        if msg.get_srcSystem() == self.sysid:
            return False
        target = getattr(msg, "target_system", 0)
        component = getattr(msg, "target_component", 0)
        return target in (0, self.sysid) and component in (0, self.compid)

    def _handle(self, msg, now: float) -> None:
        if not self._for_us(msg):
            self.counts["foreign"] += 1
            return
        kind = msg.get_type()
        q = self.pose
        try:
            if kind in ("COMMAND_LONG", "COMMAND_INT"):
                self._command(msg, now)
            elif kind == "SET_MODE":
                custom, sub = self.autopilot.profile.set_mode_params(msg.custom_mode)
                result = self.autopilot.set_mode(msg.base_mode, custom, sub, now)
                self._ack(msg, _MAV.MAVLINK_MSG_ID_SET_MODE, result)
            elif kind == "SET_POSITION_TARGET_LOCAL_NED":
                self.autopilot.position_target(msg, q, now)
            elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
                self.autopilot.global_target(msg, self._local(msg.lat_int * 1e-7, msg.lon_int * 1e-7), q, now)
            elif kind == "REQUEST_DATA_STREAM":
                self.streams.request_data_stream(msg.req_stream_id, msg.req_message_rate, msg.start_stop, now)
            elif kind.startswith("MISSION_"):
                self._mission(msg, now)
            elif kind == "SET_ATTITUDE_TARGET":
                self.autopilot.attitude_target(msg, q, now)
            elif kind == "PARAM_REQUEST_LIST":
                for name in self.autopilot.params:
                    self._param_value(name)
            elif kind == "PARAM_REQUEST_READ":
                # str | None here (name_at is None out of range), str in the loop above; `in` checks it
                name = msg.param_id if msg.param_index < 0 else self.autopilot.params.name_at(msg.param_index)  # type: ignore[assignment]
                if name in self.autopilot.params:
                    self._param_value(name)
            elif kind == "PARAM_SET":
                self._param_set(msg)
            else:
                return
            self.counts["handled"] += 1
        except Exception:
            self.counts["errors"] += 1
            logger.exception("handling %s failed", kind)

    def _command(self, msg, now: float) -> None:
        cmd = msg.command
        p1, p2, p3 = msg.param1, msg.param2, msg.param3
        if cmd == _MAV.MAV_CMD_DO_SET_MODE:
            result = self.autopilot.set_mode(p1, p2, p3, now)
        elif cmd == _MAV.MAV_CMD_COMPONENT_ARM_DISARM:
            result = self.autopilot.arm_disarm(p1, now)
        elif cmd == _MAV.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = self.streams.message_interval(int(p1), p2, now)
            result = ap.MAV_RESULT_ACCEPTED if ok else ap.MAV_RESULT_FAILED
        elif cmd == _MAV.MAV_CMD_REQUEST_MESSAGE:
            result = self._request_message(int(p1), now)
        elif cmd == _MAV.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result = self._request_message(_MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION, now)
        elif cmd == _MAV.MAV_CMD_GET_HOME_POSITION:
            result = self._request_message(_MAV.MAVLINK_MSG_ID_HOME_POSITION, now)
        elif cmd == _MAV.MAV_CMD_DO_REPOSITION:
            result = self._reposition(msg, now)
        else:
            result = ap.MAV_RESULT_UNSUPPORTED
        self._ack(msg, cmd, result)

    def _ack(self, msg, command: int, result: int) -> None:
        ack = self._mavlink.MAVLink_command_ack_message(command, result, 0, 0, msg.get_srcSystem(),
                                                        msg.get_srcComponent())
        self._queue(self.time, ack)

    def _reposition(self, msg, now: float) -> int:
        """MAV_CMD_DO_REPOSITION: lat/lon in x, y (1e7 integers in COMMAND_INT, degrees in COMMAND_LONG's
        param5/6); 0, 0 is DENIED as in Rover's handle_command_int_do_reposition."""
        if msg.get_type() == "COMMAND_INT":
            lat, lon = msg.x * 1e-7, msg.y * 1e-7
        else:
            lat, lon = msg.param5, msg.param6
        if (lat == 0 and lon == 0) or not (math.isfinite(lat) and math.isfinite(lon)) or abs(lat) > 90 \
                or abs(lon) > 180:
            return ap.MAV_RESULT_DENIED
        change_mode = bool(int(msg.param2) & _MAV.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE) \
            if math.isfinite(msg.param2) else False
        speed = msg.param1 if math.isfinite(msg.param1) else 0.0
        return self.autopilot.reposition(self._local(lat, lon), speed, change_mode, now)

    def _local(self, lat: float, lon: float) -> tuple[float, float]:
        """Our (x, y) of a latitude, longitude (the flat-Earth offset from home)."""
        north, east = frames.local_from_global(lat, lon, self.home)
        return float(east), float(north)

    def _mission(self, msg, now: float) -> None:
        """The mission protocol (:mod:`~nonholo_ctrl.mavlink.mission`); an item with current = 2 is a guided goto
        (GCS_MAVLINK::handle_mission_item: MISSION_ACK ACCEPTED, or ERROR when not in GUIDED)."""
        target = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_type() in ("MISSION_ITEM", "MISSION_ITEM_INT") and msg.current == 2:
            mission_type = int(getattr(msg, "mission_type", 0) or 0)
            if msg.frame not in MISSION_GLOBAL_FRAMES:
                result = _MAV.MAV_MISSION_UNSUPPORTED_FRAME
            else:
                scale = 1e-7 if msg.get_type() == "MISSION_ITEM_INT" else 1.0
                point = self._local(msg.x * scale, msg.y * scale)
                ok = self.autopilot.guided_goto(point, now)
                result = _MAV.MAV_MISSION_ACCEPTED if ok else _MAV.MAV_MISSION_ERROR
            self._queue(now, self._mavlink.MAVLink_mission_ack_message(*target, result, mission_type))
            return
        for reply in self.mission.handle(msg, target, self.home):
            self._queue(now, reply)

    def message_rate(self, msg_id: int) -> float:
        """Rate (Hz) at which message ``msg_id`` is streamed now (0 when disabled)."""
        return self.streams.rate(msg_id)

    def _request_message(self, msg_id: int, now: float) -> int:
        if msg_id == _MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self._queue(now, self._mavlink.MAVLink_autopilot_version_message(
                self.autopilot.capabilities, 0, 0, 0, 0, b"\0" * 8, b"\0" * 8, b"\0" * 8, 0, 0, 0))
            return ap.MAV_RESULT_ACCEPTED
        if msg_id in self.streams:
            msg = self._build(msg_id, now, self._measured())
            if msg is not None:
                self._queue(now, msg)
            return ap.MAV_RESULT_ACCEPTED
        return ap.MAV_RESULT_FAILED

    # -- parameters -----------------------------------------------------------------------------------------
    def _param_value(self, name: str) -> None:
        params = self.autopilot.params
        self._queue(self.time, self._mavlink.MAVLink_param_value_message(
            name.encode(), params[name], _MAV.MAV_PARAM_TYPE_REAL32, len(params), params.index(name)))

    def _param_set(self, msg) -> None:
        name = msg.param_id
        if name not in self.autopilot.params:
            logger.info("PARAM_SET of unknown parameter %r ignored", name)
            return
        try:
            self.autopilot.params.set(name, msg.param_value)
        except ValueError as exc:
            logger.info("PARAM_SET refused: %s", exc)
        self._param_value(name)  # the stored value either way, so a client sees a refusal

    # -- output ---------------------------------------------------------------------------------------------
    def _queue(self, now: float, msg) -> None:
        if self.latency > 0.0:
            self._outbox.append((now + self.latency, msg))
        else:
            self._write(msg)

    def _write(self, msg) -> None:
        try:
            self.link.mav.send(msg)
        except Exception as exc:  # a peer gone away must not stop the loop
            logger.debug("send failed: %s", exc)

    def _measured(self) -> np.ndarray:
        q = self.pose
        if self.noise > 0.0:
            q = q + self._rng.normal(0.0, self.noise, 3)
        return q

    def _velocity(self) -> tuple[float, float]:
        if self.state.shape[0] >= 5:
            return float(self.state[3]), float(self.state[4])
        return float(self.command[0]), float(self.command[1])

    def _telemetry(self, k: int, now: float) -> None:
        due = self.streams.due(now)
        period = max(1, round(self.rate))
        if k % period == 0:
            self._queue(now, self._heartbeat())
        if due:
            q = self._measured()
            for msg_id in due:
                msg = self._build(msg_id, now, q)
                if msg is not None:
                    self._queue(now, msg)

    def _statustext(self, now: float, severity: int, text: str) -> None:
        """STATUSTEXT; longer than 50 bytes it goes in chunks sharing a non-zero id (MAVLink 2 chunking)."""
        raw = text.encode()[:50 * 255]
        chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)] or [b""]
        if len(chunks) == 1:
            self._queue(now, self._mavlink.MAVLink_statustext_message(severity, chunks[0], 0, 0))
            return
        self._text_id = self._text_id % 65535 + 1
        for seq, chunk in enumerate(chunks):
            self._queue(now, self._mavlink.MAVLink_statustext_message(severity, chunk, self._text_id, seq))

    def _heartbeat(self):
        a = self.autopilot
        return self._mavlink.MAVLink_heartbeat_message(_MAV.MAV_TYPE_GROUND_ROVER, a.profile.autopilot, a.base_mode(),
                                                      a.mode, a.system_status(), 3)

    def _build(self, msg_id: int, now: float, q: np.ndarray):
        """The telemetry message ``msg_id`` at ``now`` for the measured pose ``q`` (None when there is nothing
        to report, e.g. no position target)."""
        ms = round(now * 1000.0) & 0xFFFFFFFF
        north, east, yaw = (float(c) for c in frames.ned_from_pose(q))
        v, omega = self._velocity()
        vn, ve = (float(c) for c in frames.ned_velocity(q[2], v))
        yaw_rate = float(frames.yaw_rate_from_omega(omega))
        lat, lon = frames.global_from_local(north, east, self.home)
        lat_e7, lon_e7, alt_mm = round(lat * 1e7), round(lon * 1e7), round(self.home[2] * 1000.0)
        heading_cd = round(math.degrees(yaw) * 100.0) % 36000
        mav = self._mavlink
        if msg_id == _MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            return mav.MAVLink_local_position_ned_message(ms, north, east, 0.0, vn, ve, 0.0)
        if msg_id == _MAV.MAVLINK_MSG_ID_ATTITUDE:
            return mav.MAVLink_attitude_message(ms, 0.0, 0.0, yaw, 0.0, 0.0, yaw_rate)
        if msg_id == _MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            return mav.MAVLink_global_position_int_message(ms, lat_e7, lon_e7, alt_mm, 0, round(vn * 100.0),
                                                           round(ve * 100.0), 0, heading_cd)
        if msg_id == _MAV.MAVLINK_MSG_ID_GPS_RAW_INT:
            course = round(math.degrees(math.atan2(ve, vn)) * 100.0) % 36000 if v != 0.0 else heading_cd
            return mav.MAVLink_gps_raw_int_message(round(now * 1e6), _MAV.GPS_FIX_TYPE_3D_FIX, lat_e7, lon_e7,
                                                   alt_mm, 100, 150, round(abs(v) * 100.0), course, 12)
        if msg_id == _MAV.MAVLINK_MSG_ID_VFR_HUD:
            top = self.autopilot.params[self.autopilot.profile.speed_param]
            throttle = round(100.0 * min(abs(v) / max(top, 1e-9), 1))
            return mav.MAVLink_vfr_hud_message(abs(v), abs(v), round(math.degrees(yaw)) % 360, throttle,
                                               self.home[2], 0.0)
        if msg_id == _MAV.MAVLINK_MSG_ID_EKF_STATUS_REPORT:
            return mav.MAVLink_ekf_status_report_message(EKF_FLAGS, 0.01, 0.01, 0.01, 0.01, 0.0)
        if msg_id == _MAV.MAVLINK_MSG_ID_HOME_POSITION:
            return mav.MAVLink_home_position_message(round(self.home[0] * 1e7), round(self.home[1] * 1e7), alt_mm,
                                                     0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0,
                                                     round(now * 1e6))
        if msg_id == _MAV.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED:
            return self._position_target_local(ms, q)
        if msg_id == _MAV.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT:
            point = self.autopilot.destination
            if point is None:
                return None
            t_lat, t_lon = frames.global_from_local(point[1], point[0], self.home)
            mask = _IGNORE_VEL | _IGNORE_ACC | _IGNORE_YAW | _IGNORE_RATE
            return mav.MAVLink_position_target_global_int_message(
                ms, _MAV.MAV_FRAME_GLOBAL_INT, mask, round(t_lat * 1e7), round(t_lon * 1e7), 0.0,
                0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        health = SENSORS | _MAV.MAV_SYS_STATUS_GEOFENCE
        return mav.MAVLink_sys_status_message(SENSORS, SENSORS, health, 0, 12600, -1, -1, 0, 0, 0, 0, 0, 0)

    def _position_target_local(self, ms: int, q: np.ndarray):
        """POSITION_TARGET_LOCAL_NED of the guided target, in GUIDED / OFFBOARD only (MAV_FRAME_LOCAL_NED):
        a position target as x, y (velocity ignored); a speed target as the velocity (vx, vy) of that signed
        speed along the current heading with the yaw (heading targets) or yaw rate (turn-rate targets); no
        target (stopped) as zero velocity and zero yaw rate."""
        a = self.autopilot
        if not a.guided:
            return None
        t = a.target
        mav = self._mavlink
        frame = _MAV.MAV_FRAME_LOCAL_NED
        if t is not None and t.kind == "position":
            mask = _IGNORE_VEL | _IGNORE_ACC | _IGNORE_YAW | _IGNORE_RATE
            return mav.MAVLink_position_target_local_ned_message(ms, frame, mask, t.point[1], t.point[0], 0.0,
                                                                 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        speed = 0.0 if t is None else t.speed
        vn, ve = (float(c) for c in frames.ned_velocity(q[2], speed))
        if t is not None and t.kind == "heading":
            yaw = float(frames.yaw_from_theta(t.theta))
            return mav.MAVLink_position_target_local_ned_message(
                ms, frame, _IGNORE_POS | _IGNORE_ACC | _IGNORE_RATE, 0.0, 0.0, 0.0, vn, ve, 0.0, 0.0, 0.0, 0.0,
                yaw, 0.0)
        rate = 0.0 if t is None else float(frames.yaw_rate_from_omega(t.omega))
        return mav.MAVLink_position_target_local_ned_message(
            ms, frame, _IGNORE_POS | _IGNORE_ACC | _IGNORE_YAW, 0.0, 0.0, 0.0, vn, ve, 0.0, 0.0, 0.0, 0.0, 0.0, rate)


def _refuse_busy_udp_port(url: str) -> None:
    """Raise OSError(EADDRINUSE) when a udpin URL names a fixed UDP port another socket holds (pymavlink binds
    with SO_REUSEADDR, which would silently share the port with a second rover)."""
    kind, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if kind != "udpin" or not port.isdigit() or int(port) == 0:
        return
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind((host, int(port)))
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise OSError(errno.EADDRINUSE, f"UDP port {port} is already in use") from None
    finally:
        probe.close()
