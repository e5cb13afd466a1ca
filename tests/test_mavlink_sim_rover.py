"""SimRover over real loopback UDP with a pymavlink client, ticks run deterministically (no wall clock)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mavlink_rig import MAV, Rig, client_for, pose_of, texts, unicycle_arc

from nonholo_ctrl.mavlink import SimRover

VY_IGNORE = 1 << 4


@pytest.fixture
def make_rig():
    made: list[Rig] = []

    def make(**kwargs) -> Rig:
        sim = SimRover("udpin:127.0.0.1:0", **kwargs)
        try:
            rig = Rig(sim, client_for(sim))
        except Exception:
            sim.stop()
            raise
        made.append(rig)
        rig.step(1)
        return rig

    try:
        yield make
    finally:
        for rig in made:
            rig.client.close()
            rig.sim.stop()


def _heartbeats(rig: Rig, since: float = -math.inf):
    return [m for _, m in rig.of_type("HEARTBEAT", since)]


def _poses(rig: Rig, since: float = -math.inf) -> list[tuple[float, np.ndarray, object]]:
    """(time, pose, LOCAL_POSITION_NED) for every tick with both LOCAL_POSITION_NED and ATTITUDE."""
    att = {round(t, 6): m for t, m in rig.of_type("ATTITUDE", since)}
    out = []
    for t, m in rig.of_type("LOCAL_POSITION_NED", since):
        if round(t, 6) in att:
            assert m.time_boot_ms == round(t * 1000)
            out.append((t, pose_of(m, att[round(t, 6)]), m))
    return out


def _set_rates(rig: Rig, hz: float = 50.0) -> None:
    for msg_id in (MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, MAV.MAVLINK_MSG_ID_ATTITUDE):
        ack = rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
        assert ack.result == MAV.MAV_RESULT_ACCEPTED


def test_heartbeat_and_default_rates(make_rig):
    rig = make_rig(start=(0.5, -0.25, 0.3))
    rig.step(100)  # 2 s at 50 Hz
    beats = _heartbeats(rig)
    assert len(beats) == 3  # t = 0, 1, 2 s
    hb = beats[-1]
    assert (hb.type, hb.autopilot, hb.custom_mode) == (MAV.MAV_TYPE_GROUND_ROVER, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, 0)
    assert hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED == 0
    for kind in ("LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT", "SYS_STATUS"):
        assert [t for t, _ in rig.of_type(kind)] == [0.0, 1.0, 2.0], kind  # 1 Hz by default
    lpn = rig.of_type("LOCAL_POSITION_NED")[-1][1]
    att = rig.of_type("ATTITUDE")[-1][1]
    assert (lpn.x, lpn.y) == pytest.approx((-0.25, 0.5), abs=1e-7)  # north = y, east = x
    assert att.yaw == pytest.approx(math.pi / 2 - 0.3, abs=1e-7)


def test_guided_arm_and_trajectory_matches_unicycle(make_rig):
    """Mask-1479 BODY_NED setpoints move the pose exactly as the unicycle predicts (to 1e-6)."""
    q0 = np.array([0.2, -0.1, 0.7])
    rig = make_rig(start=tuple(q0))
    _set_rates(rig)
    rig.step(50)
    assert len(rig.of_type("LOCAL_POSITION_NED", since=rig.sim.time - 1.0)) == 50  # 50 Hz granted
    rig.guided_and_armed()
    rig.step(2)
    hb = rig.command(MAV.MAV_CMD_REQUEST_MESSAGE, 0)  # heartbeat is not requestable: FAILED
    assert hb.result == MAV.MAV_RESULT_FAILED
    rig.step(50)
    assert _heartbeats(rig)[-1].custom_mode == 15
    assert _heartbeats(rig)[-1].base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED
    # piecewise-constant commands (v, omega) in our frame, each sent once, held by the rover.
    segments = [(0.8, 0.5), (1.2, -0.9), (-0.5, 0.3), (1.0, 0.0)]
    start = rig.sim.time
    q = rig.sim.pose
    assert np.allclose(q, q0, atol=0)  # nothing moved before the first setpoint
    worst = 0.0
    for v, omega in segments:
        t0 = rig.sim.time
        rig.velocity(v, -omega)  # yaw_rate is clockwise
        v, omega = float(np.float32(v)), -float(np.float32(-omega))  # the values as sent (float32 fields)
        rig.step(25)
        for t, pose, _ in _poses(rig, since=t0):
            if t > t0 + 1e-9:
                expect = unicycle_arc(q, v, omega, t - t0)
                err = np.abs(pose - expect)
                err[2] = abs((pose[2] - expect[2] + math.pi) % (2 * math.pi) - math.pi)
                worst = max(worst, float(err.max()))
        q = unicycle_arc(q, v, omega, rig.sim.time - t0)
    assert worst < 1e-6
    assert rig.sim.time - start == pytest.approx(2.0)
    assert np.abs(rig.sim.pose - q).max() < 1e-12  # the plant itself, not only the float32 telemetry


def test_positive_yaw_rate_turns_clockwise(make_rig):
    rig = make_rig(start=(0.0, 0.0, 0.0))
    _set_rates(rig)
    rig.guided_and_armed()
    t0 = rig.sim.time
    rig.velocity(0.5, 0.4)  # yaw_rate +0.4 rad/s: clockwise seen from above
    rig.step(50)
    poses = _poses(rig, since=t0 + 0.5)
    th = np.array([p[2] for _, p, _ in poses])
    assert np.all(np.diff(th) < 0)  # theta (counter-clockwise) decreases
    assert th[-1] == pytest.approx(-0.4 * (poses[-1][0] - t0), abs=1e-6)
    assert poses[-1][1][1] < 0  # heading east and turning right goes south
    yaw = [m.yaw for _, m in rig.of_type("ATTITUDE", since=t0 + 0.5)]
    assert yaw[-1] > yaw[0]  # NED yaw increases
    assert rig.of_type("ATTITUDE")[-1][1].yawspeed == pytest.approx(0.4, abs=1e-7)


def test_stops_three_seconds_after_last_setpoint_and_stays_guided(make_rig):
    rig = make_rig()
    _set_rates(rig)
    rig.guided_and_armed()
    for _ in range(10):  # 10 Hz for 1 s
        last = rig.sim.time
        rig.velocity(1.0, 0.0)
        rig.step(5)
    rig.step(250)  # 5 s without setpoints
    moving = [(t, m) for t, m in rig.of_type("LOCAL_POSITION_NED", since=last) if math.hypot(m.vx, m.vy) > 0]
    stopped_at = min(t for t, m in rig.of_type("LOCAL_POSITION_NED", since=last) if math.hypot(m.vx, m.vy) == 0)
    assert max(t for t, _ in moving) < stopped_at
    assert stopped_at - last == pytest.approx(3.0, abs=0.1)
    sent = texts(rig)
    assert len(sent) == 1
    assert sent[0][1] == "target not received last 3.0 secs, stopping"
    assert sent[0][0] == pytest.approx(stopped_at)
    assert all(hb.custom_mode == 15 for hb in _heartbeats(rig, since=stopped_at))
    xs = [m.y for _, m in rig.of_type("LOCAL_POSITION_NED", since=stopped_at)]
    assert max(xs) - min(xs) == 0.0  # it stays where it stopped


def test_mask_rules_clamp_and_frames(make_rig):
    rig = make_rig()
    _set_rates(rig)
    rig.guided_and_armed()
    # only VY_IGNORE set beside 1479's bits: the whole velocity group is ignored, yaw rate alone is used.
    rig.velocity(1.0, -0.5, mask=1479 | VY_IGNORE)
    rig.step(10)
    assert rig.sim.command == pytest.approx((0.0, 0.5))
    assert rig.sim.pose[:2] == pytest.approx((0.0, 0.0), abs=0)
    # one acceleration bit still set (AY_IGNORE): the group counts as ignored, so the setpoint is used.
    rig.velocity(0.25, 0.0, mask=1479 & ~(1 << 6))
    rig.step(1)
    assert rig.sim.command == pytest.approx((0.25, 0.0))
    # acceleration not ignored (bits 6-8 clear): dropped, with ArduPilot's notice; the previous target stays.
    rig.velocity(1.0, -0.5, mask=1479 & ~0b111_000_000)
    rig.step(2)
    assert rig.sim.command == pytest.approx((0.25, 0.0))
    assert texts(rig)[-1][1] == "Ignoring SET_POSITION_TARGET_LOCAL_NED; set ACC_IGNORE in mask"
    # above WP_SPEED (2 m/s): clamped; the telemetry speed is the clamped one.
    rig.velocity(5.0, 0.0)
    rig.step(3)
    lpn = rig.of_type("LOCAL_POSITION_NED")[-1][1]
    assert math.hypot(lpn.vx, lpn.vy) == pytest.approx(2.0, abs=1e-6)
    # reverse beyond the limit keeps its sign.
    rig.velocity(-5.0, 0.0)
    rig.step(1)
    assert rig.sim.command == pytest.approx((-2.0, 0.0))
    # frames other than 1, 7, 8, 9 are dropped.
    for frame in (0, 2, 3, 6, 10, 12, 20, 21):
        rig.velocity(1.0, 0.3, frame=frame)
        rig.step(1)
        assert rig.sim.command == pytest.approx((-2.0, 0.0)), frame
    for frame in (1, 7, 9):
        rig.velocity(0.5, 0.2, frame=frame)
        rig.step(1)
        assert rig.sim.command == pytest.approx((0.5, -0.2)), frame


def test_velocity_alone_steers_to_its_direction(make_rig):
    rig = make_rig(start=(0.0, 0.0, 0.0))  # facing east
    rig.guided_and_armed()
    rig.velocity(0.0, 0.0, mask=1479 | (1 << 11), frame=1, vy=0.0)  # zero NED velocity: heading north
    rig.velocity(1.0, 0.0, mask=1479 | (1 << 11), frame=1)  # 1 m/s north in LOCAL_NED: turn left to north
    rig.step(150)  # 3 s: heading error decays as exp(-2 t) (ATC_STR_ANG_P = 2)
    assert rig.sim.pose[2] == pytest.approx(math.pi / 2 - math.pi / 2 * math.exp(-6.0), abs=2e-3)
    rig.velocity(1.0, 0.0, mask=1479 | (1 << 11), frame=1)
    rig.step(150)
    assert rig.sim.pose[2] == pytest.approx(math.pi / 2, abs=1e-3)
    assert rig.sim.command[0] == pytest.approx(1.0)
    theta_k = rig.sim.pose[2] - rig.sim.command[1] * rig.sim.dt  # the command was computed before the last step
    assert rig.sim.command[1] == pytest.approx(2.0 * (math.pi / 2 - theta_k), abs=1e-12)  # ATC_STR_ANG_P = 2


def test_turn_rate_and_lateral_acceleration_limits(make_rig):
    rig = make_rig(params={"ATC_TURN_MAX_G": 0.2})
    rig.guided_and_armed()
    rig.velocity(0.0, -5.0)  # 286 deg/s > ATC_STR_RAT_MAX = 120 deg/s
    rig.step(1)
    assert rig.sim.command == pytest.approx((0.0, math.radians(120.0)))
    rig.velocity(2.0, -2.0)  # |v omega| = 4 m/s^2 > 0.2 g
    rig.step(1)
    assert rig.sim.command == pytest.approx((2.0, 0.2 * 9.80665 / 2.0))


def test_setpoints_ignored_outside_guided_and_when_disarmed(make_rig):
    rig = make_rig()
    rig.velocity(1.0, 0.0)  # MANUAL: ignored (handle_set_position_target_local_ned needs GUIDED)
    rig.step(5)
    assert rig.sim.autopilot.target is None
    assert rig.command(MAV.MAV_CMD_DO_SET_MODE, 1, 15).result == MAV.MAV_RESULT_ACCEPTED
    rig.velocity(1.0, 0.0)
    rig.step(5)
    assert rig.sim.autopilot.target is not None and rig.sim.command == (0.0, 0.0)  # disarmed: no motion
    assert rig.sim.pose == pytest.approx((0.0, 0.0, 0.0), abs=0)


def test_command_results(make_rig):
    rig = make_rig()
    assert rig.command(MAV.MAV_CMD_DO_SET_MODE, 1, 99).result == MAV.MAV_RESULT_FAILED  # no such mode
    assert rig.command(MAV.MAV_CMD_DO_SET_MODE, 0, 15).result == MAV.MAV_RESULT_UNSUPPORTED  # no custom flag
    assert rig.command(MAV.MAV_CMD_DO_SET_MODE, 1, 4).result == MAV.MAV_RESULT_ACCEPTED  # HOLD
    assert rig.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 2).result == MAV.MAV_RESULT_UNSUPPORTED
    assert rig.command(MAV.MAV_CMD_NAV_TAKEOFF).result == MAV.MAV_RESULT_UNSUPPORTED
    assert rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 27, 1e5).result == MAV.MAV_RESULT_FAILED  # RAW_IMU
    ack = rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_SYS_STATUS, -1)
    assert ack.result == MAV.MAV_RESULT_ACCEPTED and rig.sim.message_rate(MAV.MAVLINK_MSG_ID_SYS_STATUS) == 0
    rig.step(100)
    assert rig.of_type("SYS_STATUS", since=rig.sim.time - 1.9) == []
    ack = rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 1e6 / 10)
    assert rig.sim.message_rate(MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT) == pytest.approx(10.0)
    rig.command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, MAV.MAVLINK_MSG_ID_ATTITUDE, 50_000)  # 20 Hz on a 50 Hz loop
    t0 = rig.sim.time
    rig.step(100)
    assert len(rig.of_type("GLOBAL_POSITION_INT", since=t0)) == 20
    assert len(rig.of_type("ATTITUDE", since=t0)) == 40  # 2.5 ticks apart on average: exactly 20 Hz
    assert rig.command(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION).result == 0
    assert rig.of_type("AUTOPILOT_VERSION")[-1][1].capabilities & MAV.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert _heartbeats(rig)[-1].custom_mode == 4


def test_parameters_read_list_set(make_rig):
    rig = make_rig()
    rig.client.mav.param_request_list_send(1, 1)
    got = {m.param_id: m for m in rig.step(1) if m.get_type() == "PARAM_VALUE"}
    assert {k: v.param_value for k, v in got.items()} == pytest.approx(
        {"WP_SPEED": 2.0, "WP_RADIUS": 2.0, "ATC_STR_RAT_MAX": 120.0, "ATC_STR_ANG_P": 2.0, "ATC_TURN_MAX_G": 0.6,
         "GUID_TIMEOUT": 3.0})
    assert sorted(m.param_index for m in got.values()) == list(range(6))
    assert all(m.param_count == 6 for m in got.values())
    rig.client.mav.param_set_send(1, 1, b"WP_SPEED", 1.5, MAV.MAV_PARAM_TYPE_REAL32)
    echo = [m for m in rig.step(1) if m.get_type() == "PARAM_VALUE"]
    assert [(m.param_id, m.param_value) for m in echo] == [("WP_SPEED", 1.5)]
    rig.client.mav.param_set_send(1, 1, b"WP_SPEED", -3.0, MAV.MAV_PARAM_TYPE_REAL32)  # refused, value kept
    assert [m.param_value for m in rig.step(1) if m.get_type() == "PARAM_VALUE"] == [1.5]
    rig.client.mav.param_request_read_send(1, 1, b"GUID_TIMEOUT", -1)
    assert [m.param_value for m in rig.step(1) if m.get_type() == "PARAM_VALUE"] == [3.0]
    rig.client.mav.param_request_read_send(1, 1, b"", 2)
    assert [m.param_id for m in rig.step(1) if m.get_type() == "PARAM_VALUE"] == ["ATC_STR_RAT_MAX"]
    rig.guided_and_armed()
    rig.velocity(5.0, 0.0)
    rig.step(1)
    assert rig.sim.command == pytest.approx((1.5, 0.0))  # the new WP_SPEED clamps


def test_attitude_target_thrust_and_yaw_rate(make_rig):
    rig = make_rig()
    rig.guided_and_armed()
    rig.client.mav.set_attitude_target_send(0, 1, 1, 0b0000_0011, [1, 0, 0, 0], 0, 0, 0.3, 0.5)
    rig.step(1)
    assert rig.sim.command == pytest.approx((1.0, -0.3))  # thrust 0.5 x WP_SPEED 2; yaw rate clockwise
    rig.client.mav.set_attitude_target_send(0, 1, 1, 0b0100_0011, [1, 0, 0, 0], 0, 0, 0.3, 0.9)
    rig.step(1)
    assert rig.sim.command == pytest.approx((1.0, -0.3))  # THROTTLE_IGNORE: dropped


def test_dynamic_unicycle_plant_first_order_speed(make_rig):
    rig = make_rig(plant="dynamic_unicycle")
    _set_rates(rig)
    rig.guided_and_armed()
    t0 = rig.sim.time
    rig.velocity(1.0, 0.0)
    rig.step(26)
    for t, m in rig.of_type("LOCAL_POSITION_NED", since=t0 + 0.1):
        assert math.hypot(m.vx, m.vy) == pytest.approx(1.0 - math.exp(-10.0 * (t - t0)), abs=1e-5)  # k1 = 10


def test_noise_and_latency(make_rig):
    rig = make_rig(noise=0.01, seed=3)
    _set_rates(rig)
    rig.step(200)
    xs = np.array([m.y for _, m in rig.of_type("LOCAL_POSITION_NED", since=0.2)])
    assert len(xs) > 150 and 0.008 < xs.std() < 0.012 and abs(xs.mean()) < 0.003
    slow = make_rig(latency=0.2)
    t_send = slow.sim.time
    slow.client.mav.command_long_send(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    slow.step(30)
    (t_ack, _), = slow.of_type("COMMAND_ACK")
    assert t_ack - t_send == pytest.approx(0.4, abs=1e-9)  # 0.2 s in, 0.2 s out


def test_px4_offboard_rules(make_rig):
    rig = make_rig(autopilot="px4")
    _set_rates(rig)
    assert _heartbeats(rig)[-1].autopilot == MAV.MAV_AUTOPILOT_PX4
    assert rig.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == MAV.MAV_RESULT_ACCEPTED
    ack = rig.command(MAV.MAV_CMD_DO_SET_MODE, 1, 6)
    assert ack.result == MAV.MAV_RESULT_TEMPORARILY_REJECTED  # no setpoint stream yet
    rig.velocity(0.5, 0.3)
    rig.step(5)
    assert rig.command(MAV.MAV_CMD_DO_SET_MODE, 1, 6).result == MAV.MAV_RESULT_TEMPORARILY_REJECTED  # one is no stream
    for _ in range(6):  # 10 Hz
        rig.velocity(0.5, 0.3)
        rig.step(5)
    assert rig.command(MAV.MAV_CMD_DO_SET_MODE, 1, 6).result == MAV.MAV_RESULT_ACCEPTED
    for _ in range(12):
        rig.velocity(0.5, 0.3)
        rig.step(5)
    assert _heartbeats(rig)[-1].custom_mode == 6 << 16
    for _ in range(5):
        last = rig.sim.time
        rig.velocity(0.5, 0.3)
        rig.step(5)
    assert rig.sim.command == pytest.approx((0.5, 0.0))  # PX4 rovers ignore the yaw rate
    rig.step(100)
    left = [t for t, m in rig.of_type("HEARTBEAT", since=last) if m.custom_mode != 6 << 16]
    assert rig.sim.autopilot.mode == (4 << 16) | (3 << 24)  # HOLD (AUTO_LOITER)
    left_at = min(t for t, _ in rig.of_type("STATUSTEXT", since=last))
    assert left_at - last == pytest.approx(1.0, abs=0.1)
    assert left and min(left) >= left_at
    assert rig.sim.command == (0.0, 0.0)
