"""The MAVLink bridge's pose -> setpoint latency on the wire, against an echo client's floor through the same socket
path, at 50 and 200 Hz, with the machine's load beside it.

The vehicle is a minimal pose source in this process (a pymavlink ``udpin`` socket on 127.0.0.1): it heartbeats as an
ArduPilot rover, answers the bridge's start-up (parameters, message intervals, GUIDED, arming) and streams
LOCAL_POSITION_NED + ATTITUDE of a fixed pose (0, 2, 0) at the rate under test. The responder runs in its own
process on ``udpout``: either ``nonholo-ctrl drive`` (the circle law to (0, 0, 0), which keeps commanding from
there; "bridge" with its default ``--backend auto``, the law's C step where a compiler is found, and
"bridge-numpy" with ``--backend numpy``, the numpy law, to show what the C step saves) or the echo client
(:func:`echo`: reads each datagram with the bridge's :class:`DatagramReader` and answers every ATTITUDE with one
SET_POSITION_TARGET_LOCAL_NED, no law). Latency: from the return of the send of a pose's
ATTITUDE (the message that completes it) to the arrival of the first setpoint after it and before the next pose;
a pose without one is unanswered. The bridge's own cost is its median minus the echo's, measured in the same run.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from nonholo_ctrl.mavlink.link import DatagramReader, mavutil
from nonholo_ctrl.mavlink.vehicles import ARDUPILOT

RATES = (50.0, 200.0)
#: the responders of each rate: the echo floor, the bridge (default backend), the bridge on the numpy law
RESPONDERS = ("echo", "bridge", "bridge-numpy")
POSE = (0.0, 2.0, 0.0)  # our frame: 2 m north of the goal, facing east


def echo(url: str, seconds: float) -> None:
    """The floor: answer every ATTITUDE on ``url`` with one SET_POSITION_TARGET_LOCAL_NED, for ``seconds``.

    Parameters
    ----------
    url : str
        pymavlink connection to the pose source, e.g. ``"udpout:127.0.0.1:PORT"``.
    seconds : float
        How long to answer, s.
    """
    link = mavutil().mavlink_connection(url, source_system=254, source_component=191)
    reader = DatagramReader(link)
    end = time.monotonic() + seconds
    next_hb = 0.0
    try:
        while time.monotonic() < end:
            now = time.monotonic()
            if now >= next_hb:
                link.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                        mavlink.MAV_STATE_ACTIVE)
                next_hb = now + 1.0
            msgs = reader.read()
            if msgs is None:
                link.select(0.005)
                continue
            for m in msgs:
                if m.get_type() == "ATTITUDE":
                    link.mav.set_position_target_local_ned_send(0, 1, 1, ARDUPILOT.setpoint_frame,
                                                                ARDUPILOT.setpoint_mask, 0, 0, 0, 0.5, 0, 0, 0, 0, 0,
                                                                0, -0.1)
    finally:
        link.close()


class PoseSource:
    """The bench's vehicle (see the module docstring); ``run`` streams until the responder exits.

    Parameters
    ----------
    rate : float
        Pose rate, Hz (one LOCAL_POSITION_NED + ATTITUDE per period).
    """

    def __init__(self, rate: float):
        self.params = {"WP_SPEED": 10.0, "ATC_STR_RAT_MAX": 3000.0}
        self.link = mavutil().mavlink_connection("udpin:127.0.0.1:0", source_system=1, source_component=1)
        self.reader = DatagramReader(self.link)
        self.port = self.link.port.getsockname()[1]
        self.rate = float(rate)
        self.mode, self.armed = 0, False
        self.pose_times: list[float] = []
        self.replies: list[float] = []

    def _answer(self, m) -> None:
        kind = m.get_type()
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            if (m.vx, m.yaw_rate) != (0.0, 0.0):
                self.replies.append(time.perf_counter())
        elif kind == "PARAM_REQUEST_READ" and m.param_id in self.params:
            self.link.mav.param_value_send(m.param_id.encode(), self.params[m.param_id], mavlink.MAV_PARAM_TYPE_REAL32,
                                           len(self.params), 0)
        elif kind == "COMMAND_LONG":
            if m.command == mavlink.MAV_CMD_DO_SET_MODE:
                self.mode = int(m.param2)
            elif m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
                self.armed = m.param1 == 1
            self.link.mav.command_ack_send(m.command, mavlink.MAV_RESULT_ACCEPTED, 0, 0, m.get_srcSystem(),
                                           m.get_srcComponent())

    def run(self, proc: subprocess.Popen, limit: float) -> None:
        """Stream poses and answer until ``proc`` exits (or ``limit`` s)."""
        x, y, theta = POSE
        period = 1.0 / self.rate
        start = time.perf_counter()
        next_pose = next_hb = start
        k = 0
        heard = False
        while proc.poll() is None and time.perf_counter() - start < limit:
            now = time.perf_counter()
            if heard and now >= next_hb:
                base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                if self.armed:
                    base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
                if self.mode == ARDUPILOT.drive_custom_mode:
                    base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
                self.link.mav.heartbeat_send(mavlink.MAV_TYPE_GROUND_ROVER, ARDUPILOT.autopilot, base, self.mode,
                                             mavlink.MAV_STATE_ACTIVE)
                next_hb += 1.0
            if heard and now >= next_pose:
                k += 1
                ms = round(k * 1000.0 * period)
                self.link.mav.local_position_ned_send(ms, y, x, 0.0, 0.0, 0.0, 0.0)
                self.link.mav.attitude_send(ms, 0.0, 0.0, math.pi / 2 - theta, 0.0, 0.0, 0.0)
                self.pose_times.append(time.perf_counter())
                next_pose = max(next_pose + period, now)
            while (msgs := self.reader.read()) is not None:
                heard = True
                for m in msgs:
                    self._answer(m)
            wait = min(next_pose, next_hb) - time.perf_counter()
            if wait > 0:
                self.link.select(min(wait, 0.002))

    def close(self) -> None:
        """Close the socket."""
        self.link.close()

    def latencies(self) -> tuple[np.ndarray, int]:
        """(latency of each answered pose (s), poses sent while the responder answered)."""
        poses, replies = np.array(self.pose_times), np.array(self.replies)
        if replies.size == 0 or poses.size < 2:
            return np.array([]), 0
        inside = poses[(poses >= replies[0] - 1.0 / self.rate) & (poses <= replies[-1])]
        nxt = np.append(inside[1:], np.inf)
        first = np.searchsorted(replies, inside)
        ok = first < replies.size
        answered = ok & (replies[np.minimum(first, replies.size - 1)] < nxt)
        return replies[first[answered]] - inside[answered], int(inside.size)


def _responder(kind: str, port: int, rate: float, seconds: float) -> subprocess.Popen:
    url = f"udpout:127.0.0.1:{port}"
    if kind == "echo":
        cmd = [sys.executable, "-m", "nonholo_ctrl.bench.bridge", "echo", url, f"{seconds:g}"]
    else:
        cmd = [sys.executable, "-m", "nonholo_ctrl.cli", "drive", "--connect", url, "--goal", "0,0,0", "--rate",
               f"{rate:g}", "--max-duration", f"{seconds:g}", "--max-speed", "10", "--max-turn-rate", "50",
               "--on-exit", "none"] + (["--backend", "numpy"] if kind == "bridge-numpy" else [])
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def measure(kind: str, rate: float, seconds: float) -> dict[str, float | np.ndarray]:
    """One run of ``kind`` ("echo" or "bridge") at ``rate`` Hz streaming for about ``seconds``.

    Parameters
    ----------
    kind : {"echo", "bridge", "bridge-numpy"}
        The responder: the echo client, ``nonholo-ctrl drive``, or ``nonholo-ctrl drive --backend numpy``.
    rate : float
        Pose (and control) rate, Hz.
    seconds : float
        How long the responder runs, s.

    Returns
    -------
    dict
        "latency": ndarray of the answered poses' latencies (s); "poses": int, poses sent while the responder
        answered; "load": float, the larger 1-minute load average of the start and the end.
    """
    source = PoseSource(rate)
    proc = _responder(kind, source.port, rate, seconds)
    load0 = os.getloadavg()[0]
    try:
        source.run(proc, seconds + 60.0)
    finally:
        if proc.poll() is None:
            proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        source.close()
    latency, poses = source.latencies()
    return {"latency": latency, "poses": poses, "load": max(load0, os.getloadavg()[0])}


def run(outdir: Path, quick: bool = False, progress: Callable[[str], None] = lambda msg: None) -> str:
    """Measure the echo floor and the bridge at each rate, write ``bridge.md`` and ``bridge.csv``, return the
    table.

    Parameters
    ----------
    outdir : Path
        Existing folder for ``bridge.md`` and ``bridge.csv``.
    quick : bool, default False
        4 s per run instead of 20 s.
    progress : callable, optional
        ``progress(message)`` before each run; default: nothing.

    Returns
    -------
    str
        The Markdown table (also in ``bridge.md``), with the bridge's own cost per rate.
    """
    seconds = 4.0 if quick else 20.0
    lines = ["| rate (Hz) | responder | poses | answered | median (ms) | p99 (ms) | load average (1 min) |",
             "|---|---|---|---|---|---|---|"]
    rows, summary = [], []
    for rate in RATES:
        medians = {}
        for kind in RESPONDERS:
            progress(f"[bridge] {kind} at {rate:g} Hz for {seconds:g} s")
            r = measure(kind, rate, seconds)
            lat = np.asarray(r["latency"]) * 1e3
            p50, p99 = (np.percentile(lat, [50, 99]) if lat.size else (math.nan, math.nan))
            share = lat.size / r["poses"] if r["poses"] else math.nan
            medians[kind] = p50
            lines.append(f"| {rate:g} | {kind} | {r['poses']} | {100 * share:.1f} % | {p50:.3f} | {p99:.3f} | "
                         f"{r['load']:.2f} |")
            rows += [(rate, kind, f"{v:.6f}") for v in lat]
        summary.append(f"{rate:g} Hz: the bridge's own cost {medians['bridge'] - medians['echo']:.3f} ms median "
                       f"(goal <= 0.5 ms; on the numpy law {medians['bridge-numpy'] - medians['echo']:.3f} ms)")
    table = "\n".join([*lines, "", "; ".join(summary) + f" ({seconds:g} s per run, {len(RESPONDERS)} runs per rate)"])
    outdir = Path(outdir)
    (outdir / "bridge.md").write_text(table + "\n")
    with (outdir / "bridge.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["rate_hz", "responder", "latency_ms"])
        writer.writerows(rows)
    return table


if __name__ == "__main__":  # the echo client's process: python -m nonholo_ctrl.bench.bridge echo URL SECONDS
    if len(sys.argv) != 4 or sys.argv[1] != "echo":
        raise SystemExit("usage: python -m nonholo_ctrl.bench.bridge echo URL SECONDS")
    echo(sys.argv[2], float(sys.argv[3]))
