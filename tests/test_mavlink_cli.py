"""``nonholo-ctrl sim-rover``: a real process on an OS-assigned port; bad values give one line and exit 2."""

from __future__ import annotations

import math
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from mavlink_rig import MAV, free_udp_port, mavutil, stop_process
from timing import scaled

from nonholo_ctrl.cli import build_parser, main
from nonholo_ctrl.mavlink import SimRover
from nonholo_ctrl.mavlink.frames import local_from_global

EXE = str(Path(sys.executable).parent / "nonholo-ctrl")


@pytest.mark.parametrize(("args", "message"), [
    (["--start", "1,2"], "--start must be 3 comma-separated numbers, got '1,2'"),
    (["--start", "1,2,nan"], "--start must be 3 comma-separated numbers"),
    (["--rate", "0"], "--rate must be a positive number, got '0'"),
    (["--noise", "-1"], "--noise must be a non-negative number, got '-1'"),
    (["--latency", "x"], "--latency must be a non-negative number, got 'x'"),
    (["--home", "95,0,0"], "home must be (lat, lon, alt) with |lat| <= 90"),
    (["--signing-key", "/nonexistent/key"], "signing key file '/nonexistent/key' cannot be read"),
    (["--param", "WP_SPEED"], "--param: expected NAME=VALUE, got 'WP_SPEED'"),
    (["--param", "NOPE=1"], "--param: NOPE: the ardupilot rover has no parameter 'NOPE'; expected one of WP_SPEED"),
    (["--param", "WP_SPEED=-2"], "--param: WP_SPEED: expected a number >= 0 [m/s], got '-2'"),
    (["--duration", "-5"], "--duration must be a positive number, got '-5'"),
    (["--listen", "udpin:127.0.0.1:99999"], "--listen must be udpin:HOST:PORT with PORT in 0..65535, got "
                                            "'udpin:127.0.0.1:99999'"),
    (["--listen", "tcpin:127.0.0.1:x"], "--listen must be tcpin:HOST:PORT with PORT in 0..65535"),
])
def test_bad_values_one_line_exit_2(args, message, capsys):
    assert main(["sim-rover", "--listen", "udpin:127.0.0.1:0", *args]) == 2
    err = capsys.readouterr()
    lines = err.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("nonholo-ctrl sim-rover: error: ") and message in lines[0]
    assert err.out == ""


def test_bad_signing_key_file_in_a_real_process(tmp_path):
    key = tmp_path / "key"
    key.write_text("too short")
    proc = subprocess.run([EXE, "sim-rover", "--listen", "udpin:127.0.0.1:0", "--signing-key", str(key)],
                          capture_output=True, text=True, timeout=scaled(60))
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"nonholo-ctrl sim-rover: error: signing key file {str(key)!r} must hold 32 raw bytes or 64 hex characters, "
        "got 9 bytes"]


def test_parser_registers_sim_rover_and_bench_rover():
    args = build_parser().parse_args(["sim-rover", "--listen", "udpin:127.0.0.1:0", "--plant", "dynamic_unicycle"])
    assert args.plant == "dynamic_unicycle" and args.autopilot == "ardupilot"
    assert build_parser().parse_args(["bench", "rover", "--quick"]).name == "rover"


def test_sim_rover_process_serves_a_client(tmp_path):
    key = tmp_path / "key.hex"
    key.write_text(bytes(range(32)).hex() + "\n")
    proc = subprocess.Popen([EXE, "sim-rover", "--listen", "udpin:127.0.0.1:0", "--start", "3,-4,1.0",
                             "--home", "10,20,30", "--autopilot", "px4", "--signing-key", str(key),
                             "--duration", "20"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    conn = None
    try:
        line = proc.stdout.readline()
        found = re.search(r"listening on udpin:127\.0\.0\.1:(\d+) \(px4, unicycle, 50 Hz\)", line)
        assert found, line + proc.stderr.read() if proc.poll() is not None else line
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{found.group(1)}", source_system=255)
        conn.setup_signing(bytes(range(32)), sign_outgoing=True)
        conn.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=scaled(10))
        assert hb is not None and hb.autopilot == MAV.MAV_AUTOPILOT_PX4 and hb.type == MAV.MAV_TYPE_GROUND_ROVER
        pos = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=scaled(10))
        north, east = local_from_global(pos.lat * 1e-7, pos.lon * 1e-7, (10.0, 20.0, 30.0))
        assert (east, north) == pytest.approx((3.0, -4.0), abs=0.02)
        assert pos.alt == 30_000
        assert pos.hdg == round(math.degrees(math.pi / 2 - 1.0) * 100)
    finally:
        if conn is not None:
            conn.close()
        stop_process(proc)
        proc.stdout.close()
        proc.stderr.close()


def test_a_busy_udp_port_is_refused(capsys):
    first = SimRover("udpin:127.0.0.1:0")  # pymavlink binds with SO_REUSEADDR, as a second rover would
    try:
        port = first.address[1]
        assert main(["sim-rover", "--listen", f"udpin:127.0.0.1:{port}", "--duration", "0.1"]) == 2
        err = capsys.readouterr()
        assert err.err.strip().splitlines() == [
            f"nonholo-ctrl sim-rover: error: --listen 'udpin:127.0.0.1:{port}' cannot be opened: UDP port {port} "
            "is already in use"]
        assert err.out == ""
    finally:
        first.stop()


def test_udpout_names_its_destination(capsys):
    port = free_udp_port()
    assert main(["sim-rover", "--listen", f"udpout:127.0.0.1:{port}", "--duration", "0.1"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out == [f"sim-rover on udpout:127.0.0.1:{port} (ardupilot, unicycle, 50 Hz)"]


def test_sim_rover_opens_loopback_sockets_only():
    """The default --listen is loopback; the process's sockets (psutil) are all on 127.0.0.1."""
    psutil = pytest.importorskip("psutil")
    assert build_parser().parse_args(["sim-rover"]).listen == "udpin:127.0.0.1:14550"
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind(("127.0.0.1", 14550))
        args = []  # the default is free: run with it
    except OSError:
        args = ["--listen", "udpin:127.0.0.1:0"]  # busy here: the same code path on an OS-assigned port
    finally:
        probe.close()
    proc = subprocess.Popen([EXE, "sim-rover", *args, "--duration", "30"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "listening on udpin:127.0.0.1:" in line, line + (proc.stderr.read() if proc.poll() is not None else "")
        sockets = psutil.Process(proc.pid).net_connections(kind="inet")
        assert sockets, "no socket open"
        assert {(c.laddr.ip, c.type) for c in sockets} == {("127.0.0.1", socket.SOCK_DGRAM)}
    finally:
        stop_process(proc)
        proc.stdout.close()
        proc.stderr.close()
