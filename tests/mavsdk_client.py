"""An independent MAVLink client for the tests: MAVSDK (PyPI ``mavsdk``, the native C++ library) in its own process.

Usage: python mavsdk_client.py PORT  -- connects to udp 127.0.0.1:PORT, arms, starts offboard (the mode switch,
after streaming body velocity setpoints) and prints one JSON line with what MAVSDK saw. Any failure prints
{"error": ...} and exits 1.
"""

from __future__ import annotations

import json
import sys
import time


def main(port: int) -> dict:
    """Drive the rover through MAVSDK and report what it read."""
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.offboard import Offboard, VelocityBodyYawspeed
    from mavsdk.plugins.telemetry import Telemetry

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = sdk.first_autopilot(10.0)
        if system is None:
            return {"error": "no autopilot seen in 10 s"}
        telemetry, action, offboard = Telemetry(system), Action(system), Offboard(system)
        out: dict = {"autopilot": str(system.autopilot_type())}
        first = wait(lambda: telemetry.position(), 5.0, want=None, until=lambda p: p.latitude_deg == p.latitude_deg)
        out["position_before"] = [first.latitude_deg, first.longitude_deg]
        action.arm()
        out["armed_after_arm"] = bool(wait(telemetry.armed, 3.0))
        offboard.set_velocity_body(VelocityBodyYawspeed(0.5, 0.0, 0.0, 0.0))
        time.sleep(0.6)  # MAVSDK re-sends the setpoint at 20 Hz: the stream PX4 wants before OFFBOARD
        offboard.start()
        out["offboard_active"] = bool(offboard.is_active())
        time.sleep(2.0)
        out["flight_mode"] = telemetry.flight_mode().name
        pv = telemetry.position_velocity_ned()
        out["ned"] = [pv.position.north_m, pv.position.east_m, pv.velocity.north_m_s, pv.velocity.east_m_s]
        last = telemetry.position()
        out["position_after"] = [last.latitude_deg, last.longitude_deg]
        offboard.stop()
        action.hold()
        time.sleep(1.2)
        out["flight_mode_after_hold"] = telemetry.flight_mode().name
        action.disarm()
        out["armed_after_disarm"] = bool(wait(telemetry.armed, 2.0, want=False))
        return out
    finally:
        sdk.destroy()


def wait(read, timeout: float, want=True, until=None):
    """Poll ``read()`` until it equals ``want`` (or ``until(value)`` holds) or ``timeout`` passes; return it."""
    done = until or (lambda v: v == want)
    end = time.monotonic() + timeout
    value = read()
    while not done(value) and time.monotonic() < end:
        time.sleep(0.05)
        value = read()
    return value


def run_main(main, *args) -> None:
    """Run a client's ``main(*args)``, print its result (or {"error": ...}) as one JSON line and exit 0 or 1."""
    try:
        result = main(*args)
    except Exception as exc:  # report, do not hang
        print(json.dumps({"error": f"{type(exc).__name__}: {exc}"}), flush=True)
        sys.exit(1)
    print(json.dumps(result), flush=True)
    sys.exit(1 if "error" in result else 0)


if __name__ == "__main__":
    run_main(main, int(sys.argv[1]))
