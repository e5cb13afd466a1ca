"""MAVSDK (PyPI ``mavsdk``) sending ``offboard.set_velocity_body`` for given (v, omega) pairs, in its own process.

Usage: python mavsdk_setpoints.py PORT '[[v, omega], ...]' -- connects to udp 127.0.0.1:PORT (a vehicle the test
plays), waits for its autopilot, then per pair sends VelocityBodyYawspeed(v, 0, 0, degrees(-omega)) (MAVSDK takes
yaw speed in deg/s, clockwise) and waits 0.3 s, so the test can tell the pairs apart. Prints one JSON line.
"""

from __future__ import annotations

import json
import math
import sys
import time


def main(port: int, pairs: list[list[float]]) -> dict:
    """Send the setpoints; report how many."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.offboard import Offboard, VelocityBodyYawspeed

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = sdk.first_autopilot(10.0)
        if system is None:
            return {"error": "no autopilot seen in 10 s"}
        offboard = Offboard(system)
        for v, omega in pairs:
            offboard.set_velocity_body(VelocityBodyYawspeed(v, 0.0, 0.0, math.degrees(-omega)))
            time.sleep(0.3)
        return {"sent": len(pairs)}
    finally:
        sdk.destroy()


if __name__ == "__main__":
    try:
        result = main(int(sys.argv[1]), json.loads(sys.argv[2]))
    except Exception as exc:  # report, do not hang
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}), flush=True)
        sys.exit(1)
    print(json.dumps(result), flush=True)
    sys.exit(1 if "error" in result else 0)
