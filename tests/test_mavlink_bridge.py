"""The bridge (``nonholo-ctrl drive``) against the simulated rover in its own process, through MAVProxy, and
against a scripted vehicle; all on loopback with OS-assigned ports, every process stopped in ``finally``.

The drives run in real time (the simulator offers no faster-than-real-time mode over a socket), so they are short:
the circle law parks from (0, 1, 0) in about 3.5 s. The rover's limits are opened (``UNLIMITED``) where the
driven path is compared with ``simulate``'s, which knows no saturation.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import socket
import subprocess
import sys
import time
from contextlib import closing
from functools import partial
from pathlib import Path

import numpy as np
import pytest
from bridge_rig import (
    CLI,
    OPEN_LIMITS,
    UNLIMITED,
    UNLIMITED_PARAMS,
    ScriptedVehicle,
    drive,
    drive_process,
    mavproxy,
    path_distance,
    read_csv,
    sim_process,
    stop_process,
    vehicle_state,
)
from lossy_proxy import LossyProxy
from mavlink_rig import MAV, free_udp_port, mavutil, wait_for
from scenarios import Scenarios, selected
from timing import scaled

from nonholo_ctrl.geometry import wrap_angle
from nonholo_ctrl.mavlink import SimRover
from nonholo_ctrl.mavlink.bridge import Bridge
from nonholo_ctrl.registry import LAWS, plant_for
from nonholo_ctrl.simulate import simulate

KEY = bytes(range(32, 64))


def _simulated(log, dt: float = 0.02) -> np.ndarray:
    """simulate's path for the drive's law and rate from the drive's first pose."""
    meta = json.loads((log / "drive.json").read_text())
    sp = read_csv(log / "setpoints.csv")
    law = LAWS[meta["law"]].build(**meta["law_params"])
    q0 = np.array([sp["x"][0], sp["y"][0], sp["theta"][0]])
    return simulate(plant_for(law), law, q0, float(sp["t"][-1]) + 1.0, dt).states


def _check_park(proc, log, port, goal=(0.0, 0.0, 0.0)) -> float:
    """Exit 0 at the goal, the vehicle in HOLD within 0.05 m / 0.05 rad, the driven path near simulate's."""
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "drive stopped (goal)" in proc.stdout
    pose, hb = vehicle_state(port)
    assert hb.custom_mode == 4  # HOLD
    assert math.hypot(pose[0] - goal[0], pose[1] - goal[1]) <= 0.05
    assert abs(float(wrap_angle(pose[2] - goal[2]))) <= 0.05
    sp = read_csv(log / "setpoints.csv")
    driven = np.column_stack([sp["x"], sp["y"]])
    dist = path_distance(driven, _simulated(log)[:, :2])
    assert dist <= 0.05
    return dist


def _tlog_setpoints(log) -> list:
    tlog = mavutil.mavlink_connection(str(log / "drive.tlog"))
    try:
        out = []
        while (m := tlog.recv_match(type="SET_POSITION_TARGET_LOCAL_NED")) is not None:
            out.append(m)
        return out
    finally:
        tlog.close()


def test_parks_from_0_1_0_and_follows_simulate(tmp_path):
    log = tmp_path / "park"
    with sim_process("--start", "0,1,0", *UNLIMITED) as (_, port):
        proc = drive("--connect", f"udpout:127.0.0.1:{port}", "--law", "circle", "--goal", "0,0,0", "--predict",
                     "--log", str(log), *OPEN_LIMITS)
        _check_park(proc, log, port)
    sp = read_csv(log / "setpoints.csv")
    assert sp["v"].min() < -0.5 and np.abs(sp["omega"]).max() > 5.0  # the law ran unsaturated, reversing
    # the tlog holds every sample's setpoint in order (vx = v, vy = 0, yaw_rate = -omega as float32), each
    # possibly repeated (the stream keeps its rate when a pose is late), then the zero setpoints of the stop
    sent = _tlog_setpoints(log)
    assert all((m.coordinate_frame, m.type_mask, m.vy) == (8, 1479, 0.0) for m in sent)
    logged = [(np.float32(v), np.float32(-w)) for v, w in zip(sp["v"], sp["omega"], strict=True)]
    k = 0
    for m in sent:
        if k < len(logged) and (m.vx, m.yaw_rate) == logged[k]:
            k += 1
        else:
            assert (m.vx, m.yaw_rate) in ((logged[k - 1] if k else None), (0.0, 0.0))
    assert k == len(logged)
    assert [(m.vx, m.yaw_rate) for m in sent[-3:]] == [(0.0, 0.0)] * 3
    poses = read_csv(log / "poses.csv")
    assert set(poses["kind"]) == {"LOCAL_POSITION_NED", "ATTITUDE"} and poses["accepted"].all()


