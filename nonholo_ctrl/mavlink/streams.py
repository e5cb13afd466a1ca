"""Which telemetry the simulated rover streams, how often, and how a ground station changes that.

Two ways in, as in ArduPilot's ``libraries/GCS_MAVLink/GCS_Common.cpp``: SET_MESSAGE_INTERVAL sets one message's
interval (0 = its default, -1 = off); REQUEST_DATA_STREAM sets the rate (Hz) of every message of one stream group
(``start_stop`` 0 stops them; MAV_DATA_STREAM_ALL sets every group), the groups being ArduPilot's
(``libraries/GCS_MAVLink/GCS_MAVLink_Parameters.cpp``, ``STREAM_*_msgs``) restricted to what the simulator has.
The n-th message after a change is due at start + n * interval and goes out on the first tick at or after that,
so 20 Hz on a 50 Hz loop alternates 3- and 2-tick gaps and averages 20 Hz exactly.
"""

from __future__ import annotations

import math

from nonholo_ctrl.mavlink.link import mavutil

_MAV = mavutil().mavlink

#: Stream group -> the message ids it holds (ArduPilot's grouping; POSITION_TARGET_LOCAL_NED sits beside
#: POSITION_TARGET_GLOBAL_INT in EXTENDED_STATUS).
STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    _MAV.MAV_DATA_STREAM_EXTENDED_STATUS: (_MAV.MAVLINK_MSG_ID_SYS_STATUS, _MAV.MAVLINK_MSG_ID_GPS_RAW_INT,
                                           _MAV.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT,
                                           _MAV.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED),
    _MAV.MAV_DATA_STREAM_POSITION: (_MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, _MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
    _MAV.MAV_DATA_STREAM_EXTRA1: (_MAV.MAVLINK_MSG_ID_ATTITUDE,),
    _MAV.MAV_DATA_STREAM_EXTRA2: (_MAV.MAVLINK_MSG_ID_VFR_HUD,),
    _MAV.MAV_DATA_STREAM_EXTRA3: (_MAV.MAVLINK_MSG_ID_EKF_STATUS_REPORT,),
}
#: Messages streamed by default and their default interval (s): every grouped message at 1 Hz.
DEFAULT_INTERVAL = 1.0
STREAMED = tuple(m for group in STREAM_GROUPS.values() for m in group)
#: Messages a client may stream with SET_MESSAGE_INTERVAL that are off by default (HOME_POSITION).
ON_REQUEST = (_MAV.MAVLINK_MSG_ID_HOME_POSITION,)


class StreamSchedule:
    """Message id -> interval; :meth:`due` says which messages go out at a tick.

    Parameters
    ----------
    dt : float
        The loop period, s.
    now : float, default 0.0
        The time the default streams start from, s.
    """

    def __init__(self, dt: float, now: float = 0.0):
        self.dt = float(dt)
        # msg id -> [interval (s), start time, messages sent since start] or None when off
        self._streams: dict[int, list[float] | None] = {}
        for msg_id in STREAMED:
            self.set_interval(msg_id, DEFAULT_INTERVAL, now)
        for msg_id in ON_REQUEST:
            self.set_interval(msg_id, None, now)

    def __contains__(self, msg_id: object) -> bool:
        return msg_id in self._streams

    def set_interval(self, msg_id: int, seconds: float | None, now: float) -> None:
        """Stream ``msg_id`` every ``seconds`` (at most once a tick) from ``now``; None turns it off."""
        if msg_id not in STREAMED and msg_id not in ON_REQUEST:
            raise ValueError(f"msg_id must be one of {sorted(STREAMED + ON_REQUEST)}, got {msg_id!r}")
        self._streams[msg_id] = None if seconds is None else [max(float(seconds), self.dt), now, 0]

    def message_interval(self, msg_id: int, interval_us: float, now: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL: 0 = default, -1 = off, else microseconds (clamped to [1 ms, 60 s]);
        False for a message not streamed here."""
        if msg_id not in self._streams:
            return False
        us = int(interval_us)
        if us == 0:
            self.set_interval(msg_id, DEFAULT_INTERVAL if msg_id in STREAMED else None, now)
        elif us < 0:
            self.set_interval(msg_id, None, now)
        else:
            self.set_interval(msg_id, min(max(us, 1000), 60_000_000) * 1e-6, now)
        return True

    def request_data_stream(self, stream_id: int, rate_hz: float, start_stop: int, now: float) -> bool:
        """REQUEST_DATA_STREAM: every message of group ``stream_id`` (all groups for MAV_DATA_STREAM_ALL) at
        ``rate_hz``; ``start_stop`` 0 or a rate of 0 stops them. False for a group not modelled here."""
        if stream_id == _MAV.MAV_DATA_STREAM_ALL:
            groups = list(STREAM_GROUPS.values())
        elif stream_id in STREAM_GROUPS:
            groups = [STREAM_GROUPS[stream_id]]
        else:
            return False
        rate = float(rate_hz) if int(start_stop) else 0.0
        seconds = 1.0 / rate if math.isfinite(rate) and rate > 0.0 else None
        for group in groups:
            for msg_id in group:
                self.set_interval(msg_id, seconds, now)
        return True

    def rate(self, msg_id: int) -> float:
        """Rate (Hz) at which ``msg_id`` is streamed now (0 when off or unknown)."""
        stream = self._streams.get(msg_id)
        return 0.0 if stream is None else 1.0 / stream[0]

    def due(self, now: float) -> list[int]:
        """The message ids due at tick time ``now`` (each counted as sent)."""
        out = []
        for msg_id, stream in self._streams.items():
            if stream is not None and now >= stream[1] + stream[2] * stream[0] - 1e-9:
                out.append(msg_id)
                stream[2] = math.floor((now - stream[1]) / stream[0] + 1e-9) + 1
        return out
