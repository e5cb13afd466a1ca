"""Rig for the bridge tests: the simulator or MAVProxy as real processes, a scripted vehicle, a cuttable UDP relay.

Everything is on loopback with OS-assigned ports; every process and thread started here is stopped by its
context manager, also when a test fails; every wait has a timeout.
"""

from __future__ import annotations

import csv
import math
import os
import selectors
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from mavlink_rig import MAV, Background, mavutil, stop_process

BIN = Path(sys.executable).parent
CLI = str(BIN / "nonholo-ctrl")
MAVPROXY = str(BIN / "mavproxy.py")
#: Rover limits wide enough that the laws run unsaturated (the path then equals simulate's); 0 = no limit.
UNLIMITED = ["--param", "WP_SPEED=10", "--param", "ATC_STR_RAT_MAX=0", "--param", "ATC_TURN_MAX_G=0"]
UNLIMITED_PARAMS = {"WP_SPEED": 10.0, "ATC_STR_RAT_MAX": 0.0, "ATC_TURN_MAX_G": 0.0}
#: The bridge's own limits opened to match: ATC_STR_RAT_MAX 0 is an unknown limit to the bridge, which then uses
#: --max-turn-rate (default 2.5 rad/s); the circle law from (0, 1, 0) peaks near 18.5 rad/s.
OPEN_LIMITS = ["--max-speed", "10", "--max-turn-rate", "100"]


def _first_line(proc: subprocess.Popen, timeout: float) -> str:
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    try:
        if not sel.select(timeout):
            raise TimeoutError(f"no output from {proc.args} within {timeout} s")
        return proc.stdout.readline()
    finally:
        sel.close()