def _reeds_shepp_park(tmp_path: Path, goal: tuple[float, float, float], radius: float) -> None:
    key = tmp_path / "key.hex"
    key.write_text(KEY.hex())
    log = tmp_path / "rs"
    with sim_process("--start", "0,0,0", "--signing-key", str(key), *UNLIMITED) as (_, port):
        proc = drive("--connect", f"udpout:127.0.0.1:{port}", "--reeds-shepp", ",".join(map(str, goal)),
                     "--turning-radius", str(radius), "--path-speed", "1.0", "--predict", "--signing-key", str(key),
                     "--log", str(log), *OPEN_LIMITS)
        _check_park(proc, log, port, goal=goal)
    meta = json.loads((log / "drive.json").read_text())
    speeds = np.array(meta["law_params"]["speeds"])
    assert (speeds > 0).any() and (speeds < 0).any()  # the path has a reversal (cusps)
    sp = read_csv(log / "setpoints.csv")
    assert sp["v"].max() > 0.5 and sp["v"].min() < -0.5  # and the rover drove it both ways
    assert all(m.get_header().incompat_flags & 1 for m in _tlog_setpoints(log))  # MAVLINK_IFLAG_SIGNED
    assert np.abs(sp["omega"]).max() < 5.0


@pytest.fixture(scope="module")
def reeds_shepp_parks(request, tmp_path_factory):
    """The signed Reeds-Shepp parks to every goal, run side by side (each with its own simulator and folder)."""
    test = "test_reeds_shepp_with_reversals_signed_on_both_ends"
    cases = list(zip(selected(request, test, "goal"), selected(request, test, "radius"), strict=True))
    with Scenarios({case: partial(_reeds_shepp_park, tmp_path_factory.mktemp("rs"), *case) for case in cases}) as runs:
        yield runs


@pytest.mark.parametrize(("goal", "radius"), [((0.0, 0.6, 0.0), 0.5), ((0.0, 0.5, 0.0), 0.5)])
def test_reeds_shepp_with_reversals_signed_on_both_ends(reeds_shepp_parks, goal, radius):
    """Parallel parking with two cusps. To (0, 0.5, 0) a float32 pose landed on a cusp point and the follower
    commanded 1,117 rad/s, until it regulated the heading alone inside a stop's window (now about 2 rad/s).
    The two parks run side by side."""
    reeds_shepp_parks.result((goal, radius))


def test_park_through_mavproxy(tmp_path):
    """MAVProxy between them adds a variable delay (its own Python loop): a setpoint that misses the rover's next
    tick is a second period of delay, which --predict does not compensate. k = 2 (peak |omega| 10.7 rad/s instead
    of 18.5) keeps the circle law's path less sensitive to that; in four runs it stayed within 4e-8 m of simulate's
    path, the default gains within 0.016 m in two and 0.07 m in one other."""
    log = tmp_path / "routed"
    port = free_udp_port()
    with sim_process("--start", "0,1,0", *UNLIMITED) as (_, sim_port), mavproxy(sim_port, port, tmp_path):
        proc = drive("--connect", f"udpin:127.0.0.1:{port}", "--goal", "0,0,0", "--param", "k=2", "--predict",
                     "--timeout", "30", "--log", str(log), *OPEN_LIMITS)
        _check_park(proc, log, sim_port)


