"""An independent MAVLink client for the tests: DroneKit (PyPI ``dronekit2``) in its own process.

Usage: python dronekit_client.py PORT LAT LON -- connects to udp 127.0.0.1:PORT with ``wait_ready=True``, reads
mode, heading, armability, position and home, switches to GUIDED, arms, ``simple_goto``es (LAT, LON), then sends
the DroneKit guide's ``send_ned_velocity`` (SET_POSITION_TARGET_LOCAL_NED, LOCAL_NED, mask 0b0000111111000111) at
1 Hz for 3 s and reports when the rover stopped after the last one. Prints one JSON line; a failure prints
{"error": ...} and exits 1. Every wait is bounded (``timing.scaled``).
"""

from __future__ import annotations

import math
import sys
import time

from mavsdk_client import run_main, wait
from timing import scaled


def main(port: int, lat: float, lon: float) -> dict:
    """Drive the rover through DroneKit and report what it read."""
    from dronekit import LocationGlobalRelative, VehicleMode, connect
    from pymavlink import mavutil

    vehicle = connect(f"udpout:127.0.0.1:{port}", wait_ready=True, timeout=scaled(60), heartbeat_timeout=scaled(30))
    try:
        out: dict = {"mode": vehicle.mode.name, "heading": vehicle.heading, "is_armable": vehicle.is_armable,
                     "gps_fix": vehicle.gps_0.fix_type}
        g = vehicle.location.global_frame
        out["global_frame"] = None if g is None or g.alt is None else [g.lat, g.lon, g.alt]
        cmds = vehicle.commands
        cmds.download()
        cmds.wait_ready(timeout=scaled(20))
        home = vehicle.home_location
        out["home"] = None if home is None else [home.lat, home.lon, home.alt]
        out["mission_count"] = cmds.count
        vehicle.mode = VehicleMode("GUIDED")
        out["guided"] = bool(wait(lambda: vehicle.mode.name == "GUIDED", scaled(10), until=bool))
        vehicle.armed = True
        out["armed"] = bool(wait(lambda: vehicle.armed, scaled(10), until=bool))
        vehicle.simple_goto(LocationGlobalRelative(lat, lon, 0.0))

        def distance() -> float:
            here = vehicle.location.global_frame
            dn = (here.lat - lat) * 111_319.5
            de = (here.lon - lon) * 111_319.5 * math.cos(math.radians(lat))
            return math.hypot(dn, de)

        out["reached"] = bool(wait(lambda: distance() < 2.5 and vehicle.groundspeed < 0.05, scaled(40), until=bool))
        out["distance"] = distance()
        here = vehicle.location.global_frame
        out["arrived_at"] = [here.lat, here.lon]
        msg = vehicle.message_factory.set_position_target_local_ned_encode(
            0, 0, 0, mavutil.mavlink.MAV_FRAME_LOCAL_NED, 0b0000111111000111, 0, 0, 0, 1.0, 0.0, 0, 0, 0, 0, 0, 0)
        for _ in range(3):
            vehicle.send_mavlink(msg)
            time.sleep(1.0)
        vehicle.send_mavlink(msg)
        last = time.monotonic()
        out["moving_after_setpoints"] = vehicle.groundspeed
        out["stopped"] = bool(wait(lambda: vehicle.groundspeed == 0.0, scaled(10), until=bool))
        out["stopped_after"] = time.monotonic() - last
        out["mode_after_stop"] = vehicle.mode.name
        return out
    finally:
        vehicle.close()


if __name__ == "__main__":
    run_main(main, int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]))
