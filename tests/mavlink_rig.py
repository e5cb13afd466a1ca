"""Shared test rig for the MAVLink tests: a SimRover on an OS-assigned loopback port and a pymavlink client.

The client is written here (not the bridge): plain pymavlink, MAVLink 2, sysid 255 / compid 190 like a GCS.
``Rig.step`` runs simulator ticks deterministically and collects what the client received after each tick
(UDP on loopback delivers inside sendto, so nothing is in flight between ticks).
"""

from __future__ import annotations

import math
import os
import socket
import subprocess
import threading
import time
from contextlib import closing

os.environ["MAVLINK20"] = "1"  # before pymavlink's mavutil is imported anywhere

import numpy as np
from pymavlink import mavutil

from nonholo_ctrl.mavlink import SimRover

MAV = mavutil.mavlink
GCS_SYSID, GCS_COMPID = 255, 190


def free_udp_port() -> int:
    """A UDP port the OS reports free on 127.0.0.1 (only for tools that cannot bind port 0 themselves)."""
    with closing(socket.socket(socket.AF_INET, socket.SOCK_DGRAM)) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def client_for(sim: SimRover, key: bytes | None = None, sysid: int = GCS_SYSID):
    """A pymavlink client sending to the simulator's UDP port (optionally signing with ``key``)."""
    host, port = sim.address
    c = mavutil.mavlink_connection(f"udpout:{host}:{port}", source_system=sysid, source_component=GCS_COMPID)
    if key is not None:
        c.setup_signing(key, sign_outgoing=True)
    return c


class Rig:
    """A simulator and a client; every received message is kept with the simulated time of its tick."""

    def __init__(self, sim: SimRover, client):
        self.sim, self.client = sim, client
        self.log: list[tuple[float, object]] = []
        # udpout sends first, so the simulator learns where to answer.
        self.client.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def drain(self, t: float) -> list:
        """Messages waiting at the client (stamped with tick time ``t``)."""
        got = []
        while True:
            m = self.client.recv_msg()
            if m is None:
                break
            if m.get_type() != "BAD_DATA":
                got.append(m)
                self.log.append((t, m))
        return got

    def step(self, n: int = 1) -> list:
        """Run ``n`` ticks; return the messages received meanwhile."""
        got = []
        for _ in range(n):
            t = self.sim.step_once()
            got += self.drain(t)
        return got

    def command(self, command: int, *params: float, ticks: int = 1):
        """Send COMMAND_LONG, run ``ticks`` ticks, return its COMMAND_ACK (or None)."""
        p = [*params, 0, 0, 0, 0, 0, 0, 0][:7]
        self.client.mav.command_long_send(1, 1, command, 0, *p)
        acks = [m for m in self.step(ticks) if m.get_type() == "COMMAND_ACK" and m.command == command]
        return acks[-1] if acks else None

    def guided_and_armed(self, mode: float = 15.0) -> None:
        """DO_SET_MODE GUIDED and arm, asserting both ACKs are ACCEPTED."""
        ack = self.command(MAV.MAV_CMD_DO_SET_MODE, 1, mode)
        assert ack is not None and ack.result == MAV.MAV_RESULT_ACCEPTED
        ack = self.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack is not None and ack.result == MAV.MAV_RESULT_ACCEPTED

    def velocity(self, vx: float, yaw_rate: float, mask: int = 1479, frame: int = 8, vy: float = 0.0,
                 target: int = 1) -> None:
        """SET_POSITION_TARGET_LOCAL_NED with velocity (and yaw rate), default BODY_NED and mask 1479."""
        self.client.mav.set_position_target_local_ned_send(0, target, 1, frame, mask, 0, 0, 0, vx, vy, 0, 0, 0, 0,
                                                           0, yaw_rate)

    def of_type(self, kind: str, since: float = -math.inf) -> list[tuple[float, object]]:
        """(tick time, message) of every received message of type ``kind`` at or after ``since``."""
        return [(t, m) for t, m in self.log if m.get_type() == kind and t >= since - 1e-9]


def texts(rig: Rig, since: float = -math.inf) -> list[tuple[float, str]]:
    """(tick time, text) of every STATUSTEXT, chunks of one id joined (MAVLink 2 chunked STATUSTEXT)."""
    out: list[tuple[float, str]] = []
    open_id = None
    for t, m in rig.of_type("STATUSTEXT", since):
        if m.id and m.id == open_id:
            out[-1] = (out[-1][0], out[-1][1] + m.text)
        else:
            out.append((t, m.text))
        open_id = m.id or None
    return out


def pose_of(lpn, att) -> np.ndarray:
    """Our (x, y, theta) from a LOCAL_POSITION_NED and an ATTITUDE of the same tick (independent of frames.py)."""
    theta = (math.pi / 2 - att.yaw + math.pi) % (2 * math.pi) - math.pi
    return np.array([lpn.y, lpn.x, theta])


def unicycle_arc(q, v: float, omega: float, tau: float) -> np.ndarray:
    """Closed-form unicycle motion under constant (v, omega) for tau seconds (integral of (3.1))."""
    x, y, th = q
    if abs(omega) < 1e-12:
        return np.array([x + v * tau * math.cos(th), y + v * tau * math.sin(th), th])
    return np.array([x + v / omega * (math.sin(th + omega * tau) - math.sin(th)),
                     y - v / omega * (math.cos(th + omega * tau) - math.cos(th)), th + omega * tau])


def wait_for(pred, timeout: float, interval: float = 0.01):
    """Poll ``pred`` until it returns something truthy or ``timeout`` seconds pass; return its last value."""
    end = time.monotonic() + timeout
    value = pred()
    while not value and time.monotonic() < end:
        time.sleep(interval)
        value = pred()
    return value


class Background:
    """A daemon thread running ``self._run`` (which loops until ``self._stop`` is set) from ``__enter__`` to
    ``__exit__``; ``close()`` then releases the subclass's sockets."""

    def __init__(self) -> None:
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:  # pragma: no cover - every subclass has its own
        raise NotImplementedError

    def close(self) -> None:
        """Release what the subclass opened."""

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.close()


def stop_process(proc: subprocess.Popen) -> None:
    """SIGTERM (if still running), then SIGKILL after 10 s; its pipes are closed."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    for pipe in (proc.stdin, proc.stdout, proc.stderr):
        if pipe is not None:
            pipe.close()
