"""MAVSDK (PyPI ``mavsdk``) as a ground station in its own process: telemetry home / health / position / heading,
offboard body velocity, then ``Action.goto_location``.

Usage: python mavsdk_gcs_client.py PORT LAT LON -- connects to udp 127.0.0.1:PORT and prints one JSON line with
what MAVSDK saw; a failure prints {"error": ...} and exits 1. Every wait is bounded (``timing.scaled``).
"""

from __future__ import annotations

import math
import sys
import time

from mavsdk_client import run_main, wait
from timing import scaled


def main(port: int, lat: float, lon: float) -> dict:
    """Read telemetry, drive offboard, go to (lat, lon) through MAVSDK; report what it read."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import Offboard, VelocityBodyYawspeed
    from mavsdk.plugins.telemetry import Telemetry

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = sdk.first_autopilot(scaled(10.0))
        if system is None:
            return {"error": "no autopilot seen"}
        telemetry, action, offboard = Telemetry(system), Action(system), Offboard(system)
        out: dict = {}
        health = wait(telemetry.health, scaled(10), until=lambda h: h.is_home_position_ok and h.is_global_position_ok
                      and h.is_gyrometer_calibration_ok and h.is_armable)
        out["health"] = {k: bool(getattr(health, k)) for k in (
            "is_gyrometer_calibration_ok", "is_accelerometer_calibration_ok", "is_magnetometer_calibration_ok",
            "is_local_position_ok", "is_global_position_ok", "is_home_position_ok", "is_armable")}
        home = wait(telemetry.home, scaled(10), until=lambda h: h.latitude_deg == h.latitude_deg)
        out["home"] = [home.latitude_deg, home.longitude_deg, home.absolute_altitude_m]
        pos = wait(telemetry.position, scaled(5), until=lambda p: p.latitude_deg == p.latitude_deg)
        wait(lambda: telemetry.heading().heading_deg, scaled(5), until=lambda h: h == h)
        out["position"] = [pos.latitude_deg, pos.longitude_deg, pos.absolute_altitude_m]
        out["heading"] = telemetry.heading().heading_deg
        action.arm()
        out["armed"] = bool(wait(telemetry.armed, scaled(5)))
        offboard.set_velocity_body(VelocityBodyYawspeed(0.8, 0.0, 0.0, 0.0))
        time.sleep(0.6)
        offboard.start()
        time.sleep(1.5)
        pv = telemetry.position_velocity_ned()
        out["offboard_velocity_ned"] = [pv.velocity.north_m_s, pv.velocity.east_m_s]
        out["flight_mode_offboard"] = telemetry.flight_mode().name
        offboard.stop()
        action.goto_location(lat, lon, home.absolute_altitude_m, float("nan"))

        def distance() -> float:
            p = telemetry.position()
            dn = (p.latitude_deg - lat) * 111_319.5
            de = (p.longitude_deg - lon) * 111_319.5 * math.cos(math.radians(lat))
            return math.hypot(dn, de)

        def stopped() -> bool:
            v = telemetry.position_velocity_ned().velocity
            return math.hypot(v.north_m_s, v.east_m_s) < 0.01

        out["goto_reached"] = bool(wait(lambda: distance() < 2.5 and stopped(), scaled(40), until=bool))
        out["goto_distance"] = distance()
        out["flight_mode_goto"] = telemetry.flight_mode().name
        action.disarm()
        return out
    finally:
        sdk.destroy()


if __name__ == "__main__":
    run_main(main, int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]))
