"""Bridge parts without a vehicle process: the stepper's external-plant sampling, pose bookkeeping, saturation,
the PX4 velocity-direction command; and a lost vehicle heartbeat against a scripted vehicle on loopback."""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
import pytest
from bridge_rig import ScriptedVehicle, drive_process, stop_process
from mavlink_rig import MAV, wait_for
from timing import scaled

from nonholo_ctrl.loop import ClosedLoop
from nonholo_ctrl.mavlink.bridge import BridgeError, PoseTracker, final_goal, px4_velocity, saturate
from nonholo_ctrl.paths import reeds_shepp
from nonholo_ctrl.registry import LAWS, plant_for
from nonholo_ctrl.simulate import simulate


@pytest.mark.parametrize("name", ["circle", "path_follower", "pomet", "polar"])
def test_step_measured_on_the_plants_states_reproduces_simulate(name):
    """Feeding the exact plant states back through step_measured is simulate's run, bit for bit."""
    law = LAWS[name].build(**LAWS[name].example)
    plant = plant_for(law)
    q0 = np.array([-0.4, 0.3, 0.5])
    ref = simulate(plant, law, q0, 2.0, 0.02)
    loop = ClosedLoop(plant, law, 0.02)
    loop.reset(q0)
    q, inputs = q0, []
    for _ in range(len(ref.time) - 1):
        s = loop.step_measured(q)
        inputs.append(s.u)
        q = plant.step(s.t, q, s.u, 0.02)
    assert np.array_equal(np.array(inputs), ref.inputs[:-1])


def test_step_measured_skips_to_a_later_sample_never_back():
    law = LAWS["path_follower"].build(**LAWS["path_follower"].example)
    loop = ClosedLoop(plant_for(law), law, 0.02)
    loop.reset([-3.0, 0.5, 0.0])
    assert loop.step_measured([-3.0, 0.5, 0.0]).t == 0.0
    assert loop.step_measured([-3.0, 0.5, 0.0], i=5).t == pytest.approx(0.1)
    assert loop.i == 6
    with pytest.raises(ValueError, match="i"):
        loop.step_measured([-3.0, 0.5, 0.0], i=2)


class _Msg:
    def __init__(self, kind, ms, **fields):
        self._kind, self.time_boot_ms = kind, ms
        self.__dict__.update(fields)

    def get_type(self):
        return self._kind


def test_pose_tracker_ignores_old_and_repeated_stamps_and_ages():
    p = PoseTracker()
    assert p.age(0.0) == math.inf and not p.fresh
    assert p.add(_Msg("LOCAL_POSITION_NED", 100, x=1.0, y=2.0), 10.0)
    assert p.add(_Msg("ATTITUDE", 100, yaw=0.0), 10.01)
    assert p.fresh
    pose = p.pose()
    assert pose.time_boot_ms == 100 and np.allclose(pose.q, [2.0, 1.0, math.pi / 2])  # x east = NED y
    assert pose.completed == 10.01
    assert not p.fresh  # used
    assert not p.add(_Msg("LOCAL_POSITION_NED", 99, x=9.0, y=9.0), 10.02)
    assert not p.add(_Msg("ATTITUDE", 100, yaw=3.0), 10.02)
    assert p.ignored["out_of_order"] == 2 and not p.fresh
    assert p.age(10.5) == pytest.approx(0.5)
    assert p.add(_Msg("LOCAL_POSITION_NED", 120, x=1.5, y=2.0), 10.03)
    assert not p.fresh  # a new position alone is not a new pose
    assert p.add(_Msg("ATTITUDE", 120, yaw=0.1), 10.04) and p.fresh
    assert np.allclose(p.pose().q, [2.0, 1.5, math.pi / 2 - 0.1])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_pose_tracker_never_takes_a_non_finite_or_future_pose(bad):
    """A NaN / inf coordinate or yaw, or a time_boot_ms beyond what the vehicle's clock can have reached since the
    last pose (+ FUTURE_SLACK_MS), is counted and never becomes the pose; the pose ages meanwhile."""
    p = PoseTracker()
    p.add(_Msg("LOCAL_POSITION_NED", 100, x=1.0, y=2.0, vx=0.0, vy=0.0), 10.0)
    p.add(_Msg("ATTITUDE", 100, yaw=0.0), 10.0)
    p.pose()
    assert not p.add(_Msg("LOCAL_POSITION_NED", 120, x=bad, y=2.0, vx=0.0, vy=0.0), 10.02)
    assert not p.add(_Msg("LOCAL_POSITION_NED", 120, x=1.0, y=bad, vx=0.0, vy=0.0), 10.02)
    assert not p.add(_Msg("ATTITUDE", 120, yaw=bad), 10.02)
    assert p.ignored["non_finite"] == 3 and not p.fresh and (p.position.north, p.position.east) == (1.0, 2.0)
    # 0.5 s later the vehicle's clock can be at most 100 + 500 + 1000 ms
    assert not p.add(_Msg("LOCAL_POSITION_NED", 1601, x=9.0, y=9.0, vx=0.0, vy=0.0), 10.5)
    assert not p.add(_Msg("ATTITUDE", 1601, yaw=1.0), 10.5)
    assert p.ignored["future"] == 2 and p.age(10.5) == pytest.approx(0.5)
    assert p.add(_Msg("LOCAL_POSITION_NED", 1600, x=1.5, y=2.0, vx=bad, vy=0.0), 10.5)
    assert p.velocity is None  # a non-finite velocity is not a measured motion


