"""The bridge's drive loop: the law sampled on each new pose, the setpoint stream, the checks that end a drive and
the safe stop.

Timing: a sample runs as soon as a new pose (a LOCAL_POSITION_NED and an ATTITUDE newer than the last used) has
arrived, at most one per half period by the vehicle's clock (the pose's time_boot_ms against the last sample's)
or by ours; it is sample i = round((time_boot_ms - time_boot_ms of the first pose) x
rate) of the schedule t_i = i / rate, so a time-varying law (the path follower's hold times) keeps the vehicle's
time even when a pose is late or lost. When no new pose has come 1.5 periods after the last sample, the last
setpoint is sent again (the stream keeps its rate) as long as the pose is younger than the staleness limit.
The vehicle's clock is what keeps one late sample from delaying the next: a pose that comes less than half a period
after a late sample (by our clock) is still a new period's (by the vehicle's), and waiting for ours would make it
late too, and so on.

The per-pose path works on floats (:class:`~nonholo_ctrl.mavlink.poses.Pose`, the float
:func:`~nonholo_ctrl.mavlink.safety.saturate`). The law runs in its FMU model's C
(:class:`~nonholo_ctrl.native.step.LawStep`, a few microseconds) where ``backend`` allows it, else through
:meth:`~nonholo_ctrl.loop.ClosedLoop.step_measured` (numpy, a few hundred; the one array is the law's input); both
give the same setpoints. Log rows are formatted only when a log is written.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from nonholo_ctrl.loop import ClosedLoop
from nonholo_ctrl.mavlink.drive_log import DriveLog
from nonholo_ctrl.mavlink.options import BridgeOptions
from nonholo_ctrl.mavlink.poses import Pose, PoseTracker, wrap
from nonholo_ctrl.mavlink.safety import OtherCommander, armed, limits_in_force, saturate
from nonholo_ctrl.mavlink.session import BridgeError, Ending, Session
from nonholo_ctrl.mavlink.vehicles import VehicleProfile
from nonholo_ctrl.native.step import LawStep, select_step
from nonholo_ctrl.protocol import Law
from nonholo_ctrl.registry import plant_for, spec_of

__all__ = ["DriveLoop", "DriveResult", "Setpoint", "final_goal"]

logger = logging.getLogger(__name__)

#: COMMAND_ACK results of a command that was taken (or is being carried out).
_GOING = (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_IN_PROGRESS)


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


@dataclass(frozen=True, slots=True)
class Setpoint:
    """One setpoint sent: the (v, omega) in force after the limits and its wire encoding.

    Parameters
    ----------
    v : float
        Forward speed, m/s.
    omega : float
        Turn rate, rad/s.
    vx, vy : float
        SET_POSITION_TARGET_LOCAL_NED velocity in the profile's frame, m/s.
    yaw_rate : float
        Its yaw rate (clockwise), rad/s.
    """

    v: float
    omega: float
    vx: float
    vy: float
    yaw_rate: float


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


class DriveLoop:
    """The law on the vehicle: samples, setpoints, checks, the safe stop.

    Parameters
    ----------
    session : Session
        The vehicle's session (link, heartbeats, commands).
    poses : PoseTracker
        The poses received.
    log : DriveLog
        The drive's log.
    options : BridgeOptions
        The bridge's options.
    profile : VehicleProfile
        The vehicle's autopilot.
    law : Law or callable
        A registered cart law, or ``law(q0)`` returning one from the first pose.
    meta : dict, optional
        Extra facts for ``drive.json``.
    """

    def __init__(self, session: Session, poses: PoseTracker, log: DriveLog, options: BridgeOptions,
                 profile: VehicleProfile, law: Law | Callable[[np.ndarray], Law], meta: dict | None = None):
        self.session, self.poses, self.log, self.options, self.profile = session, poses, log, options, profile
        self.meta = {} if meta is None else meta
        self.clock = session.clock
        self.dt = 1.0 / options.rate
        self.native: LawStep | None = None  # the law's C step (set_law), None: the numpy law
        if isinstance(law, Law):
            self.set_law(law)
            self._make_law: Callable[[np.ndarray], Law] = lambda q0: law
        elif callable(law):
            self.law: Law | None = None
            self._make_law = law
        else:
            raise TypeError(f"law must be a Law or a callable law(q0), got {type(law).__name__}")
        self.user_limits = (options.max_speed, options.max_turn_rate)
        self.limits = self.user_limits
        self.heading_gain = 0.0
        self.other = OtherCommander()
        self.other_report: str | None = None
        self.warnings: list[str] = []
        self.sent: tuple[float, float] = (0.0, 0.0)
        self.ms0: int | None = None  # time_boot_ms of the first sample's pose: sample 0 of the schedule
        self.last: Pose | None = None
        self._next_zero = -math.inf

    def set_law(self, law: Law) -> None:
        """Drive ``law``: its plant model (the unicycle: what is measured), goal, closed-loop stepper and, as the
        ``backend`` option says, its C step (built or taken from the cache)."""
        self.native = select_step(self.options.backend, law, logger)
        self.law = law
        self.spec = spec_of(law)
        self.plant = plant_for(law, "unicycle")  # the model of what is measured; the vehicle is the plant
        self.goal = final_goal(law)
        self._goal = tuple(float(c) for c in self.goal)
        self.loop = ClosedLoop(self.plant, law, self.dt)

    def apply_limits(self, params: dict[str, float]) -> tuple[float, float]:
        """Set the limits in force from the vehicle's parameters (unknown: 0, negative, NaN, absurd, missing)
        and the user's; also the heading gain of a vehicle that steers by the velocity's direction. Returns
        (|v| limit, |omega| limit)."""
        p = self.profile
        self.limits = limits_in_force(params.get(p.speed_param), params.get(p.turn_rate_param), *self.user_limits)
        if p.steers_by_velocity:
            self.heading_gain = float(params.get(p.heading_gain_param, 0.0))
        return self.limits

    # -- messages -------------------------------------------------------------------------------------------
    def on_message(self, msg: Any, kind: str, now: float) -> None:
        """A message from the vehicle that the session does not handle: poses and the vehicle's target."""
        if kind == "LOCAL_POSITION_NED":
            accepted = self.poses.add_position(msg, now)
            if accepted and not self.session.starting:
                self._watch(self.other.motion(self.poses.velocity, now))
        elif kind == "ATTITUDE":
            accepted = self.poses.add_attitude(msg, now)
        else:
            if kind == "POSITION_TARGET_LOCAL_NED" and not self.session.starting:
                self._watch(self.other.target(msg, now))
            return
        if self.log.enabled:
            self.log.pose(now, msg, accepted)

    def _watch(self, report: str | None) -> None:
        if report is None:
            return
        logger.warning("warning: %s", report)
        self.warnings.append(report)
        if self.options.exclusive:
            self.other_report = report

    # -- setpoints ------------------------------------------------------------------------------------------
    def send_command(self, v: float, omega: float) -> Setpoint:
        """Send one SET_POSITION_TARGET_LOCAL_NED for (v, omega), scaled into the limits in force (ValueError, and
        nothing sent, when not finite); returns what was sent."""
        v, omega = saturate(v, omega, *self.limits)
        p = self.profile
        vx, vy, yaw_rate = p.encode(v, omega, self.heading_gain)
        sysid, compid = self.session.target or (1, 1)
        now = self.clock()
        self.session.link.mav.set_position_target_local_ned_send(
            round(now * 1000.0) & 0xFFFFFFFF, sysid, compid, p.setpoint_frame, p.setpoint_mask,
            0.0, 0.0, 0.0, vx, vy, 0.0, 0.0, 0.0, 0.0, 0.0, yaw_rate)
        self.other.sending(now, v, omega)
        return Setpoint(v, omega, vx, vy, yaw_rate)

    def stream_zeros(self, on: bool) -> None:
        """Stream zero setpoints at the control rate from the session's pump (a mode change waiting), or stop."""
        self.session.idle = self._zero_duty if on else None

    def _zero_duty(self, now: float) -> None:
        if now >= self._next_zero:
            self.send_command(0.0, 0.0)
            self._next_zero = now + self.dt

    # -- the drive ------------------------------------------------------------------------------------------
    def run(self) -> DriveResult:
        """The control loop after start-up, then the safe stop; a DriveResult (goal, signal) or BridgeError."""
        try:
            self._drive()
        except Ending as end:
            return self.finish(end)
        except Exception as exc:  # the law, the plant model, the path planner: a fault, never a runaway
            logger.exception("fault in the drive loop")
            return self.finish(Ending("fault", f"internal fault: {type(exc).__name__}: {exc}"))
        raise AssertionError("the drive loop ends only by Ending")  # pragma: no cover

    def _facts(self, q0: Pose) -> dict:
        """The facts of ``drive.json``: ``meta``, the law, rate, autopilot, target, start, goal, limits, params."""
        params = self.session.params
        return {**self.meta, "law": self.spec.name, "rate": self.options.rate, "autopilot": self.profile.name,
                "predict": self.options.predict, "backend": "numpy" if self.native is None else "c",
                "target": list(self.session.target), "start": list(q0.q),
                "goal": [float(c) for c in self.goal], "limits": list(self.limits),
                "params": {k: v if math.isfinite(v) else str(v) for k, v in params.items()}}

    def _drive(self) -> None:
        self.stream_zeros(False)
        q0 = self.poses.pose()
        if self.law is None:
            self.set_law(self._make_law(np.array(q0.q)))  # (the vehicle stands still until the first setpoint)
        self.ms0 = None  # the loop starts at the first sample's pose
        self.poses.offer_again()
        self.log.meta(self._facts(q0))
        started = last = self.clock()
        last_ms = -math.inf  # time_boot_ms of the last sample's pose
        pump, check, select, poses = self.session.pump, self.check, self.session.link.select, self.poses
        half, late, half_ms = 0.5 * self.dt, 1.5 * self.dt, 500.0 * self.dt
        while True:
            pump(0.0)
            now = self.clock()
            check(now, started)
            fresh = poses.fresh
            if fresh and (now - last >= half
                          or poses.position.time_boot_ms - last_ms >= half_ms):  # type: ignore[union-attr]
                last = now
                if self.sample(now):
                    raise Ending("goal", "goal")
                last_ms = self.last.time_boot_ms  # type: ignore[union-attr]  # set by sample
            elif now - last >= late:  # no new pose: keep the stream going with the last setpoint
                last = now
                self.send_command(*self.sent)
            else:  # until a message comes, or the pose that came may be sampled, or the stream is due
                select(min(0.002, max(last + (half if fresh else late) - now, 0.0)))

    def check(self, now: float, started: float) -> None:
        """Raise Ending for every reason the drive must end now (other than the goal)."""
        s, opts = self.session, self.options
        if s.stop.is_set():
            raise Ending("signal", s.stop_reason or "signal", s.stop_code)
        seen, hb = s.vehicle_heartbeat
        silent = now - seen
        if silent > opts.heartbeat_timeout:
            raise Ending("link", f"vehicle heartbeat lost: none for {silent:.2f} s "
                                 f"(limit {opts.heartbeat_timeout:g} s)")
        if not armed(hb):
            raise Ending("pilot", f"pilot took over: disarmed (mode {self.profile.mode_name(hb.custom_mode)})")
        if hb.custom_mode != self.profile.drive_custom_mode:
            raise Ending("pilot", f"pilot took over: mode {self.profile.mode_name(hb.custom_mode)}")
        age = self.poses.age(now)
        if age > opts.stale_after:
            raise Ending("link", f"pose stale: no LOCAL_POSITION_NED/ATTITUDE for {age:.2f} s "
                                 f"(limit {opts.stale_after:g} s)")
        if now - started > opts.max_duration:
            raise Ending("duration", f"goal not reached within {opts.max_duration:g} s")
        if self.other_report is not None:
            raise Ending("other", self.other_report)

    def _errors(self, x: float, y: float, theta: float) -> tuple[float, float]:
        gx, gy, gtheta = self._goal
        return math.hypot(x - gx, y - gy), abs(wrap(theta - gtheta))

    def sample(self, now: float) -> bool:
        """One sample on the latest pose; True when the goal is reached (nothing is sent then)."""
        pose = self.poses.pose()
        age = self.poses.age(now)
        pos_err, head_err = self._errors(pose.x, pose.y, pose.theta)
        self.last = pose
        opts = self.options
        if pos_err <= opts.position_tolerance and head_err <= opts.heading_tolerance:
            return True
        loop = self.loop
        if self.ms0 is None:
            self.ms0 = pose.time_boot_ms
            loop.reset(np.array(pose.q))
            if self.native is not None:
                self.native.reset(loop.xc[0])
        # the sample of the schedule this pose belongs to, by the vehicle's clock (time_boot_ms)
        i = max(round((pose.time_boot_ms - self.ms0) / (1000.0 * self.dt)), loop.i)
        q_law: tuple[float, ...] = pose.q
        if opts.predict:
            q_law = tuple(float(c) for c in self.plant.step(i * self.dt, np.array(q_law), np.array(self.sent),
                                                             self.dt))
        if self.native is None:
            s = loop.step_measured(np.array(q_law), i)
            t, v_law, w_law = s.t, float(s.u[0]), float(s.u[1])
        else:  # the same sample of the schedule in C (ClosedLoop keeps the index; its xc is not used)
            t = loop.claim(i)
            v_law, w_law = self.native.step(t, self.dt, q_law)
        if not (math.isfinite(v_law) and math.isfinite(w_law)):
            raise Ending("fault", f"internal fault: the law commanded ({v_law!r}, {w_law!r}) at sample {i}")
        sent = self.send_command(v_law, w_law)
        self.sent = (sent.v, sent.omega)
        if self.log.enabled:
            self.log.setpoint(now, loop.i - 1, t, pose.time_boot_ms, age, pose.q, q_law, (v_law, w_law),
                              self.sent, (sent.vx, sent.vy, sent.yaw_rate))
        return False

    # -- the safe stop --------------------------------------------------------------------------------------
    def _zeros(self) -> None:
        """Three zero setpoints, one period apart."""
        self.stream_zeros(False)
        for _ in range(3):
            self.send_command(0.0, 0.0)
            self.session.pump(self.dt)

    def _hold(self) -> str:
        """The stop mode until a HEARTBEAT shows it, zero setpoints streaming meanwhile: "hold"; "pilot" when a
        HEARTBEAT shows another mode (someone else chose it: nothing more is sent); "refused"; "unconfirmed" after
        ``command_tries`` periods or when the vehicle's HEARTBEAT is lost."""
        s, opts, p = self.session, self.options, self.profile
        hold, drive_mode = p.stop_custom_mode, p.drive_custom_mode
        do_set_mode = mavlink.MAV_CMD_DO_SET_MODE
        since = self.clock()
        s.acks = [a for a in s.acks if a.command != do_set_mode]
        self.stream_zeros(True)
        try:
            for confirmation in range(opts.command_tries):
                s.send_command(do_set_mode, confirmation, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                               *p.set_mode_params(hold))
                end = self.clock() + opts.command_period
                while self.clock() < end:
                    s.pump(0.005)
                    seen, hb = s.vehicle_heartbeat
                    if seen > since and hb.custom_mode == hold:
                        return "hold"
                    if seen > since and hb.custom_mode != drive_mode:
                        self.stream_zeros(False)
                        return "pilot"
                    ack = s.matching_ack(do_set_mode)
                    if ack is not None and ack.result not in _GOING:
                        return "refused"
                    if self.clock() - seen > opts.heartbeat_timeout:
                        return "unconfirmed"
            return "unconfirmed"
        finally:
            self.stream_zeros(False)

    def finish(self, end: Ending) -> DriveResult:
        """The safe stop for ``end``: nothing more after a pilot's takeover; else zero setpoints and (at the goal,
        a signal, or with on_exit "hold") the stop mode. Returns the DriveResult of a goal or a signal; raises
        BridgeError otherwise (also at a goal the vehicle never showed HOLD for)."""
        self.stream_zeros(False)
        if end.cause == "pilot":
            logger.error("%s: nothing more sent", end.message)
            raise BridgeError(end.message, "pilot", end.code)
        shown = "not asked"
        try:
            self._zeros()
            if end.cause == "goal" or self.options.on_exit == "hold":
                shown = self._hold()
        except Exception as exc:  # the stop itself failed (a closed socket): report the first cause
            logger.error("safe stop failed: %s", exc)
            shown = "failed"
        if shown == "pilot":
            took = f"pilot took over: mode {self.profile.mode_name(self.session.vehicle_heartbeat[1].custom_mode)}"
            if end.cause in ("goal", "signal"):
                raise BridgeError(took, "pilot")
            logger.error("%s; then %s", end.message, took)
        elif end.cause != "goal" or shown != "hold":
            logger.error("%s: zero setpoints sent, HOLD %s", end.message, shown)
        if end.cause == "goal" and shown != "hold":
            raise BridgeError(f"goal reached, but the vehicle did not show HOLD (HOLD {shown})", "refused")
        if end.cause in ("goal", "signal"):
            return self.result(end.message, end.code, shown == "hold")
        raise BridgeError(end.message, end.cause, end.code)

    def result(self, reason: str, code: int, hold: bool) -> DriveResult:
        """The DriveResult of the drive so far."""
        pose = self.last
        if pose is None and self.poses.position is not None and self.poses.attitude is not None:
            pose = self.poses.pose()
        q = np.full(3, math.nan) if pose is None else np.array(pose.q)
        pos_err, head_err = self._errors(*q) if self.law is not None else (math.nan, math.nan)
        s = self.session
        return DriveResult(reason, self.loop.i if self.ms0 is not None else 0, q, pos_err, head_err,
                           {**self.poses.ignored, **s.ignored, "bad_datagrams": s.reader.bad}, code, hold)
