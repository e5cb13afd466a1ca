"""Every hil/ script runs here against our simulator (the simulator standing in, or --dry-run where a tool that
cannot be installed from a package registry, ArduPilot's sim_vehicle.py, or a later issue's bridge is needed)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mavlink_rig import free_udp_port, stop_process
from timing import scaled

from nonholo_ctrl.mavlink import SimRover
from nonholo_ctrl.mavlink.params import read_param_file, table_names

ROOT = Path(__file__).resolve().parents[1]
HIL = ROOT / "hil"
BIN = Path(sys.executable).parent


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, NONHOLO_CTRL=str(BIN / "nonholo-ctrl"), PYTHON=sys.executable,
               MAVPROXY=str(BIN / "mavproxy.py"), SIM_VEHICLE="", PATH=f"{BIN}:/usr/bin:/bin")
    env.update(extra)
    return env


def _run(script: str, *args: str, timeout: float = 60, **env: str) -> subprocess.CompletedProcess:
    """Run a hil/ script to its end; ``timeout`` seconds scaled by ``NONHOLO_TEST_TIME_SCALE``."""
    return subprocess.run(["bash", str(HIL / script), *args], capture_output=True, text=True, timeout=scaled(timeout),
                          env=_env(**env), stdin=subprocess.DEVNULL)


def test_param_files_parse_and_feed_the_simulator():
    ardupilot = read_param_file(HIL / "ardupilot-rover.param")
    assert ardupilot["SERVO1_FUNCTION"] == 73 and ardupilot["SERVO3_FUNCTION"] == 74  # skid steering
    assert ardupilot["GUID_TIMEOUT"] == 1.0 and ardupilot["WP_SPEED"] == 1.0 and ardupilot["FS_ACTION"] == 2
    px4 = read_param_file(HIL / "px4-rover.params")
    assert px4["SYS_AUTOSTART"] == 50000 and px4["COM_OF_LOSS_T"] == 1.0
    for name, table in (("ardupilot", ardupilot), ("px4", px4)):
        known = {k: v for k, v in table.items() if k in table_names(name)}
        sim = SimRover("udpin:127.0.0.1:0", autopilot=name, params=known)
        try:
            assert {k: sim.autopilot.params[k] for k in known} == known
            assert len(known) >= 4
        finally:
            sim.stop()


@pytest.mark.parametrize(("script", "args", "expect"), [
    ("sim-rover.sh", ["--autopilot", "px4"], "sim-rover --listen udpin:127.0.0.1:14550 --param-file"),
    ("mavproxy-router.sh", ["--master", "/dev/ttyUSB0,57600"], "--daemon --non-interactive --streamrate=-1"),
    ("bridge.sh", ["--connect", "udpin:0.0.0.0:14551"], "drive --connect udpin:0.0.0.0:14551"),
    ("ardupilot-sitl.sh", [], "sim_vehicle.py -v Rover -f rover-skid --add-param-file="),
    ("rehearse.sh", [], "preflight.py --connect udpout:127.0.0.1:14560 --max-speed 1.0"),
])
def test_dry_runs(script, args, expect):
    proc = _run(script, "--dry-run", *args)
    assert proc.returncode == 0, proc.stderr
    assert expect in proc.stdout


def test_missing_tools_are_reported():
    proc = _run("bridge.sh", "--connect", "udpin:127.0.0.1:14551", NONHOLO_CTRL="/bin/false")  # no drive
    assert proc.returncode == 10 and "not in this version" in proc.stdout  # 3..9 are the bridge's own codes
    proc = _run("ardupilot-sitl.sh")
    assert proc.returncode == 3 and "sim_vehicle.py not found" in proc.stdout
    assert _run("mavproxy-router.sh").returncode == 2  # --master is required


def test_sitl_standin_runs_our_simulator():
    proc = _run("ardupilot-sitl.sh", "--standin", "--duration", "0.5", LISTEN="tcpin:127.0.0.1:0")
    assert proc.returncode == 0, proc.stderr
    assert "sim-rover listening on tcpin:127.0.0.1:" in proc.stdout
    assert "6 of 24 parameters modelled here" in proc.stderr


def test_rehearsal_on_the_simulator(tmp_path):
    """The simulator with hil/ardupilot-rover.param, the pre-drive check, then the bridge parks it from (0, 1, 0)
    (saturated to that file's WP_SPEED 1 m/s and ATC_STR_RAT_MAX 90 deg/s)."""
    log = tmp_path / "log"
    proc = _run("rehearse.sh", PORT=str(free_udp_port()), LOG=str(log))
    assert proc.stdout.count("PASS") == 5, proc.stdout + proc.stderr
    assert "WP_SPEED = 1.0" in proc.stdout and "GUID_TIMEOUT = 1.0" in proc.stdout  # from the param file
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "drive stopped (goal)" in proc.stdout
    assert "limits: |v| <= 1 m/s, |omega| <= 1.5708 rad/s" in proc.stderr
    sp = np.loadtxt(log / "setpoints.csv", delimiter=",", skiprows=1, usecols=(13, 14))  # v, omega sent
    assert np.abs(sp[:, 0]).max() <= 1.0 and np.abs(sp[:, 1]).max() <= np.radians(90.0) + 1e-12


def test_router_script_and_preflight_through_mavproxy(tmp_path):
    sim = SimRover("udpin:127.0.0.1:0", params={"WP_SPEED": 3.0}).start()
    port = free_udp_port()
    router = subprocess.Popen(["bash", str(HIL / "mavproxy-router.sh"), "--master",
                               f"udpout:127.0.0.1:{sim.address[1]}", "--out", f"udpout:127.0.0.1:{port}"],
                              cwd=tmp_path, env=_env(HOME=str(tmp_path)), stdin=subprocess.DEVNULL,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        proc = subprocess.run([sys.executable, str(HIL / "preflight.py"), "--connect", f"udpin:127.0.0.1:{port}",
                               "--max-speed", "1.0", "--timeout", f"{scaled(30):g}"], capture_output=True, text=True,
                              timeout=scaled(90))
        assert proc.returncode == 1, proc.stdout + proc.stderr
        lines = proc.stdout.splitlines()
        assert "FAIL  WP_SPEED = 3.0 (must be in (0, 1] m/s)" in lines  # the check catches a fast rover
        assert sum(line.startswith("PASS") for line in lines) == 4
    finally:
        stop_process(router)
        sim.stop()
