"""The simulator in real time (its thread) against independent peers: MAVProxy as a router, MAVSDK as a client.

Both peers are real processes started and stopped here; everything is on loopback with OS-assigned ports (the
simulator and the test client bind port 0 and the peers are told those ports). Assertions on wall-clock timing
are loose (a shared 2-core machine); the exact timing is asserted by the deterministic tests.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from mavlink_rig import MAV, mavutil, stop_process, wait_for
from scenarios import side_by_side
from timing import scaled

from nonholo_ctrl.mavlink import SimRover
from nonholo_ctrl.mavlink.frames import local_from_global
from nonholo_ctrl.mavlink.link import link_address

HERE = Path(__file__).resolve().parent
MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


@pytest.fixture
def live_rover():
    rovers: list[SimRover] = []

    def make(**kwargs) -> SimRover:
        rover = SimRover("udpin:127.0.0.1:0", **kwargs)
        rovers.append(rover)
        return rover.start()

    try:
        yield make
    finally:
        for rover in rovers:
            rover.stop()


def _recv(conn, kind: str, timeout: float, cond=lambda m: True):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = conn.recv_match(type=kind, blocking=True, timeout=max(0.01, end - time.monotonic()))
        if m is not None and m.get_srcSystem() == 1 and cond(m):
            return m
    return None


def _command(conn, command: int, *params: float, timeout: float = 5.0):
    p = [*params, 0, 0, 0, 0, 0, 0, 0][:7]
    conn.mav.command_long_send(1, 1, command, 0, *p)
    return _recv(conn, "COMMAND_ACK", timeout, lambda m: m.command == command)


def test_real_time_loop_direct_client(live_rover):
    """The paced loop: 50 Hz telemetry on request, setpoints move it, it stops ~3 s after the last one."""
    rover = live_rover(start=(0.0, 0.0, 0.0))
    host, port = rover.address
    conn = mavutil.mavlink_connection(f"udpout:{host}:{port}", source_system=255, source_component=190)
    try:
        conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = _recv(conn, "HEARTBEAT", 5.0, lambda m: m.type == MAV.MAV_TYPE_GROUND_ROVER)
        assert hb is not None and hb.autopilot == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert _command(conn, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 32, 20_000).result == MAV.MAV_RESULT_ACCEPTED
        assert _command(conn, MAV.MAV_CMD_DO_SET_MODE, 1, 15).result == MAV.MAV_RESULT_ACCEPTED
        assert _command(conn, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == MAV.MAV_RESULT_ACCEPTED
        first = _recv(conn, "LOCAL_POSITION_NED", 2.0)
        stamps = []
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            conn.mav.set_position_target_local_ned_send(0, 1, 1, 8, 1479, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0)
            m = _recv(conn, "LOCAL_POSITION_NED", 0.05)
            if m is not None:
                stamps.append(m.time_boot_ms)
        last_sent = time.monotonic()
        assert len(stamps) > 10
        spacing = [b - a for a, b in itertools.pairwise(stamps)]
        assert min(spacing) == 20  # consecutive ticks of a 50 Hz stream are 20 ms apart in sim time
        moving = _recv(conn, "LOCAL_POSITION_NED", 1.0, lambda m: m.vy > 0.99)
        assert moving is not None and moving.y > first.y + 0.5
        stop = _recv(conn, "LOCAL_POSITION_NED", 6.0, lambda m: m.vy == 0.0)
        assert stop is not None
        assert time.monotonic() - last_sent == pytest.approx(3.0, abs=0.5)
        assert wait_for(lambda: rover.statustexts, scaled(1.0))[0][1] == "target not received last 3.0 secs, stopping"
        assert rover.autopilot.mode == 15
    finally:
        conn.close()


def test_mavproxy_routes_between_rover_and_client(live_rover, tmp_path):
    rover = live_rover(start=(1.0, 2.0, math.pi / 2))
    client = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190)
    cport = link_address(client)[1]
    env = dict(os.environ, HOME=str(tmp_path), MAVLINK20="1")
    log = (tmp_path / "mavproxy.log").open("w")
    proc = subprocess.Popen([sys.executable, str(MAVPROXY), f"--master=udpout:127.0.0.1:{rover.address[1]}",
                             f"--out=udpout:127.0.0.1:{cport}", "--daemon", "--non-interactive", "--streamrate=-1"],
                            cwd=tmp_path, env=env, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
    try:
        hb = _recv(client, "HEARTBEAT", 30.0, lambda m: m.type == MAV.MAV_TYPE_GROUND_ROVER)
        assert hb is not None, (tmp_path / "mavproxy.log").read_text()[-2000:]
        assert hb.custom_mode == 0
        # the client's udpin answers MAVProxy's --out socket, which forwards to the rover
        assert _command(client, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 32, 50_000).result == MAV.MAV_RESULT_ACCEPTED
        assert rover.message_rate(32) == pytest.approx(20.0)
        assert _command(client, MAV.MAV_CMD_DO_SET_MODE, 1, 15).result == MAV.MAV_RESULT_ACCEPTED
        assert _command(client, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == MAV.MAV_RESULT_ACCEPTED
        assert _recv(client, "HEARTBEAT", 3.0, lambda m: m.custom_mode == 15 and m.base_mode & 128) is not None
        start = _recv(client, "LOCAL_POSITION_NED", 3.0)
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:
            client.mav.set_position_target_local_ned_send(0, 1, 1, 8, 1479, 0, 0, 0, 0.8, 0, 0, 0, 0, 0, 0, 0)
            time.sleep(0.1)
        moved = _recv(client, "LOCAL_POSITION_NED", 2.0, lambda m: m.x > start.x + 0.5)
        assert moved is not None  # heading north (theta = pi/2): NED x grows
        assert moved.vx == pytest.approx(0.8, abs=1e-6) and abs(moved.y - 1.0) < 1e-6
        assert rover.counts["handled"] >= 4 + 10
        assert rover.counts["errors"] == 0
    finally:
        stop_process(proc)
        log.close()
        client.close()


def _mavsdk_session(autopilot: str) -> None:
    rover = SimRover("udpin:127.0.0.1:0", autopilot=autopilot, home=(47.3977, 8.5456, 488.0)).start()
    try:
        _mavsdk_session_on(rover, autopilot)
    finally:
        rover.stop()


def _mavsdk_session_on(rover: SimRover, autopilot: str) -> None:
    seen: set[tuple[int, bool]] = set()
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            seen.add((rover.autopilot.mode, rover.autopilot.armed))
            time.sleep(0.01)

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        proc = subprocess.run([sys.executable, str(HERE / "mavsdk_client.py"), str(rover.address[1])],
                              capture_output=True, text=True, timeout=scaled(60))
    finally:
        done.set()
        watcher.join(timeout=scaled(5))
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["armed_after_arm"] and out["offboard_active"] and out["flight_mode"] == "OFFBOARD"
    assert out["position_before"] == pytest.approx([47.3977, 8.5456], abs=1e-7)
    offboard_mode = 6 << 16 if autopilot == "px4" else 15
    assert (offboard_mode, True) in seen  # MAVSDK's mode switch reached the rover (GUIDED for ArduPilot)
    north, east, vn, ve = out["ned"]
    assert (vn, ve) == pytest.approx((0.0, 0.5), abs=1e-6)  # set_velocity_body(0.5 forward), facing east
    assert east > 0.3 and north == pytest.approx(0.0, abs=1e-6)
    n2, e2 = local_from_global(*out["position_after"], (47.3977, 8.5456, 488.0))
    assert (n2, e2) == pytest.approx((0.0, east), abs=0.02)  # GLOBAL_POSITION_INT agrees with LOCAL_POSITION_NED
    assert out["flight_mode_after_hold"] == "HOLD" and not out["armed_after_disarm"]
    assert not rover.autopilot.armed and rover.autopilot.mode != offboard_mode


mavsdk_sessions = side_by_side("mavsdk_sessions", "test_mavsdk_connects_arms_switches_mode_reads_position",
                               "autopilot", _mavsdk_session)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_mavsdk_connects_arms_switches_mode_reads_position(mavsdk_sessions, autopilot):
    """MAVSDK (a real process) connects, arms, switches to offboard, drives and holds (both sessions side by
    side)."""
    mavsdk_sessions.result(autopilot)