def test_saturation_keeps_the_curvature_px4_direction_and_goal():
    w_max = math.radians(120)
    v, w = saturate(3.0, -4.0, 2.0, w_max)  # omega binds: one factor w_max / 4 for both
    assert (v, w) == pytest.approx((3.0 * w_max / 4.0, -w_max)) and w / v == pytest.approx(-4.0 / 3.0)
    v, w = saturate(-4.0, 1.0, 2.0, w_max)  # v binds
    assert (v, w) == pytest.approx((-2.0, 0.5))
    assert saturate(-0.5, 0.1, math.inf, math.inf) == (-0.5, 0.1)
    with pytest.raises(ValueError, match="finite"):
        saturate(math.nan, 0.0, 1.0, 1.0)
    vx, vy = px4_velocity(1.0, 1.0, 2.0)  # turn left: the body vector points left (body y right: vy < 0)
    assert (vx, vy) == pytest.approx((math.cos(0.5), -math.sin(0.5)))
    assert px4_velocity(1.0, 100.0, 2.0) == pytest.approx((0.0, -1.0))  # at most a quarter turn
    assert px4_velocity(-1.0, 0.0, 2.0) == (-1.0, -0.0)  # reverse points backwards (PX4 turns round)
    path = reeds_shepp((0.0, 0.0, 0.0), (0.0, 0.6, 0.0), 0.5, 1.0)
    law = LAWS["path_follower"].build(points=path.points, speeds=path.speeds, tolerances=path.tolerances)
    assert np.array_equal(final_goal(law), [0.0, 0.6, 0.0])
    assert np.array_equal(final_goal(LAWS["circle"].build(goal=(1.0, -1.0, 0.5))), [1.0, -1.0, 0.5])


