"""A lossy UDP proxy for the bridge tests: loss, duplication, reordering, jitter, truncated and corrupt datagrams
in each direction, rules that drop or rewrite chosen messages, and injection of packets as if from the vehicle
(a spoofed pose, a second vehicle) or from a second ground station.

The bridge sends to ``proxy.port`` (``udpout:127.0.0.1:PORT``); the proxy forwards to the vehicle's port from
one socket of its own, so the vehicle sees one peer. Loopback only, OS-assigned ports, one thread stopped by
the context manager. Every datagram delivered is kept with its time and the messages it held (``delivered``).
"""

from __future__ import annotations

import heapq
import math
import random
import selectors
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from mavlink_rig import MAV, Background

TO_VEHICLE, TO_BRIDGE = "to_vehicle", "to_bridge"


@dataclass
class Faults:
    """Per direction: fractions of datagrams lost, duplicated, held back behind the next one (reordered),
    truncated (cut at a random byte) and corrupted (one byte flipped); ``jitter``: extra delay uniform in
    [0, jitter] s (which also reorders)."""

    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    jitter: float = 0.0
    truncate: float = 0.0
    corrupt: float = 0.0


def decode(data: bytes) -> list:
    """The MAVLink messages of one datagram (a fresh parser: nothing carried over), BAD_DATA left out."""
    parser = MAV.MAVLink(None)
    try:
        msgs = parser.parse_buffer(bytearray(data)) or []
    except Exception:
        return []
    return [m for m in msgs if m.get_type() != "BAD_DATA"]


def packer(sysid: int, compid: int):
    """A MAVLink 2 encoder sending as (sysid, compid): ``pack(packer, msg)`` gives the datagram."""
    return MAV.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def pack(encoder, msg) -> bytes:
    """The wire bytes of ``msg`` (built by ``encoder.<name>_encode(...)``) from ``encoder``'s system."""
    return bytes(msg.pack(encoder))