@contextmanager
def sim_process(*args: str):
    """``nonholo-ctrl sim-rover`` on udpin:127.0.0.1:0 in its own process; yields (process, port)."""
    proc = subprocess.Popen([CLI, "sim-rover", "--listen", "udpin:127.0.0.1:0", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL, text=True)
    try:
        line = _first_line(proc, 30.0)
        assert "listening on udpin:127.0.0.1:" in line, line
        yield proc, int(line.split(":")[2].split()[0])
    finally:
        stop_process(proc)


@contextmanager
def mavproxy(master_port: int, out_port: int, home: Path):
    """MAVProxy routing udpout:master_port <-> udpout:out_port (the bridge listens there)."""
    env = dict(os.environ, HOME=str(home), MAVLINK20="1")
    log = (home / "mavproxy.log").open("w")
    proc = subprocess.Popen([sys.executable, MAVPROXY, f"--master=udpout:127.0.0.1:{master_port}",
                             f"--out=udpout:127.0.0.1:{out_port}", "--daemon", "--non-interactive",
                             "--streamrate=-1"], cwd=home, env=env, stdin=subprocess.DEVNULL, stdout=log,
                            stderr=subprocess.STDOUT)
    try:
        yield proc
    finally:
        stop_process(proc)
        log.close()


def drive(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    """``nonholo-ctrl drive ARGS`` to completion."""
    return subprocess.run([CLI, "drive", *args], capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def drive_process(*args: str) -> subprocess.Popen:
    """``nonholo-ctrl drive ARGS`` started (stdout and stderr as text pipes)."""
    return subprocess.Popen([CLI, "drive", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Numeric columns of a CSV log."""
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] not in ("",) else math.nan for r in rows]) for k in rows[0]
            if k != "kind"} | {"kind": np.array([r.get("kind", "") for r in rows])}


def path_distance(points: np.ndarray, reference: np.ndarray) -> float:
    """Largest distance from a point of ``points`` (n, 2) to the polyline ``reference`` (m, 2)."""
    a, b = reference[:-1], reference[1:]
    ab = b - a
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    t = np.clip(np.einsum("kij,ij->ki", points[:, None, :] - a[None], ab) / denom, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return float(np.min(np.linalg.norm(points[:, None, :] - nearest, axis=-1), axis=1).max())


def vehicle_state(port: int, timeout: float = 5.0) -> tuple[np.ndarray, object]:
    """Ask the simulator on ``port`` for its pose (REQUEST_MESSAGE) and its next HEARTBEAT: (pose, heartbeat)."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=254, source_component=190)
    try:
        conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        got: dict[str, object] = {}
        end = time.monotonic() + timeout
        for msg_id in (32, 30):
            conn.mav.command_long_send(1, 1, 512, 0, msg_id, 0, 0, 0, 0, 0, 0)
        while len(got) < 3 and time.monotonic() < end:
            m = conn.recv_match(type=["LOCAL_POSITION_NED", "ATTITUDE", "HEARTBEAT"], blocking=True, timeout=0.2)
            if m is not None and m.get_srcSystem() == 1:
                got[m.get_type()] = m
        assert len(got) == 3, f"simulator answered only {sorted(got)}"
        lpn, att = got["LOCAL_POSITION_NED"], got["ATTITUDE"]
        theta = (math.pi / 2 - att.yaw + math.pi) % (2 * math.pi) - math.pi
        return np.array([lpn.y, lpn.x, theta]), got["HEARTBEAT"]
    finally:
        conn.close()


class ScriptedVehicle(Background):
    """A stand-in autopilot written here with plain pymavlink (sysid 1, compid 1) on udpin:127.0.0.1:0.

    It heartbeats every 0.2 s as ``hb_type`` / ``hb_autopilot``, answers PARAM_REQUEST_READ (``params``),
    SET_MESSAGE_INTERVAL, DO_SET_MODE (result ``mode_result``) and ARM (``arm_result``), and while ``poses`` is
    set streams LOCAL_POSITION_NED + ATTITUDE of a fixed pose at 50 Hz. Every message received is kept with its
    arrival time (``received``); ``send_pose`` sends one pose with a chosen time_boot_ms.
    """

    def __init__(self, hb_type: int = MAV.MAV_TYPE_GROUND_ROVER, hb_autopilot: int = MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                 mode_result: int = 0, arm_result: int = 0, params: dict[str, float] | None = None,
                 sysid: int = 1, compid: int = 1):
        self.conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=sysid, source_component=compid)
        self.port = self.conn.port.getsockname()[1]
        self.hb_type, self.hb_autopilot = hb_type, hb_autopilot
        self.mode_result, self.arm_result = mode_result, arm_result
        self.params = {"WP_SPEED": 2.0, "ATC_STR_RAT_MAX": 120.0} if params is None else params
        self.mode, self.armed = 0, False
        self.poses = threading.Event()
        self.heartbeats = threading.Event()
        self.heartbeats.set()
        self.pose = (0.0, 1.0, 0.0)  # our frame
        self.ms = 0
        self.received: list[tuple[float, object]] = []
        self.last_pose_sent = -math.inf
        self._lock = threading.Lock()
        super().__init__()

    def close(self) -> None:
        """Close the connection (after the thread stopped)."""
        self.conn.close()

    def of_type(self, kind: str) -> list[tuple[float, object]]:
        """(arrival time, message) of every received message of type ``kind``."""
        with self._lock:
            return [(t, m) for t, m in self.received if m.get_type() == kind]

    def send_pose(self, ms: int, pose) -> None:
        """One LOCAL_POSITION_NED + ATTITUDE of ``pose`` (our frame) stamped ``ms``."""
        x, y, theta = pose
        with self._lock:
            self.conn.mav.local_position_ned_send(ms, y, x, 0, 0, 0, 0)
            self.conn.mav.attitude_send(ms, 0, 0, math.pi / 2 - theta, 0, 0, 0)
            self.last_pose_sent = time.monotonic()

    def _run(self) -> None:
        next_hb = next_pose = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb and self.received and self.heartbeats.is_set():  # udpin answers peers it has heard
                base = 1 | (128 if self.armed else 0) | (8 if self.mode == 15 else 0)
                with self._lock:
                    self.conn.mav.heartbeat_send(self.hb_type, self.hb_autopilot, base, self.mode, 4)
                next_hb = now + 0.2
            if self.poses.is_set() and now >= next_pose:
                self.ms += 20
                self.send_pose(self.ms, self.pose)
                next_pose = now + 0.02
            m = self.conn.recv_match(blocking=True, timeout=0.005)
            if m is None or m.get_type() == "BAD_DATA":
                continue
            with self._lock:
                self.received.append((time.monotonic(), m))
            self._answer(m)

    def _answer(self, m) -> None:
        kind = m.get_type()
        with self._lock:
            if kind == "PARAM_REQUEST_READ" and m.param_id in self.params:
                self.conn.mav.param_value_send(m.param_id.encode(), self.params[m.param_id], 9, len(self.params), 0)
            elif kind == "COMMAND_LONG":
                result = 0
                if m.command == 176:
                    result = self.mode_result
                    if result == 0:
                        self.mode = int(m.param2)
                elif m.command == 400:
                    result = self.arm_result
                    if result == 0:
                        self.armed = m.param1 == 1
                self.conn.mav.command_ack_send(m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent())