def test_lost_vehicle_heartbeat_stops_the_drive():
    with ScriptedVehicle() as vehicle:
        vehicle.pose = (-1.0, 0.0, 0.0)
        bridge = drive_process("--connect", f"udpout:127.0.0.1:{vehicle.port}", "--goal", "0,0,0",
                               "--heartbeat-timeout", "1.0", "--timeout", "5")
        try:
            assert wait_for(lambda: vehicle.armed, 15.0)
            vehicle.poses.set()
            assert wait_for(lambda: vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED"), 5.0)
            vehicle.heartbeats.clear()  # poses keep coming, the heartbeat stops
            silent = time.monotonic()
            _, err = bridge.communicate(timeout=10)
            exited = time.monotonic()
        finally:
            stop_process(bridge)
    assert bridge.returncode == 5
    assert "vehicle heartbeat lost: none for 1." in err, err
    # the bridge's own measure of the silence when it stopped (the interpreter's exit takes > 1 s under load)
    reported = float(err.split("none for ")[1].split(" s")[0])
    assert 1.0 <= reported <= 1.0 + scaled(0.1), err
    assert exited > silent
    last = [m for t, m in vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED")][-3:]
    assert all((m.vx, m.yaw_rate) == (0.0, 0.0) for m in last)
    assert MAV.MAV_CMD_DO_SET_MODE in [m.command for _, m in vehicle.of_type("COMMAND_LONG")][-1:]


def test_pilot_taking_over_stops_the_drive():
    """The vehicle's HEARTBEAT leaves GUIDED (a pilot switched to MANUAL): the bridge stops sending at once,
    commands nothing (no zero setpoint, no HOLD over the pilot's mode) and exits 6."""
    with ScriptedVehicle() as vehicle:
        vehicle.pose = (-1.0, 0.0, 0.0)
        bridge = drive_process("--connect", f"udpout:127.0.0.1:{vehicle.port}", "--goal", "0,0,0", "--timeout", "5")
        try:
            assert wait_for(lambda: vehicle.armed, 15.0)
            vehicle.poses.set()
            assert wait_for(lambda: vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED"), 5.0)
            commands = len(vehicle.of_type("COMMAND_LONG"))
            vehicle.mode = 0
            switched = time.monotonic()
            _, err = bridge.communicate(timeout=10)
        finally:
            stop_process(bridge)
    assert bridge.returncode == 6
    assert err.strip().splitlines()[-1] == "nonholo-ctrl drive: error: pilot took over: mode MANUAL"
    assert len(vehicle.of_type("COMMAND_LONG")) == commands  # no HOLD over the pilot's MANUAL
    after = [m for t, m in vehicle.of_type("SET_POSITION_TARGET_LOCAL_NED") if t > switched + 0.2 + 0.1]
    assert after == []  # the next heartbeat (0.2 s) showed MANUAL: nothing was sent after it
    assert vehicle.mode == 0


class _FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _commanding_bridge(acks_at: dict[int, list]):
    """A bridge on a socket nobody answers, its clock advanced 10 ms per pump; ``acks_at[k]``: the COMMAND_ACKs
    that arrive at pump k. Returns (bridge, COMMAND_LONGs sent as (command, confirmation))."""
    from mavlink_rig import free_udp_port

    from nonholo_ctrl.mavlink.bridge import Bridge

    clock = _FakeClock()
    bridge = Bridge(f"udpout:127.0.0.1:{free_udp_port()}", LAWS["circle"].build(), clock=clock, command_tries=4)
    session = bridge.session
    session.target = (1, 1)
    sent: list[tuple[int, int]] = []
    session.link.mav.command_long_send = lambda sys_, comp, cmd, conf, *p: sent.append((cmd, conf))
    pumps = {"k": 0}

    def pump(wait: float = 0.0) -> None:
        pumps["k"] += 1
        clock.t += 0.01
        session.acks.extend(acks_at.get(pumps["k"], []))

    session.pump = pump
    return bridge, sent


ARM, INTERVAL = MAV.MAV_CMD_COMPONENT_ARM_DISARM, MAV.MAV_CMD_SET_MESSAGE_INTERVAL
ACCEPTED = MAV.MAV_RESULT_ACCEPTED


def _ack(command: int, result: int, target_system: int = 255, target_component: int = 191):
    return MAV.MAVLink_command_ack_message(command, result, 0, 0, target_system, target_component)


def test_command_in_progress_waits_without_retransmitting():
    """IN_PROGRESS at 0.05 s, ACCEPTED at 2.5 s (past the 1 s retry period): one COMMAND_LONG, done."""
    bridge, sent = _commanding_bridge({5: [_ack(ARM, MAV.MAV_RESULT_IN_PROGRESS)], 250: [_ack(ARM, ACCEPTED)]})
    try:
        assert bridge.session.command(ARM, "arming", 1)
    finally:
        bridge.close()
    assert sent == [(ARM, 0)]


def test_command_retransmitted_with_confirmation_and_acks_for_others_ignored():
    """ACKs for another command or addressed to another GCS never count; the command goes out 4 times with
    confirmation 0..3, 1 s apart, then one line naming the command."""
    others = [_ack(MAV.MAV_CMD_DO_SET_MODE, ACCEPTED), _ack(ARM, ACCEPTED, target_system=254)]
    bridge, sent = _commanding_bridge({k: others for k in range(1, 500, 7)})
    try:
        with pytest.raises(BridgeError, match=r"^no COMMAND_ACK for arming after 4 tries 1 s apart$") as caught:
            bridge.session.command(ARM, "arming", 1)
        assert caught.value.code == 3
        assert bridge.clock() == pytest.approx(4.0, abs=0.02)
    finally:
        bridge.close()
    assert sent == [(ARM, k) for k in range(4)]


def test_a_lost_ack_costs_one_retry_period():
    """The first ACK lost, the retransmission's ACK at once: done in one period (1 s) and two sends."""
    bridge, sent = _commanding_bridge({101: [_ack(INTERVAL, ACCEPTED)]})
    try:
        assert bridge.session.command(INTERVAL, "SET_MESSAGE_INTERVAL(32)", 32, 20000)
        assert bridge.clock() <= 1.0 + 0.02
    finally:
        bridge.close()
    assert sent == [(INTERVAL, 0), (INTERVAL, 1)]


def test_datagram_reader_loses_only_the_bad_datagram():
    """On UDP a truncated, corrupt or junk datagram costs itself only: the valid datagrams around it (one of them
    holding two packets) all come through, each bad one counted once."""
    import socket
    from contextlib import closing

    from nonholo_ctrl.mavlink.link import DatagramReader, mavutil

    link = mavutil().mavlink_connection("udpin:127.0.0.1:0", source_system=1, source_component=1)
    enc = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
    lpn = [bytes(enc.local_position_ned_encode(ms, 1.0, 2.0, 0, 0, 0, 0).pack(enc)) for ms in (10, 20, 30, 40)]
    corrupt = bytearray(lpn[1])
    corrupt[12] ^= 0x40
    datagrams = [lpn[0], lpn[1][:-5], bytes(corrupt), b"\x01\x02junk", lpn[2] + lpn[3], lpn[1]]
    got = []
    try:
        with closing(socket.socket(socket.AF_INET, socket.SOCK_DGRAM)) as tx:
            for d in datagrams:
                tx.sendto(d, link.port.getsockname())
            reader = DatagramReader(link)
            end = time.monotonic() + scaled(2.0)
            while len(got) < len(datagrams) and time.monotonic() < end:
                msgs = reader.read()
                if msgs is None:
                    link.select(0.01)
                else:
                    got.append([m.time_boot_ms for m in msgs])
    finally:
        link.close()
    assert got == [[10], [], [], [], [30, 40], [20]]
    assert reader.bad == 3


def test_a_stray_interval_ack_cannot_leave_a_pose_message_at_the_default_rate():
    """The one-in-twenty stale pose: COMMAND_ACK does not say which message a SET_MESSAGE_INTERVAL was for, so a
    late (duplicated) ACK of SET_MESSAGE_INTERVAL(32) passes for that of (30) whose COMMAND_LONG was lost, and
    ATTITUDE stays at the vehicle's 1 Hz default. The start-up's last step checks the stream itself: no ATTITUDE at
    half the rate within one period, so SET_MESSAGE_INTERVAL(30) goes out again; an ACK alone no longer ends it
    (here the vehicle ACKs every try and never streams: all four tries are sent, then a warning)."""
    stray = [_ack(INTERVAL, ACCEPTED)]
    bridge, sent = _commanding_bridge({1: stray, 3: stray, **{k: stray for k in range(110, 500, 100)}})
    session = bridge.session
    try:
        session.stream(MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50.0)
        session.stream(MAV.MAVLINK_MSG_ID_ATTITUDE, 50.0)  # "done" by the stray ACK at pump 3
        assert sent == [(INTERVAL, 0), (INTERVAL, 0)]
        started = bridge.clock()
        session.confirm_stream(MAV.MAVLINK_MSG_ID_ATTITUDE, 50.0)
    finally:
        bridge.close()
    assert sent == [(INTERVAL, 0), (INTERVAL, 0), *((INTERVAL, k) for k in range(4))]
    assert bridge.clock() - started == pytest.approx(1.0 + 4.0, abs=0.05)  # one period waiting, then four tries


def test_confirm_stream_is_immediate_when_the_message_streams():
    bridge, sent = _commanding_bridge({})
    session = bridge.session
    try:
        session.arrivals[MAV.MAVLINK_MSG_ID_ATTITUDE] = deque(bridge.clock() - 0.005 * k for k in range(100))
        session.confirm_stream(MAV.MAVLINK_MSG_ID_ATTITUDE, 50.0)
    finally:
        bridge.close()
    assert sent == [] and bridge.clock() < 0.05


def test_datagram_reader_skips_unwanted_messages_undecoded():
    """With ``wanted``, a one-frame datagram of another id is skipped (counted), a wanted one decoded."""
    import socket
    from contextlib import closing

    from nonholo_ctrl.mavlink.link import DatagramReader, mavutil

    link = mavutil().mavlink_connection("udpin:127.0.0.1:0", source_system=1, source_component=1)
    enc = MAV.MAVLink(None, srcSystem=1, srcComponent=1)
    frames = [bytes(enc.vfr_hud_encode(1.0, 1.0, 90, 10, 20.0, 0.0).pack(enc)),
              bytes(enc.attitude_encode(10, 0, 0, 0.5, 0, 0, 0).pack(enc))]
    got = []
    try:
        with closing(socket.socket(socket.AF_INET, socket.SOCK_DGRAM)) as tx:
            for d in frames:
                tx.sendto(d, link.port.getsockname())
            reader = DatagramReader(link, {MAV.MAVLINK_MSG_ID_ATTITUDE})
            end = time.monotonic() + scaled(2.0)
            while len(got) < len(frames) and time.monotonic() < end:
                msgs = reader.read()
                if msgs is None:
                    link.select(0.01)
                else:
                    got.append([m.get_type() for m in msgs])
    finally:
        link.close()
    assert got == [[], ["ATTITUDE"]] and reader.skipped == 1 and reader.bad == 0


def _paced_drive(arrivals: list[tuple[float, int]], rate: float = 50.0) -> list[tuple[float, int]]:
    """The drive loop on a fake clock fed poses (arrival s, time_boot_ms) at (0, 2, 0), 1 ms per pump, a select
    waiting until the next arrival or its timeout; returns the samples run as (clock, pose time_boot_ms)."""
    from mavlink_rig import free_udp_port

    from nonholo_ctrl.mavlink.bridge import Bridge
    from nonholo_ctrl.mavlink.session import Ending

    clock = _FakeClock()
    bridge = Bridge(f"udpout:127.0.0.1:{free_udp_port()}", LAWS["circle"].build(), clock=clock, rate=rate)
    drive, session = bridge.drive, bridge.session
    session.target = (1, 1)
    session.link.mav.set_position_target_local_ned_send = lambda *a: None
    queue = deque(sorted(arrivals))

    def deliver() -> None:
        while queue and queue[0][0] <= clock.t:
            _, ms = queue.popleft()
            drive.on_message(_Msg("LOCAL_POSITION_NED", ms, x=2.0, y=0.0, vx=0.0, vy=0.0), "LOCAL_POSITION_NED",
                             clock.t)
            drive.on_message(_Msg("ATTITUDE", ms, yaw=math.pi / 2), "ATTITUDE", clock.t)

    def pump(wait: float = 0.0) -> None:
        clock.t += 0.001
        deliver()

    def select(timeout: float) -> None:  # returns when a datagram comes, as the socket's select does
        clock.t = min(clock.t + timeout, queue[0][0]) if queue else clock.t + timeout
        deliver()

    def check(now: float, started: float) -> None:
        if not queue and now > arrivals[-1][0] + 0.1:
            raise Ending("duration", "done")

    samples = []
    real = drive.sample

    def sample(now: float) -> bool:
        samples.append((now, drive.poses.position.time_boot_ms))
        return real(now)

    session.pump, session.link.select, drive.check, drive.sample = pump, select, check, sample
    deliver()
    try:
        with pytest.raises(Ending):
            drive._drive()
    finally:
        bridge.close()
    return samples


def test_a_pose_after_a_late_sample_is_sampled_at_once_but_a_flood_is_paced():
    """50 Hz: the pose of 40 ms arrives 5 ms after the late one of 20 ms (sampled at 35 ms): by the vehicle's clock
    it is a new period's, sampled within a pump of its arrival, not held to half a period after the late sample.
    Poses stamped 1 ms apart (a flood) are sampled at most once per half period (10 ms)."""
    on_time = [(0.0, 0), (0.035, 20), (0.040, 40), (0.060, 60)]
    samples = _paced_drive(on_time)
    assert [ms for _, ms in samples] == [0, 20, 40, 60]
    lag = {ms: t - arrival for (t, ms), (arrival, _) in zip(samples, on_time, strict=True)}
    assert lag[40] <= 0.0015 and lag[60] <= 0.0015
    flood = [(0.1 + 0.001 * k, 100 + k) for k in range(60)]
    times = [t for t, _ in _paced_drive([(0.0, 0), *flood])]
    assert len(times) >= 5 and min(np.diff(times)) >= 0.010 - 1e-9
