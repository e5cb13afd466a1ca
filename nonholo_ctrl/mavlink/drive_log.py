"""The bridge's log: ``poses.csv``, ``setpoints.csv``, ``drive.tlog`` (MAVProxy's format) and ``drive.json`` in a
folder, or nothing (then :attr:`DriveLog.enabled` is False and the drive loop formats no row at all)."""

from __future__ import annotations

import csv
import json
import struct
import time
from pathlib import Path
from typing import IO, Any

__all__ = ["DriveLog"]


class DriveLog:
    """``poses.csv`` (every pose message received), ``setpoints.csv`` (every sample and what was sent),
    ``drive.tlog`` (every MAVLink message in and out, MAVProxy's format: 8-byte big-endian microseconds, then the
    packet) and ``drive.json`` (the law, its parameters, the rate and the limits) in a folder; or nothing.

    Parameters
    ----------
    folder : str or Path or None
        The folder (created if missing); None: log nothing.
    """

    POSE_FIELDS = ("wall_s", "kind", "time_boot_ms", "north", "east", "yaw", "accepted")
    SETPOINT_FIELDS = ("wall_s", "sample", "t", "pose_time_boot_ms", "pose_age_s", "x", "y", "theta", "x_law",
                       "y_law", "theta_law", "v_law",
                       "omega_law", "v", "omega", "vx", "vy", "yaw_rate")

    def __init__(self, folder: str | Path | None):
        self.folder = None if folder is None else Path(folder)
        #: Whether anything is written (False: the drive loop skips formatting rows).
        self.enabled = self.folder is not None
        self._files: list[IO] = []
        self.poses = self.setpoints = None
        self._tlog = None
        if self.folder is not None:
            self.folder.mkdir(parents=True, exist_ok=True)
            self.poses = self._writer("poses.csv", self.POSE_FIELDS)
            self.setpoints = self._writer("setpoints.csv", self.SETPOINT_FIELDS)
            self._tlog = (self.folder / "drive.tlog").open("wb")
            self._files.append(self._tlog)

    def _writer(self, name: str, header: tuple[str, ...]):
        fh = (self.folder / name).open("w", newline="")  # type: ignore[operator]  # called with a folder only
        self._files.append(fh)
        writer = csv.writer(fh)
        writer.writerow(header)
        return writer

    def meta(self, data: dict) -> None:
        """Write ``drive.json``."""
        if self.folder is not None:
            (self.folder / "drive.json").write_text(json.dumps(data, indent=1) + "\n")

    def raw(self, msg: Any) -> None:
        """One packet into the tlog, stamped with the wall clock (as MAVProxy does)."""
        if self._tlog is not None and msg.get_type() != "BAD_DATA":
            self._tlog.write(struct.pack(">Q", int(time.time() * 1e6)) + msg.get_msgbuf())

    def pose(self, now: float, msg: Any, accepted: bool) -> None:
        """One received pose message."""
        if self.poses is not None:
            if msg.get_type() == "LOCAL_POSITION_NED":
                row = (msg.x, msg.y, "")
            else:
                row = ("", "", msg.yaw)
            self.poses.writerow((f"{now:.6f}", msg.get_type(), msg.time_boot_ms, *row, int(accepted)))

    def setpoint(self, now: float, sample: int, t: float, pose_ms: int, age: float, q: Any, q_law: Any,
                 law_command: tuple[float, float], sent: tuple[float, float], setpoint: tuple[float, float, float]
                 ) -> None:
        """One sample: when, its index and time, the pose (stamp, age, (x, y, theta)), the pose the law was given,
        the law's (v, omega), the (v, omega) sent and its (vx, vy, yaw_rate)."""
        if self.setpoints is not None:
            floats = (*q, *q_law, *law_command, *sent, *setpoint)
            self.setpoints.writerow((f"{now:.6f}", sample, f"{t:.6f}", pose_ms, f"{age:.6f}",
                                     *(f"{float(c):.17g}" for c in floats)))

    def close(self) -> None:
        """Flush and close every file."""
        for fh in self._files:
            fh.close()
        self._files.clear()
