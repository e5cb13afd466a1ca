"""The bridge's MAVLink session with one vehicle: the link, the vehicle's discovery by HEARTBEAT, our own
heartbeat, the COMMAND_LONG protocol (retries, matched ACKs, IN_PROGRESS, confirmation by HEARTBEAT) and parameter
reads.

:class:`Session` knows nothing of laws or poses: every message from the vehicle that it does not handle itself
(HEARTBEAT, COMMAND_ACK, PARAM_VALUE, STATUSTEXT) goes to ``on_message(msg, kind, now)``. Every MAVLink value is
pymavlink's (``ardupilotmega`` dialect); every vehicle fact is the
:class:`~nonholo_ctrl.mavlink.vehicles.VehicleProfile`'s.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from nonholo_ctrl.mavlink.drive_log import DriveLog
from nonholo_ctrl.mavlink.link import DatagramReader, mavutil
from nonholo_ctrl.mavlink.options import BridgeOptions
from nonholo_ctrl.mavlink.safety import exit_code
from nonholo_ctrl.mavlink.vehicles import VehicleProfile

__all__ = ["DISCOVERY_WINDOW", "WANTED", "BridgeError", "Ending", "Session"]

logger = logging.getLogger(__name__)

#: Seconds the bridge listens after the first vehicle HEARTBEAT for others before it commands anything (vehicles
#: heartbeat at 1 Hz), when no ``target_system`` names the vehicle.
DISCOVERY_WINDOW = 1.5
_COUNT_WORDS = {2: "two", 3: "three", 4: "four", 5: "five"}
#: The messages the session and the drive act on; with no tlog, datagrams of other messages are not decoded.
WANTED = frozenset((mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                    mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
                    mavlink.MAVLINK_MSG_ID_COMMAND_ACK, mavlink.MAVLINK_MSG_ID_PARAM_VALUE,
                    mavlink.MAVLINK_MSG_ID_STATUSTEXT))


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


class Ending(Exception):
    """The drive ends for ``cause`` with ``message`` (a signal: ``code`` set); caught by the safe stop.

    Parameters
    ----------
    cause : str
        A key of :data:`~nonholo_ctrl.mavlink.safety.EXIT_CODES`, or "signal".
    message : str
        Why, in one line.
    code : int, optional
        The exit code; None: ``exit_code(cause)``.
    """

    def __init__(self, cause: str, message: str, code: int | None = None):
        super().__init__(message)
        self.cause, self.message = cause, message
        self.code = exit_code(cause) if code is None else code


class Session:
    """One vehicle on a pymavlink connection, for the bridge.

    Parameters
    ----------
    url : str
        pymavlink connection string (checked by the caller).
    profile : VehicleProfile
        The vehicle's autopilot.
    options : BridgeOptions
        The bridge's options (target ids, timeout, command period and tries, heartbeat timeout, rate).
    log : DriveLog
        Where every packet in and out goes (when it is enabled).
    on_message : callable
        ``on_message(msg, kind, now)`` for every other message from the vehicle.
    signing_key : bytes, optional
        32-byte MAVLink 2 signing key (outgoing signed, unsigned incoming rejected); None: no signing.
    sysid : int, default 255
        Our system id.
    compid : int, default MAV_COMP_ID_ONBOARD_COMPUTER
        Our component id.
    clock : callable, default time.monotonic
        ``clock()`` -> seconds.
    """

    def __init__(self, url: str, profile: VehicleProfile, options: BridgeOptions, log: DriveLog,
                 on_message: Callable[[Any, str, float], None], signing_key: bytes | None = None,
                 sysid: int = 255, compid: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER,
                 clock: Callable[[], float] = time.monotonic):
        self.profile, self.options, self.log, self.on_message = profile, options, log, on_message
        self.sysid, self.compid, self.clock = sysid, compid, clock
        self.wanted = (options.target_system, options.target_component)
        # (system, component) of the vehicle and (arrival, message) of its latest HEARTBEAT: None until the first
        # HEARTBEAT, typed as set because every reader runs after start-up has waited for it (or checks for None)
        self.target: tuple[int, int] = None  # type: ignore[assignment]
        self.vehicle_heartbeat: tuple[float, Any] = None  # type: ignore[assignment]
        self.vehicles: dict[int, float] = {}  # system id -> when its rover HEARTBEAT was first heard
        self.ignored = {"foreign_heartbeat": 0, "foreign": 0}
        self.acks: list = []
        self.params: dict[str, float] = {}
        #: arrival times of the messages whose rate was asked for, by message id
        self.arrivals: dict[int, deque[float]] = {}
        self.stop = threading.Event()
        self.stop_reason, self.stop_code = "", 0
        self.starting = False
        #: A duty of the drive run at every pump (zero setpoints while a mode change waits), or None.
        self.idle: Callable[[float], None] | None = None
        self._next_heartbeat = -math.inf
        mu = mavutil()
        self.link = mu.mavlink_connection(url, source_system=sysid, source_component=compid)
        if signing_key is not None:
            key = bytes(signing_key)
            if len(key) != 32:
                self.link.close()
                raise ValueError(f"signing_key must be 32 bytes, got {len(key)}")
            self.link.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)
        self.signing = signing_key is not None
        self.reader = DatagramReader(self.link, None if log.enabled else WANTED)
        if log.enabled:
            self.link.mav.set_send_callback(log.raw)

    def close(self) -> None:
        """Close the link."""
        try:
            self.link.close()
        except OSError:
            pass

    # -- receiving ------------------------------------------------------------------------------------------
    def _is_vehicle(self, msg: Any) -> bool:
        if msg.type != mavlink.MAV_TYPE_GROUND_ROVER or msg.autopilot != self.profile.autopilot:
            return False
        system, component = self.wanted
        if system is not None and msg.get_srcSystem() != system:
            return False
        return msg.get_srcComponent() == (1 if component is None else component)

    def pump(self, wait: float = 0.0) -> None:
        """Handle every message waiting (blocking up to ``wait`` s for the first), and the background duties."""
        deadline = self.clock() + wait
        read, log = self.reader.read, self.log
        while True:
            self._background()
            msgs = read()
            if msgs is None:
                remaining = deadline - self.clock()
                if remaining <= 0:
                    return
                self.link.select(min(remaining, 0.005))
                continue
            now = self.clock()
            for msg in msgs:
                if log.enabled:
                    log.raw(msg)
                self._handle(msg, now)

    def _handle(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "HEARTBEAT":
            if self._is_vehicle(msg):
                self.vehicles.setdefault(source[0], now)
                if self.target is None:
                    self.target = source
                if source == self.target:
                    self.vehicle_heartbeat = (now, msg)
            else:
                self.ignored["foreign_heartbeat"] += 1
            return
        if source != self.target:
            self.ignored["foreign"] += 1
            return
        times = self.arrivals.get(msg.get_msgId())
        if times is not None:
            times.append(now)
        if kind == "COMMAND_ACK":
            self.acks.append(msg)
        elif kind == "PARAM_VALUE":
            self.params[msg.param_id] = float(msg.param_value)
        elif kind == "STATUSTEXT":
            logger.info("vehicle: %s", msg.text)
        else:
            self.on_message(msg, kind, now)

    def _background(self) -> None:
        now = self.clock()
        if now >= self._next_heartbeat:
            self.link.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                         mavlink.MAV_STATE_ACTIVE)
            self._next_heartbeat = now + 1.0
        if self.idle is not None:
            self.idle(now)

    def check_stop(self, what: str) -> None:
        """During start-up, raise :class:`Ending` ("signal") when a stop was asked for while waiting for ``what``."""
        if self.starting and self.stop.is_set():
            raise Ending("signal", f"stopped ({self.stop_reason or 'signal'}) during start-up, waiting for {what}",
                         self.stop_code)

    def wait_for(self, what: str, ready: Callable[[], object], timeout: float | None = None,
                 cause: str = "vehicle") -> Any:
        """Pump until ``ready()`` returns something truthy and return it; BridgeError (``cause``) after
        ``timeout`` (default the option's)."""
        limit = self.options.timeout if timeout is None else timeout
        end = self.clock() + limit
        while True:
            self.check_stop(what)
            found = ready()
            if found:
                return found
            if self.clock() >= end:
                raise BridgeError(f"no {what} within {limit:g} s{self.signing_hint()}", cause)
            self.pump(0.01)

    def signing_hint(self) -> str:
        """" (N packets signed with another key: ...)" when signed packets failed our key, else ""."""
        signing = getattr(self.link.mav, "signing", None)
        bad = getattr(signing, "badsig_count", 0) if self.signing else 0
        return f" ({bad} packets signed with another key: not the vehicle's key)" if bad else ""

    # -- the vehicle ----------------------------------------------------------------------------------------
    def find_vehicle(self) -> None:
        """Wait for the vehicle's HEARTBEAT; without ``target_system`` listen DISCOVERY_WINDOW s more and refuse a
        link with several vehicles (BridgeError)."""
        who = "" if self.wanted[0] is None else f" system {self.wanted[0]}"
        try:
            self.wait_for(f"HEARTBEAT from a {self.profile.label} ground rover{who} (MAV_TYPE_GROUND_ROVER)",
                          lambda: self.vehicle_heartbeat)
        except BridgeError as exc:
            raise BridgeError(str(exc), "bad_option" if self.signing_hint() else "vehicle") from None
        if self.wanted[0] is not None:
            return
        first = min(self.vehicles.values())
        while self.clock() < first + DISCOVERY_WINDOW:
            self.pump(0.01)
        if len(self.vehicles) > 1:
            ids = sorted(self.vehicles)
            count = _COUNT_WORDS.get(len(ids), str(len(ids)))
            raise BridgeError(f"{count} vehicles on this link: sysid {', '.join(map(str, ids))}; name one with "
                              f"--target-system", "vehicle")

    def read_params(self, names: tuple[str, ...]) -> dict[str, float]:
        """PARAM_REQUEST_READ of ``names``, repeated every command period until the timeout (BridgeError naming
        the missing ones); returns every parameter read so far."""
        end = self.clock() + self.options.timeout
        while not all(n in self.params for n in names):
            if self.clock() >= end:
                missing = [n for n in names if n not in self.params]
                raise BridgeError(f"vehicle did not answer PARAM_REQUEST_READ for {', '.join(missing)} within "
                                  f"{self.options.timeout:g} s", "vehicle")
            for n in names:
                if n not in self.params:
                    self.link.mav.param_request_read_send(*self.target, n.encode(), -1)
            try:
                self.wait_for("PARAM_VALUE", lambda: all(n in self.params for n in names),
                              min(self.options.command_period, max(end - self.clock(), 0.0)))
            except BridgeError:
                continue
        return self.params

    def stream(self, msg_id: int, rate: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL for ``msg_id`` at ``rate`` Hz; done when the ACK comes or the message
        streams at more than half the rate (unanswered: a warning, the pose stream decides)."""
        self.arrivals.setdefault(msg_id, deque(maxlen=256))
        self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, f"SET_MESSAGE_INTERVAL({msg_id})", msg_id, 1e6 / rate,
                     shown=lambda: self._streaming(msg_id, rate), required=False)

    def confirm_stream(self, msg_id: int, rate: float) -> None:
        """Once the vehicle streams (the end of start-up): wait up to one command period for ``msg_id`` at more
        than half of ``rate``; if it is not there, ask again until it shows, an ACK alone not counting. An ACK
        cannot count here: COMMAND_ACK does not say which message it is for, so a late or duplicated ACK of the
        previous SET_MESSAGE_INTERVAL (another message id) passes for this one when its COMMAND_LONG was lost,
        leaving the message at the vehicle's default rate (1 Hz: a pose stale after 1 s)."""
        try:
            self.wait_for(f"message {msg_id} at {rate:g} Hz", lambda: self._streaming(msg_id, rate),
                          self.options.command_period, cause="link")
        except BridgeError:
            logger.warning("message %d not at %g Hz: SET_MESSAGE_INTERVAL again", msg_id, rate)
            self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, f"SET_MESSAGE_INTERVAL({msg_id})", msg_id,
                         1e6 / rate, shown=lambda: self._streaming(msg_id, rate), required=False,
                         ack_suffices=False)

    def _streaming(self, msg_id: int, rate: float, span: float = 0.5) -> bool:
        """True when ``msg_id`` arrived at more than half of ``rate`` over the last ``span`` s (at least 3)."""
        now, times = self.clock(), self.arrivals[msg_id]
        return sum(1 for t in times if t > now - span) >= max(3.0, 0.5 * rate * span)

    # -- commands -------------------------------------------------------------------------------------------
    def matching_ack(self, command: int) -> Any:
        """The first COMMAND_ACK received for ``command`` addressed to us (or to everyone), removed; else None."""
        for ack in self.acks:
            to_system, to_component = getattr(ack, "target_system", 0), getattr(ack, "target_component", 0)
            if ack.command == command and to_system in (0, self.sysid) and to_component in (0, self.compid):
                self.acks.remove(ack)
                return ack
        return None

    def send_command(self, command: int, confirmation: int, *params: float) -> None:
        """One COMMAND_LONG to the vehicle (seven params, zero-filled)."""
        p = [*params, 0, 0, 0, 0, 0, 0, 0][:7]
        self.link.mav.command_long_send(*self.target, command, confirmation, *p)

    def command(self, command: int, what: str, *params: float, shown: Callable[[], bool] | None = None,
                required: bool = True, ack_suffices: bool = True) -> bool:
        """COMMAND_LONG by the command protocol: sent up to ``command_tries`` times ``command_period`` apart with
        ``confirmation`` 0, 1, ...; done at an ACCEPTED COMMAND_ACK (IN_PROGRESS: wait on, up to ``timeout``;
        without ``ack_suffices`` the ACK only means "received" and ``shown()`` decides) or when ``shown()`` (the
        effect is seen). BridgeError naming the MAV_RESULT on a refusal; on silence BridgeError when ``required``,
        else False."""
        opts = self.options
        self.acks = [a for a in self.acks if a.command != command]
        for confirmation in range(opts.command_tries):
            self.send_command(command, confirmation, *params)
            end = self.clock() + opts.command_period
            while True:
                self.check_stop(what)
                ack = self.matching_ack(command)
                if ack is not None and ack.result == mavlink.MAV_RESULT_IN_PROGRESS:
                    logger.info("%s in progress (%s %%)", what, getattr(ack, "progress", 0))
                    end = max(end, self.clock() + opts.timeout)
                elif ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED:
                    if ack_suffices:
                        return True
                elif ack is not None:
                    entry = mavlink.enums["MAV_RESULT"].get(ack.result)
                    name = entry.name.removeprefix("MAV_RESULT_") if entry is not None else "unknown"
                    raise BridgeError(f"vehicle refused {what}: MAV_RESULT {ack.result} ({name})", "refused")
                if shown is not None and shown():
                    return True
                if self.clock() >= end:
                    break
                self.pump(0.005)
        if required:
            raise BridgeError(f"no COMMAND_ACK for {what} after {opts.command_tries} tries "
                              f"{opts.command_period:g} s apart{self.signing_hint()}", "vehicle")
        logger.warning("%s for %s after %d tries", "no COMMAND_ACK" if ack_suffices else "no effect seen", what,
                       opts.command_tries)
        return False

    def shown_since(self, since: float, holds: Callable[[Any], bool]) -> Callable[[], bool]:
        """A test: has a HEARTBEAT after ``since`` shown ``holds(heartbeat)``?"""
        return lambda: self.vehicle_heartbeat[0] > since and holds(self.vehicle_heartbeat[1])

    def confirm(self, what: str, since: float, holds: Callable[[Any], bool]) -> None:
        """Wait (``timeout``) for a HEARTBEAT after ``since`` that shows ``what`` (BridgeError "refused")."""
        try:
            self.wait_for(f"HEARTBEAT showing {what}", self.shown_since(since, holds))
        except BridgeError:
            hb = self.vehicle_heartbeat[1]
            raise BridgeError(f"vehicle acknowledged {what} but its HEARTBEAT does not show it within "
                              f"{self.options.timeout:g} s (custom_mode {hb.custom_mode}, base_mode {hb.base_mode})",
                              "refused") from None

    def set_mode(self, custom_mode: int, name: str) -> None:
        """MAV_CMD_DO_SET_MODE to ``custom_mode`` (the profile's encoding), confirmed by a HEARTBEAT."""
        since = self.clock()
        holds = lambda hb: hb.custom_mode == custom_mode  # noqa: E731
        self.command(mavlink.MAV_CMD_DO_SET_MODE, f"mode {name}", mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                     *self.profile.set_mode_params(custom_mode), shown=self.shown_since(since, holds))
        self.confirm(f"mode {name}", since, holds)