class LossyProxy(Background):
    """UDP proxy bridge <-> vehicle at ``target_port`` with :class:`Faults` per direction (``faults``) and
    rules: ``drop(direction, predicate, count)`` drops the next ``count`` messages matching ``predicate``;
    ``rewrite(direction, fn)`` replaces a message by ``fn(msg)`` (bytes, or None to keep it); ``inject(direction,
    data)`` sends a datagram now; ``every(direction, period, make)`` sends ``make()`` every ``period`` s."""

    def __init__(self, target_port: int, seed: int = 0, to_vehicle: Faults | None = None,
                 to_bridge: Faults | None = None):
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self.target = ("127.0.0.1", target_port)
        self.client: tuple[str, int] | None = None
        self.faults = {TO_VEHICLE: to_vehicle or Faults(), TO_BRIDGE: to_bridge or Faults()}
        self.delivered: dict[str, list[tuple[float, list]]] = {TO_VEHICLE: [], TO_BRIDGE: []}
        self.dropped: dict[str, list] = {TO_VEHICLE: [], TO_BRIDGE: []}
        self._rng = random.Random(seed)
        self._drops: list[list] = []  # [direction, predicate, remaining]
        self._rewrites: list[tuple[str, Callable]] = []
        self._periodic: list[list] = []  # [direction, period, make, next time]
        self._queue: list[tuple[float, int, str, bytes]] = []
        self._held: dict[str, bytes | None] = {TO_VEHICLE: None, TO_BRIDGE: None}
        self._seq = 0
        self.cut_at: float | None = None
        self.last_from_client = -math.inf  # also after a cut: when the bridge stopped sending
        self.from_client: list[tuple[float, bytes]] = []  # every datagram the bridge sent, also after a cut
        self._lock = threading.Lock()
        super().__init__()

    def close(self) -> None:
        """Close both sockets (after the thread stopped)."""
        self.front.close()
        self.back.close()

    def cut(self) -> None:
        """Drop everything in both directions from now on (a lost radio link)."""
        self.cut_at = time.monotonic()

    # -- rules ----------------------------------------------------------------------------------------------
    def drop(self, direction: str, predicate: Callable[[object], bool], count: int = 1) -> None:
        """Drop the next ``count`` datagrams holding a message matching ``predicate``."""
        with self._lock:
            self._drops.append([direction, predicate, count])

    def rewrite(self, direction: str, fn: Callable[[object], bytes | None]) -> None:
        """Replace each datagram whose message ``fn`` answers with bytes by those bytes."""
        with self._lock:
            self._rewrites.append((direction, fn))

    def inject(self, direction: str, data: bytes) -> None:
        """Send ``data`` now in ``direction`` (to the bridge: as if from the vehicle's address)."""
        self._send(direction, data)

    def every(self, direction: str, period: float, make: Callable[[], bytes]) -> None:
        """Inject ``make()`` every ``period`` s from now on."""
        with self._lock:
            self._periodic.append([direction, period, make, time.monotonic()])

    def messages(self, direction: str, kind: str) -> list[tuple[float, object]]:
        """(time, message) of every delivered message of type ``kind``."""
        with self._lock:
            return [(t, m) for t, msgs in self.delivered[direction] for m in msgs if m.get_type() == kind]

    # -- the loop -------------------------------------------------------------------------------------------
    def _send(self, direction: str, data: bytes) -> None:
        now = time.monotonic()
        with self._lock:
            self.delivered[direction].append((now, decode(data)))
        try:
            if direction == TO_VEHICLE:
                self.back.sendto(data, self.target)
            elif self.client is not None:
                self.front.sendto(data, self.client)
        except OSError:
            pass

    def _schedule(self, direction: str, data: bytes, delay: float) -> None:
        self._seq += 1
        heapq.heappush(self._queue, (time.monotonic() + delay, self._seq, direction, data))

    def _forward(self, direction: str, data: bytes) -> None:
        msgs = decode(data)
        with self._lock:
            for rule in self._drops:
                if rule[0] == direction and rule[2] > 0 and any(rule[1](m) for m in msgs):
                    rule[2] -= 1
                    self.dropped[direction].append(msgs)
                    return
            for rule_direction, fn in self._rewrites:
                if rule_direction == direction:
                    for m in msgs:
                        new = fn(m)
                        if new is not None:
                            data = new
                            break
        f, rng = self.faults[direction], self._rng
        if rng.random() < f.loss:
            self.dropped[direction].append(msgs)
            return
        if rng.random() < f.truncate and len(data) > 1:
            data = data[:rng.randrange(1, len(data))]
        elif rng.random() < f.corrupt:
            i = rng.randrange(len(data))
            data = data[:i] + bytes([data[i] ^ (1 << rng.randrange(8))]) + data[i + 1:]
        copies = 2 if rng.random() < f.duplicate else 1
        if rng.random() < f.reorder and self._held[direction] is None:
            self._held[direction] = data  # goes out after the next datagram of this direction
            return
        for _ in range(copies):
            self._schedule(direction, data, rng.uniform(0.0, f.jitter) if f.jitter > 0 else 0.0)
        held, self._held[direction] = self._held[direction], None
        if held is not None:
            self._schedule(direction, held, rng.uniform(0.0, f.jitter) if f.jitter > 0 else 0.0)

    def _run(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self.front, selectors.EVENT_READ)
        sel.register(self.back, selectors.EVENT_READ)
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                with self._lock:
                    due = [p for p in self._periodic if p[3] <= now]
                    for p in due:
                        p[3] = now + p[1]
                for direction, _, make, _ in due:
                    self._send(direction, make())
                while self._queue and self._queue[0][0] <= now:
                    _, _, direction, data = heapq.heappop(self._queue)
                    self._send(direction, data)
                wait = 0.002 if self._queue or self._periodic else 0.02
                for key, _ in sel.select(wait):
                    try:
                        data, addr = key.fileobj.recvfrom(65536)
                    except OSError:
                        continue
                    if key.fileobj is self.front:
                        self.client = addr
                        self.last_from_client = time.monotonic()
                        self.from_client.append((self.last_from_client, data))
                    if self.cut_at is not None:
                        continue
                    self._forward(TO_VEHICLE if key.fileobj is self.front else TO_BRIDGE, data)
        finally:
            sel.close()
