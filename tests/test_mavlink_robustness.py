"""Garbage, truncated packets, foreign system ids and unsigned packets change nothing and crash nothing."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from mavlink_rig import MAV, Rig, client_for, texts

from nonholo_ctrl.mavlink import SimRover

KEY = bytes(range(32))


def _snapshot(sim: SimRover):
    a = sim.autopilot
    return (a.mode, a.armed, a.target, {n: a.params[n] for n in a.params}, tuple(sim.pose), sim.command,
            {m: sim.message_rate(m) for m in (1, 30, 32, 33)})


def _valid_packets(rig: Rig) -> list[bytes]:
    """Encoded packets that would each change the state if delivered whole."""
    mav = rig.client.mav
    msgs = [
        mav.command_long_encode(1, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0),
        mav.command_long_encode(1, 1, MAV.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0),
        mav.command_long_encode(1, 1, MAV.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 32, -1, 0, 0, 0, 0, 0),
        mav.set_position_target_local_ned_encode(0, 1, 1, 8, 1479, 0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0.5),
        mav.param_set_encode(1, 1, b"WP_SPEED", 0.5, MAV.MAV_PARAM_TYPE_REAL32),
    ]
    return [bytes(m.pack(mav)) for m in msgs]


@pytest.fixture
def guided_rig():
    sim = SimRover("udpin:127.0.0.1:0")
    rig = Rig(sim, client_for(sim))
    try:
        rig.step(1)
        rig.guided_and_armed()
        rig.step(5)
        yield rig
    finally:
        rig.client.close()
        sim.stop()


def test_ten_thousand_random_and_truncated_packets(guided_rig):
    rig, sim = guided_rig, guided_rig.sim
    before = _snapshot(sim)
    rng = np.random.default_rng(12)
    valid = _valid_packets(rig)
    host, port = sim.address
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        for i in range(10_000):
            if i % 2:
                pkt = valid[i % len(valid)]
                data = pkt[: int(rng.integers(1, len(pkt)))]  # truncated: never whole
            else:
                data = rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8).tobytes()
                if i % 4 == 0:
                    data = b"\xfd" + data  # looks like a MAVLink 2 start
            raw.sendto(data, (host, port))
            if i % 200 == 199:  # a burst of 200 datagrams per tick (well inside the socket buffer)
                sim.step_once()
    rig.step(60)
    assert _snapshot(sim)[:4] == before[:4]
    assert _snapshot(sim)[5:] == before[5:]
    assert sim.counts["errors"] == 0
    assert sim.counts["bad"] > 1000
    assert [m for _, m in rig.log if m.get_type() == "COMMAND_ACK"][2:] == []  # only the two of the set-up
    # still alive and still obeying valid commands
    assert rig.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == MAV.MAV_RESULT_ACCEPTED
    assert not sim.autopilot.armed


def test_a_truncated_datagram_does_not_swallow_the_next_one(guided_rig):
    rig, sim = guided_rig, guided_rig.sim
    disarm = _valid_packets(rig)[0]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as raw:
        raw.sendto(disarm[:10], sim.address)  # a header promising more bytes than the datagram has
        raw.sendto(disarm, sim.address)
    bad = sim.counts["bad"]
    acks = [m for m in rig.step(2) if m.get_type() == "COMMAND_ACK"]
    assert [(m.command, m.result) for m in acks] == [(MAV.MAV_CMD_COMPONENT_ARM_DISARM, MAV.MAV_RESULT_ACCEPTED)]
    assert not sim.autopilot.armed and sim.counts["bad"] == bad + 1


def test_garbage_on_a_tcp_stream():
    sim = SimRover("tcpin:127.0.0.1:0")
    try:
        host, port = sim.address
        rng = np.random.default_rng(5)
        with socket.create_connection((host, port), timeout=5) as s:
            sim.step_once()  # accepts the connection
            for _ in range(20):
                s.sendall(rng.integers(0, 256, 5000, dtype=np.uint8).tobytes())
                sim.step_once()
            mav = MAV.MAVLink(None, srcSystem=255, srcComponent=190)
            s.sendall(b"\x00" * 300 + bytes(mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)))
            for _ in range(5):
                sim.step_once()
        assert sim.counts["errors"] == 0 and sim.counts["bad"] > 0
        assert sim.autopilot.armed  # the valid packet after the garbage got through
    finally:
        sim.stop()


def test_foreign_system_id_is_ignored(guided_rig):
    rig, sim = guided_rig, guided_rig.sim
    before = _snapshot(sim)
    mav = rig.client.mav
    mav.command_long_send(2, 1, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)
    mav.command_long_send(1, 7, MAV.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)  # another component
    rig.velocity(1.0, 0.5, target=2)
    mav.param_set_send(3, 1, b"WP_SPEED", 0.5, MAV.MAV_PARAM_TYPE_REAL32)
    got = rig.step(20)
    assert _snapshot(sim) == before
    assert [m for m in got if m.get_type() in ("COMMAND_ACK", "PARAM_VALUE")] == []
    assert sim.counts["foreign"] == 4


def test_signing_rejects_unsigned_and_wrong_key():
    sim = SimRover("udpin:127.0.0.1:0", signing_key=KEY)
    clients = []
    try:
        unsigned = Rig(sim, client_for(sim))
        clients.append(unsigned.client)
        unsigned.step(2)
        before = _snapshot(sim)
        assert unsigned.command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1, ticks=3) is None
        unsigned.velocity(1.0, 0.0)
        unsigned.step(3)
        wrong = Rig(sim, client_for(sim, key=bytes(32)))
        clients.append(wrong.client)
        assert wrong.command(MAV.MAV_CMD_DO_SET_MODE, 1, 15, ticks=3) is None
        assert _snapshot(sim) == before
        assert sim.counts["bad"] == 5  # 2 heartbeats, ARM, setpoint, SET_MODE: every one refused
        assert sim.link.mav.signing.badsig_count == 2  # the wrong key's two packets
        signed = Rig(sim, client_for(sim, key=KEY))
        clients.append(signed.client)
        signed.guided_and_armed()
        assert sim.autopilot.armed and sim.autopilot.mode == 15
        beat = next(m for m in signed.step(60) if m.get_type() == "HEARTBEAT")
        assert beat._signed  # what the rover sends is signed too
        assert texts(signed) == []
    finally:
        for c in clients:
            c.close()
        sim.stop()
