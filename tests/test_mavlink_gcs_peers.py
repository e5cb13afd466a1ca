"""Off-the-shelf ground stations against the simulated rover in real time: DroneKit, MAVSDK and MAVProxy as real
processes (each stopped also on failure), loopback only, OS-assigned ports, every wait bounded (timing.scaled)."""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mavlink_rig import MAV, mavutil, stop_process, wait_for
from scenarios import side_by_side
from test_mavlink_peers import MAVPROXY, _command, _recv, live_rover  # noqa: F401  (live_rover: the fixture)
from timing import scaled

from nonholo_ctrl.mavlink import SimRover
from nonholo_ctrl.mavlink.frames import global_from_local, local_from_global
from nonholo_ctrl.mavlink.sim_rover import CLIENT_TIMEOUT

HERE = Path(__file__).resolve().parent
HOME = (47.3977, 8.5456, 488.0)


def _run_client(script: str, port: int, target_ne: tuple[float, float]) -> dict:
    lat, lon = global_from_local(*target_ne, HOME)
    proc = subprocess.run([sys.executable, str(HERE / script), str(port), repr(lat), repr(lon)],
                          capture_output=True, text=True, timeout=scaled(150))
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_dronekit_wait_ready_goto_and_velocity_timeout(live_rover):  # noqa: F811
    rover = live_rover(home=HOME)
    target = (12.0, -8.0)  # north, east (m)
    out = _run_client("dronekit_client.py", rover.address[1], target)
    assert out["mode"] == "MANUAL" and out["heading"] == 90 and out["is_armable"] and out["gps_fix"] == 3
    assert out["global_frame"] == pytest.approx([HOME[0], HOME[1], HOME[2]], abs=1e-6)
    assert out["home"] == pytest.approx(list(HOME), abs=1e-5) and out["mission_count"] == 0  # item 0 is home
    assert out["guided"] and out["armed"] and out["reached"]
    assert out["distance"] <= 2.5  # WP_RADIUS 2 m plus what a 4 Hz GLOBAL_POSITION_INT lags
    north, east = local_from_global(*out["arrived_at"], HOME)  # where DroneKit saw it stop
    assert math.hypot(north - target[0], east - target[1]) <= 2.0 + 0.5  # WP_RADIUS, float32 degrees (0.42 m)
    assert out["moving_after_setpoints"] == pytest.approx(1.0, abs=1e-6)
    assert out["stopped"] and 2.9 <= out["stopped_after"] <= 3.0 + scaled(0.8)  # GUID_TIMEOUT 3 s
    assert out["mode_after_stop"] == "GUIDED"
    assert rover.counts["errors"] == 0


def _latlon(rover) -> tuple[float, float]:
    q = rover.pose
    return global_from_local(q[1], q[0], rover.home)


def _mavsdk_gcs_session(autopilot: str) -> None:
    rover = SimRover("udpin:127.0.0.1:0", autopilot=autopilot, home=HOME).start()
    try:
        _mavsdk_gcs_session_on(rover, autopilot)
    finally:
        rover.stop()


def _mavsdk_gcs_session_on(rover: SimRover, autopilot: str) -> None:
    target = (-8.0, 12.0)
    out = _run_client("mavsdk_gcs_client.py", rover.address[1], target)
    assert all(out["health"].values()), out["health"]
    assert out["home"] == pytest.approx(list(HOME), abs=1e-4)
    assert out["position"] == pytest.approx(list(HOME), abs=1e-4) and out["heading"] == pytest.approx(90.0)
    assert out["armed"] and out["flight_mode_offboard"] == "OFFBOARD"
    assert out["offboard_velocity_ned"] == pytest.approx([0.0, 0.8], abs=1e-6)  # facing east
    assert out["goto_reached"] and out["goto_distance"] < 2.5
    # ArduPilot goes to the point in GUIDED (MAVSDK shows it as OFFBOARD), PX4 in Hold
    assert out["flight_mode_goto"] == ("OFFBOARD" if autopilot == "ardupilot" else "HOLD")
    north, east = local_from_global(*_latlon(rover), HOME)
    radius = rover.autopilot.arrival_radius()
    assert math.hypot(north - target[0], east - target[1]) <= radius + 0.05


