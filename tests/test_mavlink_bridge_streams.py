"""The one-in-twenty stale pose of the lossy parks, made to happen: the SET_MESSAGE_INTERVAL(ATTITUDE) COMMAND_LONG
lost and the ACK of SET_MESSAGE_INTERVAL(LOCAL_POSITION_NED) duplicated late (what 20 % loss with 5 % duplicates
and 5 ms jitter does about once in 80 start-ups). COMMAND_ACK does not say which message it answers, so the late
copy passed for ATTITUDE's and ATTITUDE stayed at the rover's 1 Hz default: with a 1 s staleness window the drive
ended "pose stale: ... for 1.00 s". The bridge now checks the two streams themselves before it drives."""

from __future__ import annotations

import math

from lossy_proxy import TO_VEHICLE, Faults
from mavlink_rig import MAV, wait_for
from test_mavlink_bridge_faults import FAST, HOLD, OPEN_LIMITS, rig, run_drive
from timing import scaled

INTERVAL = MAV.MAV_CMD_SET_MESSAGE_INTERVAL


def test_a_lost_interval_command_behind_a_late_ack_is_asked_again():
    late_copies = Faults(duplicate=1.0, jitter=0.01)  # every datagram to the bridge twice, up to 10 ms apart
    with rig(to_bridge=late_copies) as (rover, proxy):
        proxy.drop(TO_VEHICLE, lambda m: m.get_type() == "COMMAND_LONG" and m.command == INTERVAL
                   and int(m.param1) == MAV.MAVLINK_MSG_ID_ATTITUDE)
        code, out, err = run_drive(proxy, *FAST, "--stale-after", "1", *OPEN_LIMITS[:2], timeout=60.0)
        assert code == 0, err
        assert "drive stopped (goal)" in out
        assert wait_for(lambda: rover.autopilot.mode == HOLD, scaled(2.0))
        assert math.hypot(*rover.pose[:2]) <= 0.1
    asked = [int(m.param1) for _, m in proxy.messages(TO_VEHICLE, "COMMAND_LONG") if m.command == INTERVAL]
    assert asked.count(MAV.MAVLINK_MSG_ID_ATTITUDE) >= 1  # delivered: the second time
    assert rover.streams.rate(MAV.MAVLINK_MSG_ID_ATTITUDE) == rover.rate
    assert len(proxy.dropped[TO_VEHICLE]) == 1  # the first SET_MESSAGE_INTERVAL(ATTITUDE)
