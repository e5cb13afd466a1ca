#!/usr/bin/env python3
"""Pre-drive link check: connect to a rover (real, SITL or our simulator) and check what the bridge relies on.

    python hil/preflight.py --connect udpin:127.0.0.1:14551 [--max-speed 1.0] [--timeout 10]

Passive except for one SET_MESSAGE_INTERVAL and parameter reads: it never arms and never changes the mode.
Prints one PASS/FAIL line per check and exits 0 when all pass, 1 when one fails, 2 on bad arguments.
Checks: a GROUND_ROVER heartbeat from ArduPilot or PX4; the rover is disarmed; the setpoint timeout that stops
the rover when the bridge dies is short (ArduPilot GUID_TIMEOUT <= 3 s, PX4 COM_OF_LOSS_T <= 1 s); the speed limit
(WP_SPEED / RO_SPEED_LIM) is at most --max-speed; LOCAL_POSITION_NED streams at >= 10 Hz when asked for 20 Hz.
"""

from __future__ import annotations

import argparse
import sys
import time

from nonholo_ctrl.mavlink.link import mavutil

ROVER, ARDUPILOT, PX4 = 10, 3, 12


def _param(conn, name: str, timeout: float) -> float | None:
    conn.mav.param_request_read_send(conn.target_system, conn.target_component, name.encode(), -1)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
        if m is not None and m.param_id == name:
            return float(m.param_value)
    return None


def check(url: str, max_speed: float, timeout: float) -> list[tuple[bool, str]]:
    """Run the checks against ``url``; return (passed, description) per check."""
    mu = mavutil()
    conn = mu.mavlink_connection(url, source_system=254, source_component=190)
    results: list[tuple[bool, str]] = []
    try:
        hb = None
        end = time.monotonic() + timeout
        while time.monotonic() < end and hb is None:
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # a GCS heartbeat: a udpin peer learns where to answer
            m = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if m is not None and m.type == ROVER:
                hb = m
        if hb is None:
            return [(False, f"heartbeat: no GROUND_ROVER heartbeat on {url} within {timeout:g} s")]
        conn.target_system, conn.target_component = hb.get_srcSystem(), hb.get_srcComponent()
        flavour = {ARDUPILOT: "ArduPilot", PX4: "PX4"}.get(hb.autopilot)
        results.append((flavour is not None, f"heartbeat: system {conn.target_system}, autopilot "
                        f"{flavour or hb.autopilot}, custom_mode {hb.custom_mode}"))
        results.append((not hb.base_mode & 128, "disarmed" if not hb.base_mode & 128 else "ARMED: disarm first"))
        timeout_name, limit = ("COM_OF_LOSS_T", 1.0) if hb.autopilot == PX4 else ("GUID_TIMEOUT", 3.0)
        value = _param(conn, timeout_name, 3.0)
        results.append((value is not None and value <= limit,
                        f"{timeout_name} = {value} (must be <= {limit:g} s: the rover stops when the bridge dies)"))
        speed_name = "RO_SPEED_LIM" if hb.autopilot == PX4 else "WP_SPEED"
        value = _param(conn, speed_name, 3.0)
        results.append((value is not None and 0 < value <= max_speed,
                        f"{speed_name} = {value} (must be in (0, {max_speed:g}] m/s)"))
        conn.mav.command_long_send(conn.target_system, conn.target_component, 511, 0, 32, 50_000, 0, 0, 0, 0, 0)
        stamps = []
        end = time.monotonic() + 1.2
        while time.monotonic() < end:
            m = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.2)
            if m is not None:
                stamps.append(m.time_boot_ms)
        rate = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) / 1000.0) if len(stamps) > 2 else 0.0
        results.append((rate >= 10.0, f"LOCAL_POSITION_NED at {rate:.1f} Hz (asked 20, need >= 10)"))
    finally:
        conn.close()
    return results


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--connect", required=True, metavar="URL", help="pymavlink connection string")
    parser.add_argument("--max-speed", type=float, default=2.0, help="largest acceptable speed limit (m/s)")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for a heartbeat")
    args = parser.parse_args(argv)
    results = check(args.connect, args.max_speed, args.timeout)
    for ok, text in results:
        print(f"{'PASS' if ok else 'FAIL'}  {text}")
    return 0 if all(ok for ok, _ in results) else 1


if __name__ == "__main__":
    sys.exit(main())
