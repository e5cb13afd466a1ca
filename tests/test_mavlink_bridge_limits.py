"""No setpoint the bridge sends is non-finite or beyond the limits in force, under any input: a property test over
random poses, vehicle limits (including 0, negative, NaN, inf and absurd ones), user limits and law parameters,
through the bridge's own sample path (``DriveLoop.sample`` -> ``send_command``) with the wire send captured, with
the law in C (``backend="c"``) and in numpy."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mavlink_rig import MAV, free_udp_port

from nonholo_ctrl.mavlink.bridge import Bridge
from nonholo_ctrl.mavlink.safety import DEFAULT_MAX_SPEED, DEFAULT_MAX_TURN_RATE, limits_in_force
from nonholo_ctrl.mavlink.session import Ending
from nonholo_ctrl.registry import LAWS

BAD = [0.0, -1.0, math.nan, math.inf, -math.inf, 1e30, 1e300]
vehicle_value = st.one_of(st.sampled_from(BAD), st.floats(1e-3, 500.0))
user_limit = st.floats(1e-3, 1e3)
coordinate = st.one_of(st.floats(-1e4, 1e4), st.sampled_from([0.0, 1e-7, -1e-7, 1e6]))


@pytest.fixture(scope="module")
def bridges():
    """One bridge per (law, autopilot), on a socket nobody answers; the wire send is captured."""
    made = {}
    port = free_udp_port()
    for law in ("circle", "polar", "pomet"):
        for autopilot in ("ardupilot", "px4"):
            b = Bridge(f"udpout:127.0.0.1:{port}", LAWS[law].build(), autopilot=autopilot)
            b.session.target = (1, 1)
            b.captured = []
            b.session.link.mav.set_position_target_local_ned_send = lambda *a, b=b: b.captured.append(a)
            made[law, autopilot] = b
    yield made
    for b in made.values():
        b.close()


def _feed(bridge: Bridge, ms: int, north: float, east: float, yaw: float) -> None:
    bridge.drive.poses.add(MAV.MAVLink_local_position_ned_message(ms, north, east, 0.0, 0.0, 0.0, 0.0), 0.0)
    bridge.drive.poses.add(MAV.MAVLink_attitude_message(ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0), 0.0)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(law=st.sampled_from(["circle", "polar", "pomet"]), autopilot=st.sampled_from(["ardupilot", "px4"]),
       speed=vehicle_value, turn=vehicle_value, gain=vehicle_value, user=st.tuples(user_limit, user_limit),
       poses=st.lists(st.tuples(coordinate, coordinate, st.floats(-10.0, 10.0)), min_size=1, max_size=4),
       goal=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-3, 3)), k=st.floats(0.05, 50.0),
       predict=st.booleans(), backend=st.sampled_from(["c", "numpy"]))
def test_no_setpoint_sent_is_non_finite_or_beyond_the_limits(bridges, law, autopilot, speed, turn, gain, user,
                                                              poses, goal, k, predict, backend):
    bridge = bridges[law, autopilot]
    drive = bridge.drive
    params = {"circle": {"goal": goal, "k": k}, "polar": {"goal": goal}, "pomet": {"goal": goal}}[law]
    drive.options = dataclasses.replace(drive.options, predict=predict, backend=backend)
    drive.set_law(LAWS[law].build(**params))
    assert (drive.native is None) == (backend == "numpy")
    drive.user_limits = user
    names = {"ardupilot": ("WP_SPEED", "ATC_STR_RAT_MAX"), "px4": ("RO_SPEED_LIM", "RO_YAW_RATE_LIM", "RO_YAW_P")}
    vmax, wmax = drive.apply_limits(dict(zip(names[autopilot], (speed, turn, gain), strict=False)))
    assert math.isfinite(vmax) and math.isfinite(wmax) and vmax <= user[0] and wmax <= user[1]
    drive.ms0, drive.sent = None, (0.0, 0.0)
    drive.poses = type(drive.poses)()
    bridge.captured.clear()
    for i, (x, y, theta) in enumerate(poses):
        _feed(bridge, 20 * (i + 1), y, x, math.pi / 2 - theta)
        try:
            drive.sample(0.0)
        except Ending as end:  # a law that cannot answer: a fault, nothing sent
            assert end.cause == "fault"
    for sent in bridge.captured:
        vx, vy, yaw_rate = sent[8], sent[9], sent[15]
        assert all(math.isfinite(c) for c in (vx, vy, yaw_rate))
        assert math.hypot(vx, vy) <= vmax * (1 + 1e-12) and abs(yaw_rate) <= wmax * (1 + 1e-12)


def test_limits_in_force_table():
    """The vehicle's limit where usable, the user's where smaller, the user's (default) where unknown."""
    assert limits_in_force(2.0, 120.0, DEFAULT_MAX_SPEED, DEFAULT_MAX_TURN_RATE) == (1.0, math.radians(120.0))
    assert limits_in_force(0.5, 90.0, 10.0, 10.0) == (0.5, math.radians(90.0))
    for bad in BAD:
        assert limits_in_force(bad, bad, 1.5, 2.0) == (1.5, 2.0)
    with pytest.raises(ValueError, match="max_speed"):
        limits_in_force(1.0, 1.0, math.inf, 1.0)