def test_limits_dry_run_and_plot_log(tmp_path):
    """--dry-run (the simulator in this process, default limits): every setpoint within --max-speed and the
    vehicle's ATC_STR_RAT_MAX; plot-log draws the drive."""
    log = tmp_path / "dry"
    proc = drive("--dry-run", "--start", "0,1,0", "--goal", "0,0,0", "--max-speed", "1.0", "--log", str(log),
                 "--position-tolerance", "0.05", "--heading-tolerance", "0.05")
    assert proc.returncode == 0, proc.stderr
    sp = read_csv(log / "setpoints.csv")
    assert np.abs(sp["v"]).max() == pytest.approx(1.0) and np.abs(sp["v_law"]).max() > 1.0
    assert np.abs(sp["omega"]).max() == pytest.approx(math.radians(120.0))
    assert np.abs(sp["omega_law"]).max() > math.radians(120.0)
    plot = subprocess.run([CLI, "plot-log", str(log)], capture_output=True, text=True, timeout=60)
    assert plot.returncode == 0, plot.stderr
    # the comparison run has the drive's limits (the one-factor bound the bridge applies): the paths agree to
    # centimetres (1.7e-2 m in a run here; 3.0e-2 m against an unbounded simulate of the same log)
    assert "with the drive's limits |v| <= 1 m/s" in plot.stdout
    gap = float(re.search(r"driven path within ([0-9.e+-]+) m", plot.stdout).group(1))
    assert gap < 0.05
    assert (log / "drive.png").stat().st_size > 10_000


REFUSALS = [(2, 0, "vehicle refused mode GUIDED: MAV_RESULT 2 (DENIED)"),
            (0, 4, "vehicle refused arming: MAV_RESULT 4 (FAILED)")]


def _refused(mode_result: int, arm_result: int, message: str) -> None:
    with ScriptedVehicle(mode_result=mode_result, arm_result=arm_result) as vehicle:
        proc = drive("--connect", f"udpout:127.0.0.1:{vehicle.port}", "--goal", "0,0,0", "--timeout", "5")
    assert proc.returncode == 4
    assert proc.stderr.strip().splitlines()[-1] == f"nonholo-ctrl drive: error: {message}"
    assert not vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED")
    intervals = [m for _, m in vehicle.of_type("COMMAND_LONG") if m.command == 511]
    assert sorted((int(m.param1), m.param2) for m in intervals) == [(30, 20_000.0), (32, 20_000.0)]


@pytest.fixture(scope="module")
def refusals(request):
    """The drives against a vehicle refusing the mode, and one refusing to arm, side by side."""
    test = "test_refused_mode_or_arming_ends_with_the_result_code"
    cases = zip(*(selected(request, test, name) for name in ("mode_result", "arm_result", "message")), strict=True)
    with Scenarios({case[:2]: partial(_refused, *case) for case in cases}) as runs:
        yield runs


@pytest.mark.parametrize(("mode_result", "arm_result", "message"), REFUSALS)
def test_refused_mode_or_arming_ends_with_the_result_code(refusals, mode_result, arm_result, message):
    """A refused DO_SET_MODE or arming: exit 4, the result code in the one line, no setpoint sent."""
    refusals.result((mode_result, arm_result))


def test_gcs_heartbeats_are_not_the_vehicle():
    """A GCS (type GCS) and an onboard computer of system 1 heartbeat; no rover does: the bridge waits, sends no
    command, and gives up with one line."""
    with ScriptedVehicle(hb_type=MAV.MAV_TYPE_GCS, hb_autopilot=MAV.MAV_AUTOPILOT_INVALID, sysid=255) as gcs, \
            ScriptedVehicle(hb_type=MAV.MAV_TYPE_ONBOARD_CONTROLLER, hb_autopilot=MAV.MAV_AUTOPILOT_ARDUPILOTMEGA,
                            compid=191) as companion:
        def waits_in_vain(who: ScriptedVehicle) -> None:
            proc = drive("--connect", f"udpout:127.0.0.1:{who.port}", "--goal", "0,0,0", "--timeout", "1.5")
            assert proc.returncode == 3
            assert "no HEARTBEAT from a ArduPilot ground rover" in proc.stderr
            kinds = {m.get_type() for _, m in who.received}
            assert kinds == {"HEARTBEAT"}  # nothing but our own heartbeat went to it
            assert all(m.type == MAV.MAV_TYPE_ONBOARD_CONTROLLER for _, m in who.received)

        with Scenarios({"GCS": partial(waits_in_vain, gcs), "onboard computer": partial(waits_in_vain, companion)}) \
                as runs:  # the two drives side by side
            runs.result("GCS")
            runs.result("onboard computer")


