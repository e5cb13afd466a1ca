"""What a ground station needs from the simulated rover, run deterministically over loopback UDP: active clients
only, stream rates, capabilities, GPS/VFR_HUD/EKF/HOME, the mission protocol and guided position targets."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest
from mavlink_rig import MAV, Rig
from test_mavlink_sim_rover import make_rig  # noqa: F401  (the fixture)

from nonholo_ctrl.mavlink import SimRover
from nonholo_ctrl.mavlink.frames import global_from_local, local_from_global
from nonholo_ctrl.mavlink.sim_rover import CLIENT_TIMEOUT, DEFAULT_HOME

HOME = (47.3977, 8.5456, 488.0)


def _count(rig: Rig, kind: str, since: float) -> int:
    return len(rig.of_type(kind, since))


def _ticks(rig: Rig, seconds: float) -> float:
    """Run ``seconds`` of ticks; return the time of the first of them."""
    t0 = rig.sim.time
    rig.step(round(seconds * rig.sim.rate))
    return t0


def _datagrams(sock: socket.socket) -> int:
    n = 0
    while True:
        try:
            sock.recv(65535)
        except BlockingIOError:
            return n
        n += 1


def test_silent_clients_expire_and_the_latest_is_kept(make_rig):  # noqa: F811
    rig = make_rig()
    sim = rig.sim
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(400)]
    try:
        hb = bytes(rig.client.mav.heartbeat_encode(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                   .pack(rig.client.mav))
        for i, s in enumerate(socks):
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
            s.sendto(hb, sim.address)
            if i % 100 == 99:  # a tick per 100 datagrams, within the receive buffer
                rig.step(1)
        assert len(sim.clients) == 401
        rig.step(50)  # 1 s: every one of the 400 receives the 1 Hz telemetry
        assert min(_datagrams(s) for s in socks) >= 5
        for _ in range(round(CLIENT_TIMEOUT) + 2):  # the real client keeps talking at 1 Hz, the others are silent
            rig.client.mav.heartbeat_send(MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            rig.step(50)
        assert len(sim.clients) == 1
        assert sim.clients[0][1] == rig.client.port.getsockname()[1]
        for s in socks:
            _datagrams(s)
        t0 = _ticks(rig, 2.0)
        assert sum(_datagrams(s) for s in socks) == 0
        assert _count(rig, "HEARTBEAT", t0) == 2  # the active client still gets everything
        # once everyone is silent the most recently heard client stays
        rig.step(round(3 * CLIENT_TIMEOUT * sim.rate))
        assert len(sim.clients) == 1 and _count(rig, "HEARTBEAT", sim.time - 1.5) >= 1
    finally:
        for s in socks:
            s.close()


def test_request_data_stream_and_message_interval_per_stream(make_rig):  # noqa: F811
    rig = make_rig()
    mav = rig.client.mav
    mav.request_data_stream_send(1, 1, MAV.MAV_DATA_STREAM_POSITION, 10, 1)
    mav.request_data_stream_send(1, 1, MAV.MAV_DATA_STREAM_EXTRA1, 25, 1)
    mav.request_data_stream_send(1, 1, MAV.MAV_DATA_STREAM_EXTENDED_STATUS, 5, 0)  # stop
    t0 = _ticks(rig, 2.0)
    counts = {k: _count(rig, k, t0) for k in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "ATTITUDE", "SYS_STATUS",
                                              "GPS_RAW_INT", "VFR_HUD", "EKF_STATUS_REPORT")}
    assert counts == {"LOCAL_POSITION_NED": 20, "GLOBAL_POSITION_INT": 20, "ATTITUDE": 50, "SYS_STATUS": 0,
                      "GPS_RAW_INT": 0, "VFR_HUD": 2, "EKF_STATUS_REPORT": 2}
    mav.request_data_stream_send(1, 1, MAV.MAV_DATA_STREAM_ALL, 4, 1)
    ack = rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_GPS_RAW_INT, 1e6 / 10)  # then one faster
    assert ack.result == MAV.MAV_RESULT_ACCEPTED
    rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_HOME_POSITION, 500_000)  # off by default
    t0 = _ticks(rig, 2.0)
    assert {k: _count(rig, k, t0) for k in ("LOCAL_POSITION_NED", "ATTITUDE", "SYS_STATUS", "VFR_HUD",
                                            "EKF_STATUS_REPORT", "GPS_RAW_INT", "HOME_POSITION")} == {
        "LOCAL_POSITION_NED": 8, "ATTITUDE": 8, "SYS_STATUS": 8, "VFR_HUD": 8, "EKF_STATUS_REPORT": 8,
        "GPS_RAW_INT": 20, "HOME_POSITION": 4}
    mav.request_data_stream_send(1, 1, 99, 4, 1)  # a group not modelled: nothing changes
    assert rig.sim.message_rate(MAV.MAVLINK_MSG_ID_ATTITUDE) == pytest.approx(4.0)


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_autopilot_version_capabilities(make_rig, autopilot):  # noqa: F811
    rig = make_rig(autopilot=autopilot)
    assert rig.command(MAV.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1).result == MAV.MAV_RESULT_ACCEPTED
    caps = rig.of_type("AUTOPILOT_VERSION")[-1][1].capabilities
    expected = {MAV.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT, MAV.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT,
                MAV.MAV_PROTOCOL_CAPABILITY_MISSION_INT, MAV.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                MAV.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
                MAV.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT, MAV.MAV_PROTOCOL_CAPABILITY_MAVLINK2}
    if autopilot == "ardupilot":
        expected.add(MAV.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET)
    assert {1 << b for b in range(64) if caps >> b & 1} == expected
    assert not caps & MAV.MAV_PROTOCOL_CAPABILITY_FTP


def test_status_messages_a_gcs_checks(make_rig):  # noqa: F811
    rig = make_rig(start=(3.0, -4.0, 0.5), home=HOME)
    rig.guided_and_armed()
    rig.client.mav.request_data_stream_send(1, 1, MAV.MAV_DATA_STREAM_ALL, 10, 1)
    for _ in range(10):
        rig.velocity(1.5, 0.0)
        rig.step(5)
    last = {k: rig.of_type(k)[-1] for k in ("GPS_RAW_INT", "GLOBAL_POSITION_INT", "VFR_HUD", "EKF_STATUS_REPORT",
                                            "SYS_STATUS", "ATTITUDE")}
    (t_gps, gps), (t_gpi, gpi) = last["GPS_RAW_INT"], last["GLOBAL_POSITION_INT"]
    assert t_gps == t_gpi and gps.fix_type == 3 and gps.satellites_visible >= 6
    assert (gps.lat, gps.lon, gps.alt) == (gpi.lat, gpi.lon, gpi.alt) and gpi.alt == 488_000
    assert gps.vel == 150 and gps.cog == gpi.hdg == round(math.degrees(math.pi / 2 - rig.sim.pose[2]) * 100) % 36000
    hud = last["VFR_HUD"][1]
    assert hud.groundspeed == pytest.approx(1.5) and hud.heading == round(math.degrees(math.pi / 2 - 0.5)) % 360
    assert hud.throttle == 75 and hud.alt == pytest.approx(488.0)  # 1.5 of WP_SPEED 2
    ekf = last["EKF_STATUS_REPORT"][1]
    assert ekf.flags & MAV.EKF_PRED_POS_HORIZ_ABS and ekf.flags & MAV.EKF_POS_HORIZ_ABS
    assert not ekf.flags & (MAV.EKF_UNINITIALIZED | MAV.EKF_CONST_POS_MODE | MAV.EKF_GPS_GLITCHING)
    sys = last["SYS_STATUS"][1]
    assert sys.onboard_control_sensors_present == sys.onboard_control_sensors_enabled
    assert sys.onboard_control_sensors_health == sys.onboard_control_sensors_present | MAV.MAV_SYS_STATUS_GEOFENCE
    for bit in (MAV.MAV_SYS_STATUS_SENSOR_3D_GYRO, MAV.MAV_SYS_STATUS_SENSOR_3D_ACCEL, MAV.MAV_SYS_STATUS_SENSOR_3D_MAG,
                MAV.MAV_SYS_STATUS_SENSOR_GPS, MAV.MAV_SYS_STATUS_AHRS):
        assert sys.onboard_control_sensors_health & bit
    assert not sys.onboard_control_sensors_present & MAV.MAV_SYS_STATUS_GEOFENCE  # no fence, none breached
    # HOME_POSITION on GET_HOME_POSITION and on REQUEST_MESSAGE
    for cmd, params in ((MAV.MAV_CMD_GET_HOME_POSITION, ()), (MAV.MAV_CMD_REQUEST_MESSAGE, (242,))):
        n = len(rig.of_type("HOME_POSITION"))
        assert rig.command(cmd, *params).result == MAV.MAV_RESULT_ACCEPTED
        homes = rig.of_type("HOME_POSITION")
        assert len(homes) == n + 1
        home = homes[-1][1]
        assert (home.latitude, home.longitude, home.altitude) == (473977000, 85456000, 488000)


def test_default_home_altitude_is_not_zero(make_rig):  # noqa: F811
    rig = make_rig()
    assert DEFAULT_HOME[2] > 0 and rig.sim.home == DEFAULT_HOME
    assert rig.of_type("GLOBAL_POSITION_INT")[-1][1].alt == round(DEFAULT_HOME[2] * 1000)


def test_position_target_local_ned_in_guided(make_rig):  # noqa: F811
    rig = make_rig(start=(0.0, 0.0, 0.0))
    rig.client.mav.request_data_stream_send(1, 1, MAV.MAV_DATA_STREAM_EXTENDED_STATUS, 10, 1)
    rig.step(50)
    assert rig.of_type("POSITION_TARGET_LOCAL_NED") == []  # MANUAL: no guided target to report
    rig.guided_and_armed()
    t0 = rig.sim.time
    for _ in range(20):
        rig.velocity(1.2, 0.3)  # BODY_NED, forward 1.2 m/s, yaw rate 0.3 rad/s (clockwise)
        rig.step(5)
    reports = [m for _, m in rig.of_type("POSITION_TARGET_LOCAL_NED", t0 + 0.15)]
    assert len(reports) >= 15
    for m in reports:
        assert m.coordinate_frame == MAV.MAV_FRAME_LOCAL_NED
        assert math.hypot(m.vx, m.vy) == pytest.approx(1.2, abs=1e-6) and m.yaw_rate == pytest.approx(0.3)
        assert m.type_mask & 0b111 == 0b111 and not m.type_mask & 0b111000 and not m.type_mask & (1 << 11)
    rig.step(round(3.5 * rig.sim.rate))  # GUID_TIMEOUT: stopped, the target is zero
    m = rig.of_type("POSITION_TARGET_LOCAL_NED")[-1][1]
    assert (m.vx, m.vy, m.yaw_rate) == (0.0, 0.0, 0.0)


def _mission_download(rig: Rig, integer: bool = True) -> list:
    rig.client.mav.mission_request_list_send(1, 1)
    count = [m for m in rig.step(1) if m.get_type() == "MISSION_COUNT"][-1].count
    items = []
    for seq in range(count):
        if integer:
            rig.client.mav.mission_request_int_send(1, 1, seq)
        else:
            rig.client.mav.mission_request_send(1, 1, seq)
        got = [m for m in rig.step(1) if m.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM")]
        assert len(got) == 1 and got[0].seq == seq
        items.append(got[0])
    return items


def test_mission_protocol_empty_upload_list_clear(make_rig):  # noqa: F811
    rig = make_rig(home=HOME)
    items = _mission_download(rig)
    assert len(items) == 1  # ArduPilot: item 0 is home, so an empty mission lists one item
    assert (items[0].x, items[0].y, items[0].z) == (473977000, 85456000, pytest.approx(488.0))
    mav = rig.client.mav
    uploaded = [(473977000, 85456000, 0.0), (473978000, 85457000, 0.0), (473979000, 85455000, 0.0)]
    mav.mission_count_send(1, 1, len(uploaded))
    for seq, (x, y, z) in enumerate(uploaded):
        req = [m for m in rig.step(1) if m.get_type() == "MISSION_REQUEST_INT"]
        assert [r.seq for r in req] == [seq]
        mav.mission_item_int_send(1, 1, seq, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                  0, 0, 0, 0, x, y, z)
    acks = [m for m in rig.step(1) if m.get_type() == "MISSION_ACK"]
    assert [a.type for a in acks] == [MAV.MAV_MISSION_ACCEPTED]
    back = _mission_download(rig)
    assert [(m.x, m.y) for m in back[1:]] == [(x, y) for x, y, _ in uploaded[1:]]
    assert (back[0].x, back[0].y) == (473977000, 85456000)
    floats = _mission_download(rig, integer=False)  # MISSION_REQUEST gets MISSION_ITEM in degrees (float32)
    assert [(m.x * 1e7, m.y * 1e7) for m in floats[1:]] == [pytest.approx((x, y), abs=8) for x, y, _ in uploaded[1:]]
    mav.mission_clear_all_send(1, 1)
    assert [m.type for m in rig.step(1) if m.get_type() == "MISSION_ACK"] == [MAV.MAV_MISSION_ACCEPTED]
    assert len(_mission_download(rig)) == 1
    mav.mission_request_list_send(1, 1, MAV.MAV_MISSION_TYPE_FENCE)
    assert [m.count for m in rig.step(1) if m.get_type() == "MISSION_COUNT"] == [0]


def test_px4_mission_is_empty(make_rig):  # noqa: F811
    rig = make_rig(autopilot="px4")
    assert _mission_download(rig) == []


def _distance(sim: SimRover, point) -> float:
    return math.hypot(sim.pose[0] - point[0], sim.pose[1] - point[1])


def _speeds(rig: Rig, since: float) -> list[float]:
    return [math.hypot(m.vx, m.vy) for _, m in rig.of_type("LOCAL_POSITION_NED", since)]


def _latlon_e7(east: float, north: float) -> tuple[int, int]:
    lat, lon = global_from_local(north, east, HOME)
    return round(lat * 1e7), round(lon * 1e7)


@pytest.mark.parametrize("how", ["mission_item_int", "mission_item", "reposition", "global_int", "local_ned"])
def test_guided_position_targets_are_reached(make_rig, how):  # noqa: F811
    rig = make_rig(start=(0.0, 0.0, 0.0), home=HOME)
    sim, mav = rig.sim, rig.client.mav
    point = (-12.0, 9.0)  # east, north: behind and to the left of the start heading (east)
    lat, lon = _latlon_e7(*point)
    rig.guided_and_armed()
    rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 20_000)
    if how == "mission_item_int":
        mav.mission_item_int_send(1, 1, 0, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_WAYPOINT, 2, 0, 0,
                                  0, 0, 0, lat, lon, 10.0)
        assert [m.type for m in rig.step(1) if m.get_type() == "MISSION_ACK"] == [MAV.MAV_MISSION_ACCEPTED]
    elif how == "mission_item":
        mav.mission_item_send(0, 0, 0, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV.MAV_CMD_NAV_WAYPOINT, 2, 0, 0, 0, 0,
                              0, lat * 1e-7, lon * 1e-7, 10.0)  # DroneKit's simple_goto: target 0, 0
        assert [m.type for m in rig.step(1) if m.get_type() == "MISSION_ACK"] == [MAV.MAV_MISSION_ACCEPTED]
    elif how == "reposition":
        mav.command_int_send(1, 1, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_DO_REPOSITION, 0, 0, 1.0, 0, 0, 0, lat, lon,
                             0.0)
        acks = [m for m in rig.step(1) if m.get_type() == "COMMAND_ACK"]
        assert [a.result for a in acks] == [MAV.MAV_RESULT_ACCEPTED]
    elif how == "global_int":
        mav.set_position_target_global_int_send(0, 1, 1, MAV.MAV_FRAME_GLOBAL_INT, 0b110111111000, lat, lon, 0, 0,
                                                0, 0, 0, 0, 0, 0, 0)
    else:
        mav.set_position_target_local_ned_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0b110111111000, point[1],
                                               point[0], 0, 0, 0, 0, 0, 0, 0, 0, 0)
    t0 = rig.sim.time
    rig.step(2)
    assert sim.command[0] == 0.0 and sim.command[1] > 0.0  # the point is behind-left: turn on the spot first
    rig.step(round(25 * sim.rate))
    assert _distance(sim, point) <= sim.autopilot.params["WP_RADIUS"] + 1e-9
    assert sim.command == (0.0, 0.0) and sim.autopilot.mode == 15
    speeds = _speeds(rig, t0)
    vmax = 1.0 if how == "reposition" else 2.0  # DO_REPOSITION's param1 sets the speed
    assert max(speeds) == pytest.approx(vmax, abs=1e-6)
    # never faster than the approach profile sqrt(2 a d) allows
    lpn = rig.of_type("LOCAL_POSITION_NED", t0)
    assert all(math.hypot(m.vx, m.vy) <= math.sqrt(2.0 * math.hypot(m.y - point[0], m.x - point[1])) + 0.05
               for _, m in lpn)
    # POSITION_TARGET_GLOBAL_INT reports the destination, also after arrival (Rover streams it)
    rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT, 100_000)
    rig.step(10)
    target = rig.of_type("POSITION_TARGET_GLOBAL_INT")[-1][1]
    exact = how in ("mission_item_int", "reposition", "global_int")  # float32 degrees and metres round
    assert (target.lat_int, target.lon_int) == (lat, lon) or not exact
    north, east = local_from_global(target.lat_int * 1e-7, target.lon_int * 1e-7, HOME)
    assert (east, north) == pytest.approx(point, abs=0.02 if exact else 0.5)  # a float32 degree is 0.42 m here
    rig.velocity(0.5, 0.0)  # a speed target has no destination: the report stops
    rig.step(2)
    n = len(rig.of_type("POSITION_TARGET_GLOBAL_INT"))
    rig.step(20)
    assert len(rig.of_type("POSITION_TARGET_GLOBAL_INT")) == n


def test_global_int_velocity_and_acceleration_rules(make_rig):  # noqa: F811
    rig = make_rig(start=(0.0, 0.0, 0.0), home=HOME)
    rig.guided_and_armed()
    mav = rig.client.mav
    # velocity only (position ignored), NED: 1 m/s north -> steer to north at 1 m/s
    mav.set_position_target_global_int_send(0, 1, 1, MAV.MAV_FRAME_GLOBAL_INT, 0b110111000111, 0, 0, 0, 1.0, 0.0,
                                            0, 0, 0, 0, 0, 0)
    rig.step(1)
    t = rig.sim.autopilot.target
    assert (t.kind, t.speed, t.theta) == ("heading", 1.0, pytest.approx(math.pi / 2))
    # acceleration not ignored: dropped, with ArduPilot's text
    lat, lon = _latlon_e7(5.0, 5.0)
    mav.set_position_target_global_int_send(0, 1, 1, MAV.MAV_FRAME_GLOBAL_INT, 0b110000111000, lat, lon, 0, 0, 0,
                                            0, 0, 0, 0, 0, 0)
    rig.step(2)
    assert rig.sim.autopilot.target.kind == "heading"
    assert rig.sim.statustexts[-1][1] == "Ignoring SET_POSITION_TARGET_GLOBAL_INT; set ACC_IGNORE in mask"
    mav.set_position_target_global_int_send(0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0b110111111000, lat, lon, 0, 0, 0,
                                            0, 0, 0, 0, 0, 0)  # not a global frame: ignored
    rig.step(1)
    assert rig.sim.autopilot.target.kind == "heading"


def test_guided_goto_refused_outside_guided(make_rig):  # noqa: F811
    rig = make_rig(home=HOME)
    mav = rig.client.mav
    lat, lon = _latlon_e7(5.0, 5.0)
    mav.mission_item_int_send(1, 1, 0, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_WAYPOINT, 2, 0, 0, 0,
                              0, 0, lat, lon, 0.0)
    assert [m.type for m in rig.step(1) if m.get_type() == "MISSION_ACK"] == [MAV.MAV_MISSION_ERROR]
    mav.command_int_send(1, 1, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, 0, lat, lon, 0.0)
    assert [m.result for m in rig.step(1) if m.get_type() == "COMMAND_ACK"] == [MAV.MAV_RESULT_DENIED]
    mav.command_int_send(1, 1, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, 0, 0, 0, 0.0)
    assert [m.result for m in rig.step(1) if m.get_type() == "COMMAND_ACK"] == [MAV.MAV_RESULT_DENIED]  # 0, 0
    # the change-mode flag enters GUIDED
    mav.command_int_send(1, 1, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_DO_REPOSITION, 0, 0, -1,
                         MAV.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, 0, lat, lon, 0.0)
    assert [m.result for m in rig.step(1) if m.get_type() == "COMMAND_ACK"] == [MAV.MAV_RESULT_ACCEPTED]
    assert rig.sim.autopilot.mode == 15 and rig.sim.autopilot.target.kind == "position"


def test_px4_reposition_in_hold_and_offboard_global_target(make_rig):  # noqa: F811
    rig = make_rig(autopilot="px4", home=HOME)
    sim, mav = rig.sim, rig.client.mav
    assert rig.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == MAV.MAV_RESULT_ACCEPTED
    point = (6.0, 8.0)
    lat, lon = _latlon_e7(*point)
    mav.command_int_send(1, 1, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_DO_REPOSITION, 0, 0, -1,
                         MAV.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, 0, lat, lon, 0.0)
    assert [m.result for m in rig.step(1) if m.get_type() == "COMMAND_ACK"] == [MAV.MAV_RESULT_ACCEPTED]
    assert _heartbeat_mode(rig) == (4 << 16) | (3 << 24)  # AUTO.LOITER: PX4's Hold
    rig.step(round(15 * sim.rate))
    assert _distance(sim, point) <= 0.5 + 1e-9 and sim.command == (0.0, 0.0)
    # OFFBOARD with a SET_POSITION_TARGET_GLOBAL_INT stream
    point2 = (0.0, 0.0)
    lat, lon = _latlon_e7(*point2)
    for _ in range(4):
        mav.set_position_target_global_int_send(0, 1, 1, MAV.MAV_FRAME_GLOBAL_INT, 0b110111111000, lat, lon, 0,
                                                0, 0, 0, 0, 0, 0, 0, 0)
        rig.step(10)
    assert rig.command(MAV.MAV_CMD_DO_SET_MODE, 1, 6).result == MAV.MAV_RESULT_ACCEPTED
    for _ in range(round(15 * sim.rate / 10)):
        mav.set_position_target_global_int_send(0, 1, 1, MAV.MAV_FRAME_GLOBAL_INT, 0b110111111000, lat, lon, 0,
                                                0, 0, 0, 0, 0, 0, 0, 0)
        rig.step(10)
    assert _distance(sim, point2) <= 0.5 + 1e-9


def _heartbeat_mode(rig: Rig) -> int:
    rig.step(round(rig.sim.rate))
    return rig.of_type("HEARTBEAT")[-1][1].custom_mode


def test_position_controller_slows_down_and_turns_on_the_spot():
    from nonholo_ctrl.mavlink.autopilot import ArduPilotRover, Target

    a = ArduPilotRover()
    a.armed, a.mode = True, 15
    for d in (0.1, 0.5, 1.0, 2.0, 5.0):
        v, omega = a.position_command(Target("position", point=(d, 0.0)), np.array([0.0, 0.0, 0.0]))
        assert v == pytest.approx(min(2.0, math.sqrt(2.0 * d))) and omega == 0.0
    v, omega = a.position_command(Target("position", point=(-3.0, 0.1)), np.array([0.0, 0.0, 0.0]))
    assert v == 0.0 and omega == pytest.approx(math.radians(120.0))  # behind: full turn rate, no speed
    v, omega = a.position_command(Target("position", speed=0.5, point=(3.0, 3.0)), np.array([0.0, 0.0, 0.0]))
    assert v == pytest.approx(0.5 * math.cos(math.pi / 4)) and omega == pytest.approx(2.0 * math.pi / 4)
