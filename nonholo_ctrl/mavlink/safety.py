"""What keeps the bridge safe on a real link: exit causes and codes, the limits in force, bounded setpoints, the
pose bookkeeping that rejects bad data, mode names, and the watch for someone else commanding the vehicle.

Pure bookkeeping (no sockets): :class:`nonholo_ctrl.mavlink.bridge.Bridge` feeds it and acts on its answers.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from nonholo_ctrl.mavlink import frames

#: Why a drive ended -> (exit code of ``nonholo-ctrl drive``, what it means). Signals exit 128 + the signal number.
EXIT_CODES: dict[str, tuple[int, str]] = {
    "goal": (0, "goal reached, the vehicle shows HOLD"),
    "bad_option": (2, "bad option or input (also a signing key the vehicle's packets do not match)"),
    "vehicle": (3, "no vehicle: no HEARTBEAT, parameter or COMMAND_ACK within the timeout, or several vehicles "
                   "on the link and no --target-system"),
    "refused": (4, "the vehicle refused a command (mode, arming: its MAV_RESULT) or never showed HOLD at the goal"),
    "link": (5, "link lost: pose stale or no vehicle HEARTBEAT"),
    "pilot": (6, "pilot took over: the vehicle left GUIDED / OFFBOARD or was disarmed by someone else"),
    "duration": (7, "--max-duration passed before the goal"),
    "fault": (8, "internal fault: an exception in the law or the plant model, or a non-finite command"),
    "other": (9, "someone else is commanding the vehicle (--exclusive)"),
}
SIGNAL_EXIT_BASE = 128


def exit_code(cause: str) -> int:
    """The exit code of a cause of :data:`EXIT_CODES` (ValueError for an unknown cause).

    Parameters
    ----------
    cause : str
        A key of :data:`EXIT_CODES` ("vehicle", "timeout", ...).

    Returns
    -------
    int
        The process exit code of ``cause``.
    """
    if cause not in EXIT_CODES:
        raise ValueError(f"cause must be one of {list(EXIT_CODES)}, got {cause!r}")
    return EXIT_CODES[cause][0]


def exit_code_table() -> str:
    """The exit codes as lines ``  N  meaning`` (for ``--help``).

    Returns
    -------
    str
        One line per cause of :data:`EXIT_CODES`, then the signals' line (128 + N).
    """
    lines = [f"  {code:3d}  {text}" for code, text in EXIT_CODES.values()]
    lines.append(f"  {SIGNAL_EXIT_BASE}+N  signal N (SIGINT 130, SIGTERM 143) after zero setpoints and HOLD")
    return "\n".join(lines)


# -- limits -------------------------------------------------------------------------------------------------------
#: Defaults of --max-speed (m/s) and --max-turn-rate (rad/s): the limits in force when the vehicle's are unknown.
DEFAULT_MAX_SPEED = 1.0
DEFAULT_MAX_TURN_RATE = 2.5
#: A vehicle limit above these is absurd (a misread or corrupt parameter) and counts as unknown.
ABSURD_SPEED = 100.0  # m/s
ABSURD_TURN_RATE_DEG = 3600.0  # deg/s


def vehicle_limit(value: float | None, absurd: float) -> float | None:
    """A vehicle's limit if it is usable (finite, > 0 and <= ``absurd``), else None (unknown).

    Parameters
    ----------
    value : float or None
        The vehicle parameter's value (m/s or deg/s); None: not read.
    absurd : float
        The largest believable value, in the units of ``value``.

    Returns
    -------
    float or None
        ``value`` as a float, or None when unknown.
    """
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) and 0.0 < value <= absurd else None


def limits_in_force(speed_param: float | None, turn_param_deg: float | None, max_speed: float,
                    max_turn_rate: float) -> tuple[float, float]:
    """(|v| limit m/s, |omega| limit rad/s): the smaller of the vehicle's (WP_SPEED m/s, ATC_STR_RAT_MAX deg/s or the
    PX4 equivalents; unknown when 0, negative, NaN or absurd) and the user's; always finite.

    Parameters
    ----------
    speed_param : float or None
        The vehicle's speed limit parameter, m/s (WP_SPEED, RO_SPEED_LIM); None: not read.
    turn_param_deg : float or None
        The vehicle's turn-rate limit parameter, deg/s (ATC_STR_RAT_MAX, RO_YAW_RATE_LIM); None: not read.
    max_speed : float
        The user's speed limit, m/s; finite and > 0.
    max_turn_rate : float
        The user's turn-rate limit, rad/s; finite and > 0.

    Returns
    -------
    tuple of float
        (speed limit m/s, turn-rate limit rad/s) in force.
    """
    for name, value in (("max_speed", max_speed), ("max_turn_rate", max_turn_rate)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    speed = vehicle_limit(speed_param, ABSURD_SPEED)
    turn = vehicle_limit(turn_param_deg, ABSURD_TURN_RATE_DEG)
    return (min(max_speed, math.inf if speed is None else speed),
            min(max_turn_rate, math.inf if turn is None else math.radians(turn)))


def _shrink(value: float, bound: float) -> float:
    magnitude = abs(value)
    return bound / magnitude if magnitude > bound else 1.0


def saturate(v: float, omega: float, max_speed: float, max_turn_rate: float) -> tuple[float, float]:
    """(v, omega) scaled by one factor so that |v| <= max_speed and |omega| <= max_turn_rate, keeping the curvature
    omega / v: the float twin of :func:`nonholo_ctrl.laws.bounds.bound_commands` (the same operations, so the same
    bits, without arrays); ValueError when v or omega is not finite.

    Parameters
    ----------
    v : float
        Forward speed, m/s.
    omega : float
        Turn rate, rad/s.
    max_speed : float
        Limit of |v|, m/s.
    max_turn_rate : float
        Limit of |omega|, rad/s.

    Returns
    -------
    tuple of float
        The scaled (v, omega), (m/s, rad/s).
    """
    v, omega = float(v), float(omega)
    if not (math.isfinite(v) and math.isfinite(omega)):
        raise ValueError(f"command (v, omega) must be finite, got ({v!r}, {omega!r})")
    scale = min(_shrink(v, max_speed), _shrink(omega, max_turn_rate))
    return (min(max(v * scale, -max_speed), max_speed), min(max(omega * scale, -max_turn_rate), max_turn_rate))


# -- modes --------------------------------------------------------------------------------------------------------
def armed(heartbeat: Any) -> bool:
    """True when a HEARTBEAT shows the vehicle armed.

    Parameters
    ----------
    heartbeat : pymavlink HEARTBEAT message
        Its ``base_mode`` is read.

    Returns
    -------
    bool
        Whether MAV_MODE_FLAG_SAFETY_ARMED is set.
    """
    return bool(heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


#: A POSITION_TARGET_LOCAL_NED whose x and y are not ignored carries a position target.
_POSITION_IGNORED = mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
_YAW_RATE_IGNORED = mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE


# -- someone else commanding --------------------------------------------------------------------------------------
@dataclass
class OtherCommander:
    """Watch for commands that are not the bridge's: a POSITION_TARGET_LOCAL_NED from the vehicle whose target is
    none of the setpoints sent in the last ``window`` s (a position target, or a speed or turn rate off by more than
    ``tolerance``), or a measured speed (LOCAL_POSITION_NED vx, vy) above the largest commanded in the last
    ``window`` s by more than ``tolerance`` (m/s). Either lasting longer than ``window`` (with no gap of a whole
    ``window`` between foreign readings) is reported once.

    Parameters
    ----------
    window : float, default 1.0
        Memory of the setpoints sent, and how long a foreign command must last to be reported, s.
    tolerance : float, default 0.25
        Speed (m/s) and turn-rate (rad/s) difference beyond which a target or a motion is not ours.
    reported : bool, default False
        Whether the foreign commander has been reported already.
    """

    window: float = 1.0
    tolerance: float = 0.25
    reported: bool = False

    def __post_init__(self) -> None:
        self.sent: deque[tuple[float, float, float]] = deque()  # (time, v, omega)
        self._top: deque[tuple[float, float]] = deque()  # (time, |v|) of the sent, |v| decreasing: [0] is the max
        self.since: dict[str, float] = {}  # source ("target", "motion") -> when its foreign episode began
        self.last: dict[str, float] = {}  # source -> its latest foreign reading

    def sending(self, now: float, v: float, omega: float) -> None:
        """Record a setpoint sent at ``now``."""
        self.sent.append((now, v, omega))
        top, speed = self._top, abs(v)
        while top and top[-1][1] <= speed:
            top.pop()
        top.append((now, speed))
        oldest = now - self.window
        while self.sent[0][0] < oldest:
            self.sent.popleft()
        while top[0][0] < oldest:
            top.popleft()

    def _ours(self, speed: float, omega: float | None) -> bool:
        for _, v, w in self.sent:
            if abs(abs(v) - speed) <= self.tolerance and (omega is None or abs(w - omega) <= self.tolerance):
                return True
        return False

    def target(self, msg: Any, now: float) -> str | None:
        """Take the vehicle's POSITION_TARGET_LOCAL_NED; a one-line report the first time a foreign target lasts."""
        mask = int(msg.type_mask)
        values = (msg.vx, msg.vy, msg.yaw_rate)
        if not all(math.isfinite(float(c)) for c in values) or not self.sent:
            return None
        foreign = None
        if not mask & _POSITION_IGNORED:
            foreign = f"the vehicle's target is a position ({msg.x:.2f}, {msg.y:.2f}) m"
        else:
            speed = math.hypot(msg.vx, msg.vy)
            omega = None if mask & _YAW_RATE_IGNORED else float(frames.omega_from_yaw_rate(msg.yaw_rate))
            if not self._ours(speed, omega):
                foreign = (f"the vehicle's target ({speed:.2f} m/s, "
                           f"{'-' if omega is None else f'{omega:.2f}'} rad/s) is none the bridge sent")
        return self._track("target", foreign, now)

    def motion(self, velocity: tuple[float, float] | None, now: float) -> str | None:
        """Take the vehicle's measured velocity (north, east m/s); a report when it stays too fast."""
        if velocity is None or not self.sent:
            return None
        speed = math.hypot(*velocity)
        top = self._top[0][1]  # the largest |v| sent in the window
        foreign = (f"the vehicle moves at {speed:.2f} m/s, above the {top:.2f} m/s commanded"
                   if speed > top + self.tolerance else None)
        return self._track("motion", foreign, now)

    def _track(self, source: str, foreign: str | None, now: float) -> str | None:
        """A foreign reading starts (or continues) an episode; readings that are ours end it only after a whole
        ``window`` without a foreign one (a vehicle obeying two senders alternates between them)."""
        last = self.last.get(source)
        if foreign is None:
            if last is not None and now - last > self.window:
                self.since.pop(source, None)
                self.last.pop(source, None)
            return None
        if last is None or now - last > self.window:
            self.since[source] = now
        self.last[source] = now
        start = self.since[source]
        if now - start >= self.window and not self.reported:
            self.reported = True
            return f"someone else is commanding the vehicle: {foreign} for {now - start:.1f} s"
        return None
