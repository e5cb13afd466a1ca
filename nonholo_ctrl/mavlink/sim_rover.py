"""A simulated MAVLink 2 ground rover: one of our plants stepped at a fixed rate behind an autopilot personality.

Each tick k (simulated time t_k = k / rate, counted, never accumulated) does, in order: read every pending MAVLink
message and handle those due (commands, setpoints, parameters); run the autopilot's timeouts; compute the held
command u_k = (v, omega); send the telemetry due at t_k (pose q_k, velocity u_k); integrate q_{k+1} =
plant.step(t_k, q_k, u_k, 1 / rate). A setpoint read at tick k therefore acts on [t_k, t_k+1) and later.

:meth:`SimRover.step_once` runs one tick and :meth:`SimRover.advance` many, as fast as possible (deterministic,
for tests); :meth:`SimRover.run` paces ticks on a clock (injectable ``clock`` and ``sleep``), and
:meth:`SimRover.start` runs that in a thread.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np

from nonholo_ctrl._validation import as_finite_array, positive
from nonholo_ctrl.mavlink import autopilot as ap
from nonholo_ctrl.mavlink import frames
from nonholo_ctrl.mavlink.fmu_plant import FmuPlant
from nonholo_ctrl.mavlink.link import link_address, mavutil
from nonholo_ctrl.registry import PLANTS as REGISTERED_PLANTS

logger = logging.getLogger(__name__)

MAV_TYPE_GROUND_ROVER = 10
MAV_PARAM_TYPE_REAL32 = 9
MSG_SYS_STATUS = 1
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_GLOBAL_POSITION_INT = 33
MSG_AUTOPILOT_VERSION = 148
CMD_DO_SET_MODE = 176
CMD_COMPONENT_ARM_DISARM = 400
CMD_SET_MESSAGE_INTERVAL = 511
CMD_REQUEST_MESSAGE = 512
CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
#: Telemetry streams and their default interval (s): 1 Hz, as the issue asks.
STREAMS = (MSG_LOCAL_POSITION_NED, MSG_ATTITUDE, MSG_GLOBAL_POSITION_INT, MSG_SYS_STATUS)
DEFAULT_INTERVAL = 1.0
#: Messages read per tick at most (a burst beyond that waits for the next tick).
MAX_MESSAGES_PER_TICK = 5000
#: MAV_PROTOCOL_CAPABILITY bits announced in AUTOPILOT_VERSION, only what is implemented:
#: PARAM_FLOAT 2, SET_ATTITUDE_TARGET 128, SET_POSITION_TARGET_LOCAL_NED 256, MAVLINK2 8192.
CAPABILITIES = 2 | 128 | 256 | 8192

#: Registered plants (``nonholo_ctrl.registry.PLANTS``) the rover can drive: cart plants, input (v, omega).
PLANTS = ("unicycle", "dynamic_unicycle")


def make_plant(plant) -> object:
    """A plant from a name in :data:`PLANTS`, or a plant instance whose states start (x, y, theta) and whose
    input is (v, omega) (the Plant protocol of ``nonholo_ctrl.models``)."""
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
    """A simulated ground rover speaking MAVLink 2 as sysid 1, compid 1 on a pymavlink connection ``url``.

    ``plant``: "unicycle", "dynamic_unicycle" or a plant instance; ``start``: (x, y, theta) in our frame (x east,
    y north, theta counter-clockwise from east); ``autopilot``: "ardupilot" or "px4"; ``noise``: standard
    deviation of the Gaussian noise on reported x, y (m) and heading (rad); ``latency``: seconds each message
    waits in each direction; ``rate``: loop rate (Hz); ``signing_key``: 32-byte MAVLink 2 secret (unsigned
    packets are then rejected); ``home``: (lat, lon, alt) of the local origin; ``params``: parameter overrides.
    """

    def __init__(self, url: str, plant="unicycle", start=(0.0, 0.0, 0.0), autopilot: str = "ardupilot",
                 noise: float = 0.0, latency: float = 0.0, rate: float = 50.0, signing_key: bytes | None = None,
                 home=(59.9139, 10.7522, 0.0), params: dict[str, float] | None = None, seed: int | None = 0,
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
        # msg id -> [interval (s), start time, messages sent since start] or None when disabled; the n-th message
        # is due at start + n * interval and goes out on the first tick at or after that (so 20 Hz on a 50 Hz
        # loop alternates 3- and 2-tick gaps and averages 20 Hz exactly).
        self._streams: dict[int, list[float] | None] = {}
        for msg_id in STREAMS:
            self._set_interval(msg_id, DEFAULT_INTERVAL)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        mu = mavutil()
        self._mavlink = mu.mavlink
        self.link = mu.mavlink_connection(url, source_system=self.sysid, source_component=self.compid, input=True)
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
        """(host, port) the link listens on, for udpin/tcpin URLs (the OS-assigned port with port 0)."""
        return link_address(self.link)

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
        if isinstance(self.plant, FmuPlant):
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
        udp = hasattr(self.link, "udp_server")
        count = 0
        while count < MAX_MESSAGES_PER_TICK:
            try:
                if udp:  # one datagram at a time, parsed on its own
                    data = self.link.recv()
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
                custom = msg.custom_mode
                if self.autopilot.autopilot_type == ap.MAV_AUTOPILOT_PX4:
                    result = self.autopilot.set_mode(msg.base_mode, (custom >> 16) & 0xFF, (custom >> 24) & 0xFF, now)
                else:
                    result = self.autopilot.set_mode(msg.base_mode, custom, 0, now)
                self._ack(msg, 11, result)
            elif kind == "SET_POSITION_TARGET_LOCAL_NED":
                self.autopilot.position_target(msg, q, now)
            elif kind == "SET_ATTITUDE_TARGET":
                self.autopilot.attitude_target(msg, q, now)
            elif kind == "PARAM_REQUEST_LIST":
                for name in self.autopilot.params:
                    self._param_value(name)
            elif kind == "PARAM_REQUEST_READ":
                name = msg.param_id if msg.param_index < 0 else self.autopilot.params.name_at(msg.param_index)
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
        if cmd == CMD_DO_SET_MODE:
            result = self.autopilot.set_mode(p1, p2, p3, now)
        elif cmd == CMD_COMPONENT_ARM_DISARM:
            result = self.autopilot.arm_disarm(p1, now)
        elif cmd == CMD_SET_MESSAGE_INTERVAL:
            result = self._message_interval(int(p1), p2)
        elif cmd == CMD_REQUEST_MESSAGE:
            result = self._request_message(int(p1), now)
        elif cmd == CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result = self._request_message(MSG_AUTOPILOT_VERSION, now)
        else:
            result = ap.MAV_RESULT_UNSUPPORTED
        self._ack(msg, cmd, result)

    def _ack(self, msg, command: int, result: int) -> None:
        ack = self._mavlink.MAVLink_command_ack_message(command, result, 0, 0, msg.get_srcSystem(),
                                                        msg.get_srcComponent())
        self._queue(self.time, ack)

    # -- message intervals (GCS_Common.cpp's set_message_interval rules) -------------------------------------
    def _set_interval(self, msg_id: int, seconds: float | None) -> None:
        if seconds is None:
            self._streams[msg_id] = None
        else:
            self._streams[msg_id] = [max(float(seconds), self.dt), self.time, 0]

    def _message_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id not in STREAMS:
            return ap.MAV_RESULT_FAILED
        us = int(interval_us)
        if us == 0:
            self._set_interval(msg_id, DEFAULT_INTERVAL)
        elif us == -1:
            self._set_interval(msg_id, None)
        else:
            self._set_interval(msg_id, min(max(us, 1000), 60_000_000) * 1e-6)
        return ap.MAV_RESULT_ACCEPTED

    def message_rate(self, msg_id: int) -> float:
        """Rate (Hz) at which message ``msg_id`` is streamed now (0 when disabled)."""
        stream = self._streams.get(msg_id)
        return 0.0 if stream is None else 1.0 / stream[0]

    def _request_message(self, msg_id: int, now: float) -> int:
        if msg_id == MSG_AUTOPILOT_VERSION:
            self._queue(now, self._mavlink.MAVLink_autopilot_version_message(
                CAPABILITIES, 0, 0, 0, 0, b"\0" * 8, b"\0" * 8, b"\0" * 8, 0, 0, 0))
            return ap.MAV_RESULT_ACCEPTED
        if msg_id in STREAMS:
            self._queue(now, self._build(msg_id, now, self._measured()))
            return ap.MAV_RESULT_ACCEPTED
        return ap.MAV_RESULT_FAILED

    # -- parameters -----------------------------------------------------------------------------------------
    def _param_value(self, name: str) -> None:
        params = self.autopilot.params
        self._queue(self.time, self._mavlink.MAVLink_param_value_message(
            name.encode(), params[name], MAV_PARAM_TYPE_REAL32, len(params), params.index(name)))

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
        due = []
        for msg_id, stream in self._streams.items():
            if stream is not None and now >= stream[1] + stream[2] * stream[0] - 1e-9:
                due.append(msg_id)
                stream[2] = math.floor((now - stream[1]) / stream[0] + 1e-9) + 1
        period = max(1, round(self.rate))
        if k % period == 0:
            self._queue(now, self._heartbeat())
        if due:
            q = self._measured()
            for msg_id in due:
                self._queue(now, self._build(msg_id, now, q))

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
        return self._mavlink.MAVLink_heartbeat_message(MAV_TYPE_GROUND_ROVER, a.autopilot_type, a.base_mode(),
                                                      a.mode, a.system_status(), 3)

    def _build(self, msg_id: int, now: float, q: np.ndarray):
        ms = round(now * 1000.0) & 0xFFFFFFFF
        north, east, yaw = (float(c) for c in frames.ned_from_pose(q))
        v, omega = self._velocity()
        vn, ve = (float(c) for c in frames.ned_velocity(q[2], v))
        yaw_rate = float(frames.yaw_rate_from_omega(omega))
        mav = self._mavlink
        if msg_id == MSG_LOCAL_POSITION_NED:
            return mav.MAVLink_local_position_ned_message(ms, north, east, 0.0, vn, ve, 0.0)
        if msg_id == MSG_ATTITUDE:
            return mav.MAVLink_attitude_message(ms, 0.0, 0.0, yaw, 0.0, 0.0, yaw_rate)
        if msg_id == MSG_GLOBAL_POSITION_INT:
            lat, lon = frames.global_from_local(north, east, self.home)
            hdg = round(math.degrees(yaw) * 100.0) % 36000
            return mav.MAVLink_global_position_int_message(
                ms, round(lat * 1e7), round(lon * 1e7), round(self.home[2] * 1000.0), 0,
                round(vn * 100.0), round(ve * 100.0), 0, hdg)
        return mav.MAVLink_sys_status_message(0, 0, 0, 0, 12600, -1, -1, 0, 0, 0, 0, 0, 0)