mavsdk_gcs_sessions = side_by_side("mavsdk_gcs_sessions", "test_mavsdk_telemetry_offboard_and_goto_location",
                                   "autopilot", _mavsdk_gcs_session)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_mavsdk_telemetry_offboard_and_goto_location(mavsdk_gcs_sessions, autopilot):
    """MAVSDK telemetry (home, health, position, heading), offboard velocity and goto_location against ArduPilot
    and PX4 rovers (both sessions side by side)."""
    mavsdk_gcs_sessions.result(autopilot)


def test_mavproxy_wp_list_and_streamrate(live_rover, tmp_path):  # noqa: F811
    rover = live_rover(home=HOME)
    client = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=254, source_component=190)
    cport = client.port.getsockname()[1]
    env = dict(os.environ, HOME=str(tmp_path), MAVLINK20="1")
    log_path = tmp_path / "mavproxy.log"
    log = log_path.open("w")
    proc = subprocess.Popen([sys.executable, str(MAVPROXY), f"--master=udpout:127.0.0.1:{rover.address[1]}",
                             f"--out=udpout:127.0.0.1:{cport}", "--streamrate=-1"], cwd=tmp_path, env=env,
                            stdin=subprocess.PIPE, stdout=log, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_for(lambda: "online system 1" in log_path.read_text(), scaled(30)), log_path.read_text()
        proc.stdin.write("wp list\n")
        proc.stdin.flush()
        assert wait_for(lambda: "Saved 1 waypoints" in log_path.read_text(), scaled(15)), log_path.read_text()
        line = next(x for x in log_path.read_text().splitlines() if x.startswith("16 0 "))
        assert [float(v) for v in line.split()[2:5]] == pytest.approx(list(HOME))  # item 0: home
        proc.stdin.write("set streamrate 10\n")
        proc.stdin.flush()
        assert wait_for(lambda: rover.message_rate(MAV.MAVLINK_MSG_ID_ATTITUDE) == 10.0, scaled(10))
        # measured at the client, in the rover's own time stamps: 10 ATTITUDE per simulated second
        stamps: list[int] = []
        end = time.monotonic() + scaled(10)
        while time.monotonic() < end and (len(stamps) < 3 or stamps[-1] - stamps[2] < 2000):
            m = _recv(client, "ATTITUDE", 0.5)
            if m is not None:
                stamps.append(m.time_boot_ms)
        window = [s for s in stamps[2:] if s - stamps[2] < 2000]  # the first two may predate the change
        assert len(window) == 20, stamps
        text = log_path.read_text()
        assert "fence breach" not in text and "GPS lock" in text
    finally:
        stop_process(proc)
        proc.stdin.close()
        log.close()
        client.close()


def test_telemetry_keeps_its_rate_after_400_source_ports(live_rover):  # noqa: F811
    rover = live_rover()
    host, port = rover.address
    conn = mavutil.mavlink_connection(f"udpout:{host}:{port}", source_system=255, source_component=190)
    socks: list[socket.socket] = []
    try:
        conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        for msg_id in (MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, MAV.MAVLINK_MSG_ID_ATTITUDE):
            assert _command(conn, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 20_000).result == 0
        hb = bytes(conn.mav.heartbeat_encode(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(conn.mav))
        for i in range(400):  # 400 source ports, each heard once (a GCS restarted 400 times, a port scan)
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            socks.append(s)
            s.bind(("127.0.0.1", 0))
            s.sendto(hb, (host, port))
            if i % 50 == 49:
                time.sleep(0.02)
        assert wait_for(lambda: len(rover.clients) > 300, scaled(5))
        # the active client keeps talking at 2 Hz; the 400 go silent and expire after CLIENT_TIMEOUT
        end = time.monotonic() + scaled(CLIENT_TIMEOUT + 10)
        while time.monotonic() < end and len(rover.clients) > 1:
            conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            _recv(conn, "HEARTBEAT", 0.5)
        assert rover.clients == [("127.0.0.1", conn.port.getsockname()[1])]
        while conn.recv_msg() is not None:  # drop the backlog
            pass
        t0, n, first, last = time.monotonic(), 0, None, None
        while time.monotonic() - t0 < scaled(2.0):
            m = _recv(conn, "LOCAL_POSITION_NED", 0.2)
            if m is not None:
                n += 1
                first = m.time_boot_ms if first is None else first
                last = m.time_boot_ms
        wall = time.monotonic() - t0
        assert n >= 0.85 * 50 * wall  # at least 42.5 of its 50 Hz, measured on the wall clock
        assert (last - first) / (n - 1) == pytest.approx(20.0, abs=0.5)  # every tick's message arrived
    finally:
        for s in socks:
            s.close()
        conn.close()
