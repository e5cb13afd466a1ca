"""A minimal MAVLink mission protocol for the simulated rover: list, upload, clear (mission items only).

What it follows (https://mavlink.io/en/services/mission.html and ArduPilot's ``libraries/GCS_MAVLink/
MissionItemProtocol.cpp``): MISSION_REQUEST_LIST is answered by MISSION_COUNT, each MISSION_REQUEST(_INT) by the
stored MISSION_ITEM(_INT); MISSION_COUNT starts an upload that asks for item 0, 1, ... with MISSION_REQUEST_INT and
ends with MISSION_ACK ACCEPTED (a count of 0 clears); MISSION_CLEAR_ALL clears and acknowledges. With
``home_first`` (ArduPilot) item 0 is always home: an empty mission lists one item, and item 0 is read back as the
current home whatever was uploaded there (``AP_Mission::read_cmd_from_storage``). Fence and rally lists are empty
and refuse uploads (MAV_MISSION_UNSUPPORTED). No item is executed: there is no AUTO mode here.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

from nonholo_ctrl.mavlink.link import mavutil

logger = logging.getLogger(__name__)
_MAV = mavutil().mavlink

#: Frames whose x, y are latitude, longitude (degrees; 1e7 integers in MISSION_ITEM_INT).
GLOBAL_FRAMES = frozenset((_MAV.MAV_FRAME_GLOBAL, _MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT, _MAV.MAV_FRAME_GLOBAL_INT,
                           _MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, _MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                           _MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT))
#: Most items an upload may hold.
MAX_ITEMS = 1000


@dataclass(frozen=True)
class MissionItem:
    """One stored mission item, as MISSION_ITEM_INT holds it.

    Parameters
    ----------
    frame : int
        MAV_FRAME of the item.
    command : int
        MAV_CMD of the item.
    autocontinue : int
        1 to continue to the next item.
    params : tuple of 4 float
        param1 ... param4.
    x, y : int
        Position: 1e7 degrees in global frames, 1e4 m otherwise.
    z : float
        Altitude, m.
    """

    frame: int
    command: int
    autocontinue: int
    params: tuple[float, float, float, float]
    x: int
    y: int
    z: float

    @classmethod
    def from_message(cls, msg: Any) -> MissionItem:
        """The item of a MISSION_ITEM_INT or a MISSION_ITEM (float x, y scaled to integers)."""
        x, y = msg.x, msg.y
        if msg.get_type() == "MISSION_ITEM":
            scale = 1e7 if msg.frame in GLOBAL_FRAMES else 1e4
            x, y = round(x * scale), round(y * scale)
        return cls(int(msg.frame), int(msg.command), int(msg.autocontinue),
                   (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4)), int(x), int(y),
                   float(msg.z))

    def as_message(self, seq: int, target: tuple[int, int], integer: bool) -> Any:
        """This item as MISSION_ITEM_INT (``integer``) or MISSION_ITEM for ``target`` (system, component)."""
        if integer:
            return _MAV.MAVLink_mission_item_int_message(*target, seq, self.frame, self.command, 0,
                                                         self.autocontinue, *self.params, self.x, self.y, self.z)
        scale = 1e-7 if self.frame in GLOBAL_FRAMES else 1e-4
        return _MAV.MAVLink_mission_item_message(*target, seq, self.frame, self.command, 0, self.autocontinue,
                                                 *self.params, self.x * scale, self.y * scale, self.z)


def home_item(home: tuple[float, ...]) -> MissionItem:
    """Item 0 of an ArduPilot mission: a NAV_WAYPOINT at home in MAV_FRAME_GLOBAL.

    Parameters
    ----------
    home : tuple of float
        (lat, lon, alt) in (deg, deg, m).

    Returns
    -------
    MissionItem
        The item.
    """
    return MissionItem(_MAV.MAV_FRAME_GLOBAL, _MAV.MAV_CMD_NAV_WAYPOINT, 1, (0.0, 0.0, 0.0, 0.0),
                       round(home[0] * 1e7), round(home[1] * 1e7), float(home[2]))


class MissionStore:
    """The stored mission and the state of one upload; :meth:`handle` returns the messages to send.

    Parameters
    ----------
    home_first : bool
        Whether item 0 is home (ArduPilot) rather than the first uploaded item (PX4).
    """

    def __init__(self, home_first: bool):
        self.home_first = bool(home_first)
        self.items: list[MissionItem] = []
        self._upload: list[MissionItem] | None = None
        self._expected = 0

    def listed(self, home: tuple[float, ...]) -> list[MissionItem]:
        """The items a download returns (item 0 replaced by home with ``home_first``)."""
        if not self.home_first:
            return list(self.items)
        return [home_item(home), *self.items[1:]]

    def handle(self, msg: Any, target: tuple[int, int], home: tuple[float, ...]) -> list:
        """Answer one MISSION_* message from ``target`` (system, component); [] when it needs no answer."""
        kind = msg.get_type()
        mission_type = int(getattr(msg, "mission_type", 0) or 0)

        def ack(result: int):
            return _MAV.MAVLink_mission_ack_message(*target, result, mission_type)

        if kind == "MISSION_REQUEST_LIST":
            count = len(self.listed(home)) if mission_type == _MAV.MAV_MISSION_TYPE_MISSION else 0
            return [_MAV.MAVLink_mission_count_message(*target, count, mission_type)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            items = self.listed(home) if mission_type == _MAV.MAV_MISSION_TYPE_MISSION else []
            if not 0 <= msg.seq < len(items):
                return [ack(_MAV.MAV_MISSION_INVALID_SEQUENCE)]
            return [items[msg.seq].as_message(msg.seq, target, kind == "MISSION_REQUEST_INT")]
        if kind == "MISSION_CLEAR_ALL":
            if mission_type in (_MAV.MAV_MISSION_TYPE_MISSION, _MAV.MAV_MISSION_TYPE_ALL):
                self.items = []
                self._upload = None
            return [ack(_MAV.MAV_MISSION_ACCEPTED)]
        if kind == "MISSION_COUNT":
            if mission_type != _MAV.MAV_MISSION_TYPE_MISSION:
                return [ack(_MAV.MAV_MISSION_UNSUPPORTED)]
            if msg.count > MAX_ITEMS:
                return [ack(_MAV.MAV_MISSION_NO_SPACE)]
            if msg.count == 0:
                self.items, self._upload = [], None
                return [ack(_MAV.MAV_MISSION_ACCEPTED)]
            self._upload, self._expected = [], int(msg.count)
            return [_MAV.MAVLink_mission_request_int_message(*target, 0, mission_type)]
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._item(msg, target, mission_type, ack)
        return []

    def _item(self, msg, target, mission_type: int, ack) -> list:
        upload = self._upload
        if upload is None:
            return [ack(_MAV.MAV_MISSION_DENIED)]  # not uploading (guided items, current=2, go elsewhere)
        if msg.seq != len(upload):
            logger.info("mission item %d out of sequence (expected %d)", msg.seq, len(upload))
            return [_MAV.MAVLink_mission_request_int_message(*target, len(upload), mission_type)]
        upload.append(MissionItem.from_message(msg))
        if len(upload) < self._expected:
            return [_MAV.MAVLink_mission_request_int_message(*target, len(upload), mission_type)]
        self.items, self._upload = upload, None
        return [ack(_MAV.MAV_MISSION_ACCEPTED)]
