"""The vehicle profiles and the option tables: each fact once, read by the bridge, sim-rover and the CLI."""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import math
import re
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

import nonholo_ctrl.mavlink as package
from nonholo_ctrl.cli import drive as cli_drive
from nonholo_ctrl.cli import sim_rover as cli_sim_rover
from nonholo_ctrl.mavlink import frames
from nonholo_ctrl.mavlink.autopilot import make_autopilot
from nonholo_ctrl.mavlink.options import BRIDGE_OPTIONS, BridgeOptions
from nonholo_ctrl.mavlink.sim_rover import ROVER_OPTIONS, SimRover
from nonholo_ctrl.mavlink.vehicles import ARDUPILOT, PROFILES, PX4, profile, px4_velocity


def _parser(add) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    add(parser.add_subparsers())
    return parser


def test_ardupilot_modes_are_pymavlinks_and_px4_modes_round_trip():
    for name, value in ARDUPILOT.modes.items():
        assert value == getattr(mavlink, f"ROVER_MODE_{name}")
        assert ARDUPILOT.mode_name(value) == name
        assert ARDUPILOT.set_mode_params(value) == (value, 0)
    assert PX4.stop_custom_mode == (4 << 16) | (3 << 24) and PX4.mode_name(PX4.stop_custom_mode) == "AUTO.LOITER"
    for value in PX4.modes.values():
        assert PX4.custom_mode_of(*PX4.set_mode_params(value)) == value
    assert PX4.mode_name(PX4.drive_custom_mode) == "OFFBOARD" and PX4.mode_name(99) == "custom_mode 99"
    with pytest.raises(ValueError, match="autopilot must be one of"):
        profile("apm")


def test_setpoint_encoding_per_profile():
    assert ARDUPILOT.encode(0.7, -0.3, 2.0) == frames.body_setpoint_from_command(0.7, -0.3)
    vx, vy, yaw_rate = PX4.encode(0.7, -0.3, 2.0)
    assert (vx, vy) == px4_velocity(0.7, -0.3, 2.0) and yaw_rate == 0.3
    assert ARDUPILOT.limit_params == ("WP_SPEED", "ATC_STR_RAT_MAX")
    assert PX4.limit_params == ("RO_SPEED_LIM", "RO_YAW_RATE_LIM", "RO_YAW_P")


@pytest.mark.parametrize("name", list(PROFILES))
def test_the_simulated_rover_plays_the_profile(name):
    """sim-rover's personality boots in the profile's initial mode, heartbeats its autopilot and obeys in its
    drive mode; its limits are the profile's parameter names."""
    p = PROFILES[name]
    autopilot = make_autopilot(name)
    assert autopilot.profile is p and autopilot.mode == p.modes[p.initial_mode] and not autopilot.guided
    assert {p.speed_param, p.turn_rate_param, p.heading_gain_param} <= set(autopilot.params)
    autopilot.mode = p.drive_custom_mode
    assert autopilot.guided


def test_no_autopilot_name_is_branched_on_outside_the_profiles():
    pattern = re.compile(r"""==\s*["'](px4|ardupilot)["']|["'](px4|ardupilot)["']\s*==""")
    found = [f"{path.name}:{n}" for path in Path(package.__file__).parent.glob("*.py")
             for n, line in enumerate(path.read_text().splitlines(), 1) if pattern.search(line)]
    assert found == []


def test_bridge_options_are_one_table():
    """BridgeOptions has the table's fields; its defaults, and drive's command-line defaults, are the table's."""
    assert [f.name for f in dataclasses.fields(BridgeOptions)] == [o.name for o in BRIDGE_OPTIONS]
    defaults = BridgeOptions.from_values()
    args = _parser(cli_drive.add_subcommands).parse_args(["drive"])
    for o in BRIDGE_OPTIONS:
        assert getattr(defaults, o.name) == o.default == getattr(args, o.name), o.name
    with pytest.raises(ValueError, match="stale_after must be a positive number"):
        BridgeOptions.from_values(stale_after=math.nan)
    with pytest.raises(ValueError, match=r"command_tries must be an integer in 1\.\.20"):
        BridgeOptions.from_values(command_tries=0)
    with pytest.raises(TypeError, match="unknown bridge option"):
        BridgeOptions.from_values(speed=1.0)


def test_rover_options_are_one_table():
    """SimRover's keyword defaults are ROVER_OPTIONS'; sim-rover's command line parses to the same values."""
    signature = inspect.signature(SimRover)
    args = _parser(cli_sim_rover.add_subcommands).parse_args(["sim-rover", "--listen", "udpin:127.0.0.1:0"])
    rover = cli_sim_rover.build_rover(args)
    try:
        for o in ROVER_OPTIONS:
            assert signature.parameters[o.name].default == o.default, o.name
        assert rover.rate == ROVER_OPTIONS[[o.name for o in ROVER_OPTIONS].index("rate")].default
        assert rover.home == dict((o.name, o.default) for o in ROVER_OPTIONS)["home"]
        assert rover.autopilot.profile is ARDUPILOT and tuple(rover.state[:3]) == (0.0, 0.0, 0.0)
    finally:
        rover.stop()
