"""
A pymavlink session with the simulated rover
============================================

A pymavlink session with the simulated rover, run deterministically, printing what it measures.

    python examples/sim_rover_session.py

The rover listens on an OS-assigned loopback UDP port; this client sets GUIDED, arms, asks for
LOCAL_POSITION_NED and ATTITUDE at 50 Hz, drives two arcs with MAV_FRAME_BODY_NED velocity + yaw-rate setpoints
(type_mask 1479), then stops sending. Ticks are run with ``step_once`` (no wall clock), so every number printed
is reproducible: the largest difference between the reported pose and the closed-form unicycle arcs, the time
from the last setpoint to the stop, and the STATUSTEXT it sent.
"""

from __future__ import annotations

import math
import os

os.environ["MAVLINK20"] = "1"

import numpy as np
from pymavlink import mavutil

from nonholo_ctrl.mavlink import SimRover
from nonholo_ctrl.mavlink.frames import body_setpoint_from_command, pose_from_ned


def arc(q, v: float, omega: float, tau: float) -> np.ndarray:
    """Closed-form unicycle motion under constant (v, omega)."""
    x, y, th = q
    return np.array([x + v / omega * (math.sin(th + omega * tau) - math.sin(th)),
                     y - v / omega * (math.cos(th + omega * tau) - math.cos(th)), th + omega * tau])


def main() -> None:
    """Run the session and print its measurements."""
    sim = SimRover("udpin:127.0.0.1:0", start=(0.0, 0.0, 0.0))
    host, port = sim.address
    gcs = mavutil.mavlink_connection(f"udpout:{host}:{port}", source_system=255, source_component=190)
    received: list[tuple[float, object]] = []

    def tick(n: int = 1) -> None:
        for _ in range(n):
            t = sim.step_once()
            while (m := gcs.recv_msg()) is not None:
                received.append((t, m))

    try:
        gcs.mav.heartbeat_send(6, 8, 0, 0, 0)
        for command, p1, p2 in ((511, 32, 20_000), (511, 30, 20_000), (176, 1, 15), (400, 1, 0)):
            gcs.mav.command_long_send(1, 1, command, 0, p1, p2, 0, 0, 0, 0, 0)
            tick()
        acks = [(m.command, m.result) for _, m in received if m.get_type() == "COMMAND_ACK"]
        print("COMMAND_ACKs (command, result):", acks)
        q = sim.pose
        worst = 0.0
        for v, omega in ((0.8, 0.6), (1.0, -0.4)):
            vx, _, yaw_rate = body_setpoint_from_command(v, omega)
            t0 = sim.time
            gcs.mav.set_position_target_local_ned_send(0, 1, 1, 8, 1479, 0, 0, 0, vx, 0, 0, 0, 0, 0, 0, yaw_rate)
            v, omega = float(np.float32(vx)), -float(np.float32(yaw_rate))  # as sent (float32 fields)
            tick(50)
            att = {t: m for t, m in received if m.get_type() == "ATTITUDE" and t > t0}
            for t, m in received:
                if m.get_type() == "LOCAL_POSITION_NED" and t in att:
                    got = pose_from_ned(m.x, m.y, att[t].yaw)
                    want = arc(q, v, omega, t - t0)
                    err = np.abs(got - want)
                    err[2] = abs(math.remainder(got[2] - want[2], 2 * math.pi))
                    worst = max(worst, float(err.max()))
            q = arc(q, v, omega, sim.time - t0)
        last = t0  # the tick that read the last setpoint
        print(f"largest |reported pose - unicycle arc| over 2 s at 50 Hz: {worst:.2e}")
        tick(200)
        stop = min(t for t, m in received if m.get_type() == "LOCAL_POSITION_NED" and t > last
                   and m.vx == 0 and m.vy == 0)
        print(f"stopped {stop - last:.2f} s after the last setpoint")
        print("STATUSTEXT:", [m.text for _, m in received if m.get_type() == "STATUSTEXT"])
        print("mode after the stop (custom_mode):", [m.custom_mode for _, m in received
                                                     if m.get_type() == "HEARTBEAT"][-1])
    finally:
        gcs.close()
        sim.stop()


if __name__ == "__main__":
    main()