def test_stale_and_out_of_order_poses_are_never_used(tmp_path):
    log = tmp_path / "stale"
    with ScriptedVehicle() as vehicle:
        bridge = drive_process("--connect", f"udpout:127.0.0.1:{vehicle.port}", "--goal", "0,0,0", "--timeout",
                               "5", "--log", str(log))
        try:
            assert wait_for(lambda: vehicle.armed, 15.0)
            vehicle.poses.set()
            assert wait_for(lambda: len(vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED")) > 10, 5.0)
            vehicle.poses.clear()
            time.sleep(0.05)
            vehicle.send_pose(vehicle.ms - 100, (5.0, 5.0, 1.0))  # older than the last: must be ignored
            vehicle.send_pose(vehicle.ms, (5.0, 5.0, 1.0))  # same stamp: ignored as well
            last_pose = vehicle.last_pose_sent
            _out, err = bridge.communicate(timeout=10)
        finally:
            stop_process(bridge)
    assert bridge.returncode == 5
    assert "pose stale: no LOCAL_POSITION_NED/ATTITUDE for 0.5" in err
    setpoints = vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED")
    # after the last good pose (sent ~0.05 s before last_pose) + 0.5 s only zero setpoints arrive, and the
    # stream (the zeros, then the HOLD request) ends within 0.5 s after the staleness limit
    late = [m for t, m in setpoints if t > last_pose - 0.05 + 0.5 + 0.01]
    assert late and all((m.vx, m.yaw_rate) == (0.0, 0.0) for m in late)
    stopped = max(t for t, m in vehicle.received if m.get_type() != "HEARTBEAT")
    assert 0.5 <= stopped - (last_pose - 0.05) <= 0.5 + 0.5
    assert vehicle.of_type("COMMAND_LONG")[-1][1].param2 == 4  # the HOLD request
    sp = read_csv(log / "setpoints.csv")
    assert sp["pose_age_s"].max() <= 0.5 and np.abs(sp["x"]).max() < 1.0  # the (5, 5) pose never used
    poses = read_csv(log / "poses.csv")
    assert (poses["accepted"] == 0).sum() == 4  # the two stale LOCAL_POSITION_NED and two ATTITUDE


def test_link_loss_stops_the_bridge_and_the_rover(tmp_path):
    """The link is cut mid-drive (a relay stops forwarding): the bridge's last non-zero setpoint leaves within
    0.5 s after the 0.5 s staleness limit, then zeros and HOLD requests until its 3 s heartbeat limit, exit 5;
    the rover stops 3 s after the last setpoint it received."""
    rover = SimRover("udpin:127.0.0.1:0", start=(0.0, 1.0, 0.0), params=UNLIMITED_PARAMS).start()
    last_target: list[float] = []
    try:
        with LossyProxy(rover.address[1]) as relay:
            bridge = drive_process("--connect", f"udpout:127.0.0.1:{relay.port}", "--goal", "0,0,0")
            try:
                assert wait_for(lambda: rover.autopilot.target is not None, 20.0)
                time.sleep(1.0)
                relay.cut()
                end = time.monotonic() + 10.0
                while bridge.poll() is None and time.monotonic() < end:
                    if rover.autopilot.target is not None:
                        last_target.append(rover.autopilot.target.time)
                    time.sleep(0.005)
                _out, err = bridge.communicate(timeout=10)
            finally:
                stop_process(bridge)
            assert bridge.returncode == 5
            assert "pose stale" in err
            parser = MAV.MAVLink(None)
            setpoints = [(t, m) for t, data in relay.from_client for m in parser.parse_buffer(data) or []
                         if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
            moving = [t for t, m in setpoints if (m.vx, m.yaw_rate) != (0.0, 0.0)]
            # the last pose passed the relay up to one period before the cut
            assert 0.5 - 0.05 <= moving[-1] - relay.cut_at <= 0.5 + scaled(0.5)  # it stopped commanding in time
            assert setpoints[-1][0] > moving[-1]  # zeros after it
            assert relay.last_from_client - relay.cut_at <= 0.5 + 3.0 + scaled(1.5)  # HOLD tried until then
            assert wait_for(lambda: rover.statustexts, 6.0)
    finally:
        rover.stop()
    (stopped_at, text), = rover.statustexts
    assert text == "target not received last 3.0 secs, stopping"
    assert 3.0 < stopped_at - max(last_target) <= 3.0 + 0.1  # simulated time, ticks of 20 ms
    assert rover.command == (0.0, 0.0) and rover.autopilot.mode == 15


def test_simulator_killed_bridge_exits(tmp_path):
    log = tmp_path / "killed"
    with sim_process("--start", "0,1,0", *UNLIMITED) as (sim, port):
        bridge = drive_process("--connect", f"udpout:127.0.0.1:{port}", "--goal", "0,0,0", "--log", str(log))
        try:
            assert wait_for(lambda: (log / "setpoints.csv").exists()
                            and len((log / "setpoints.csv").read_text().splitlines()) > 20, 20.0)
            sim.kill()
            killed = time.monotonic()
            sim.wait(timeout=10)
            # the simulator's port is free again: listen there for what the bridge still sends
            with closing(socket.socket(socket.AF_INET, socket.SOCK_DGRAM)) as ear:
                ear.bind(("127.0.0.1", port))
                ear.settimeout(0.05)
                heard = []
                end = time.monotonic() + 5.0
                while bridge.poll() is None and time.monotonic() < end:
                    try:
                        ear.recv(65536)
                        heard.append(time.monotonic())
                    except TimeoutError:
                        pass
            _out, err = bridge.communicate(timeout=10)
        finally:
            stop_process(bridge)
    assert bridge.returncode == 5 and "pose stale" in err
    assert heard and 0.5 <= heard[-1] - killed <= 0.5 + 3.0 + scaled(1.5)  # zeros and HOLD until the heartbeat limit


def test_px4_offboard_parks_through_the_velocity_direction(tmp_path):
    """PX4 rovers steer to the velocity's direction and ignore yaw rate: the bridge turns (v, 0) by
    omega / RO_YAW_P (px4_velocity). From a start the circle law drives forwards only, the simulated PX4 rover parks
    within 0.05 m and 0.05 rad and ends in HOLD; the body-frame vy of the setpoints carries the turning."""
    log = tmp_path / "px4"
    with sim_process("--start", "-2,1,0.3", "--autopilot", "px4") as (_, port):
        proc = drive("--connect", f"udpout:127.0.0.1:{port}", "--autopilot", "px4", "--goal", "0,0,0",
                     "--timeout", "40", "--log", str(log))
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "drive stopped (goal)" in proc.stdout
        pose, hb = vehicle_state(port)
        assert hb.custom_mode == (4 << 16 | 3 << 24)  # AUTO.LOITER: PX4's hold
        assert math.hypot(pose[0], pose[1]) <= 0.05 and abs(float(wrap_angle(pose[2]))) <= 0.05
    sent = _tlog_setpoints(log)
    assert max(abs(m.vy) for m in sent) > 0.05  # the direction, not the yaw rate, turns the rover
    assert all(m.vx >= 0.0 for m in sent)  # forwards only (PX4 would turn round for a backward vector)


def test_sigterm_stops_safely_px4_offboard(tmp_path):
    """PX4: zero setpoints stream before OFFBOARD is asked for (our PX4 simulator refuses it otherwise); SIGTERM
    mid-drive -> zero setpoints, HOLD, exit 143 (128 + SIGTERM)."""
    rover = SimRover("udpin:127.0.0.1:0", start=(-1.0, 0.0, 0.0), autopilot="px4").start()
    try:
        bridge = drive_process("--connect", f"udpout:127.0.0.1:{rover.address[1]}", "--autopilot", "px4",
                               "--goal", "0,0,0")
        try:
            assert wait_for(lambda: rover.autopilot.guided and rover.autopilot.armed, 20.0)
            assert wait_for(lambda: rover.pose[0] > -0.9, 5.0)  # it moves toward the goal
            bridge.terminate()
            out, err = bridge.communicate(timeout=10)
        finally:
            stop_process(bridge)
        assert bridge.returncode == 143, err
        assert "drive stopped (SIGTERM)" in out
        assert wait_for(lambda: rover.autopilot.mode == (4 << 16 | 3 << 24), 2.0)
        assert rover.command == (0.0, 0.0)
    finally:
        rover.stop()


def test_unsigned_bridge_is_ignored_by_a_signing_rover():
    rover = SimRover("udpin:127.0.0.1:0", signing_key=KEY).start()
    try:
        proc = drive("--connect", f"udpout:127.0.0.1:{rover.address[1]}", "--goal", "0,0,0", "--timeout", "1.5")
        assert proc.returncode == 3
        assert "did not answer PARAM_REQUEST_READ for WP_SPEED, ATC_STR_RAT_MAX" in proc.stderr
        assert rover.counts["handled"] == 0 and rover.counts["bad"] > 0
        assert not rover.autopilot.armed and rover.autopilot.mode == 0
    finally:
        rover.stop()


def test_setpoints_equal_mavsdk_set_velocity_body():
    """The bridge's SET_POSITION_TARGET_LOCAL_NED for (v, omega) equals, field for field, what MAVSDK's
    offboard.set_velocity_body sends for the same command; both captured on a socket by a scripted vehicle."""
    pairs = [[0.5, 0.0], [1.25, 0.75], [-0.8, -1.5], [0.0, 2.0], [0.3, -0.0625]]
    fields = ("coordinate_frame", "type_mask", "vx", "vy", "vz", "yaw_rate", "afx", "afy", "afz", "yaw")

    def captured(vehicle) -> list[tuple]:
        got = [m for _, m in vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED")]
        firsts = [got[0]] + [b for a, b in itertools.pairwise(got) if (a.vx, a.yaw_rate) != (b.vx, b.yaw_rate)]
        return [tuple(getattr(m, f) for f in fields) for m in firsts]

    with ScriptedVehicle() as vehicle:
        proc = subprocess.run([sys.executable, str(Path(__file__).with_name("mavsdk_setpoints.py")),
                               str(vehicle.port), json.dumps(pairs)], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
        time.sleep(0.1)
        mavsdk = captured(vehicle)
    with ScriptedVehicle() as vehicle:
        bridge = Bridge(f"udpout:127.0.0.1:{vehicle.port}", LAWS["circle"].build(), max_speed=10.0,
                        max_turn_rate=10.0)  # the pairs unsaturated
        try:
            for v, w in pairs:
                bridge.send_command(v, w)
                time.sleep(0.05)
            assert wait_for(lambda: len(vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED")) == len(pairs), 5.0)
        finally:
            bridge.close()
        ours = captured(vehicle)
    assert len(mavsdk) == len(pairs)
    assert ours == mavsdk
    assert [(m[2], m[5]) for m in ours] == [(np.float32(v), np.float32(-w)) for v, w in pairs]


def test_path_file_dry_run(tmp_path):
    """--path FILE (JSON points, speeds, tolerances) drives the path follower to the path's end."""
    from nonholo_ctrl.paths import from_waypoints

    path = from_waypoints((0.0, 0.0, 0.0), [(0.3, 0.0), (-0.2, 2.0)], speed=0.8)
    spec = tmp_path / "path.json"
    spec.write_text(json.dumps({"points": path.points.tolist(), "speeds": path.speeds.tolist(),
                                "tolerances": path.tolerances.tolist()}))
    log = tmp_path / "path"
    proc = drive("--dry-run", "--start", "0,0,0", "--path", str(spec), "--log", str(log))
    assert proc.returncode == 0, proc.stderr
    sp = read_csv(log / "setpoints.csv")
    end = path.points[-1]
    assert math.hypot(sp["x"][-1] - end[0], sp["y"][-1] - end[1]) <= 0.05
    assert sp["v"].max() > 0.1 and sp["v"].min() < -0.1  # forward, then the reversal
    meta = json.loads((log / "drive.json").read_text())
    assert meta["law"] == "path_follower" and np.allclose(meta["goal"], end)
