"""pymavlink set-up shared by the simulator, the bridge and the tests: MAVLink 2, signing keys, link addresses."""

from __future__ import annotations

import os
from collections.abc import Collection
from pathlib import Path
from typing import Any


def mavutil() -> Any:
    """pymavlink's ``mavutil`` speaking MAVLink 2 (MAVLINK20 is set before the dialect is loaded).

    Returns
    -------
    module
        ``pymavlink.mavutil``, its dialect loaded for MAVLink 2.
    """
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil as mu

    if getattr(mu.mavlink, "WIRE_PROTOCOL_VERSION", "1.0") != "2.0":
        mu.set_dialect(mu.current_dialect)
    return mu


def read_signing_key(path: str | os.PathLike) -> bytes:
    """The 32-byte MAVLink 2 secret key of a key file: 32 raw bytes or 64 hexadecimal characters.

    Parameters
    ----------
    path : str or os.PathLike
        The key file.

    Returns
    -------
    bytes
        The 32-byte key (ValueError when the file cannot be read or holds something else).
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise ValueError(f"signing key file {str(path)!r} cannot be read: {exc.strerror}") from exc
    if len(raw) == 32:
        return raw
    text = raw.strip()
    try:
        key = bytes.fromhex(text.decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        key = b""
    if len(key) != 32:
        raise ValueError(f"signing key file {str(path)!r} must hold 32 raw bytes or 64 hex characters, "
                         f"got {len(raw)} bytes")
    return key


def link_address(link: Any) -> tuple[str, int] | None:
    """(host, port) a pymavlink udpin/tcpin link listens on (the OS-assigned port for port 0), else None.

    Parameters
    ----------
    link : pymavlink connection
        What ``mavutil.mavlink_connection`` returned.

    Returns
    -------
    tuple of (str, int) or None
        The listening socket's host and port; None for other links.
    """
    sock: Any = getattr(link, "listen", None) or getattr(link, "port", None)
    try:
        host, port = sock.getsockname()[:2]
    except (AttributeError, OSError, TypeError, ValueError):
        return None
    return str(host), int(port)


#: URL schemes pymavlink opens as network links, and whether a port 0 (the OS chooses) makes sense.
NETWORK_SCHEMES = {"udpin": True, "udpout": False, "udp": True, "udpbcast": False, "tcp": False, "tcpin": True}


def check_url(url: str) -> str:
    """``url`` if pymavlink can open it (SCHEME:HOST:PORT with a network scheme, or a serial device path with an
    optional ``,BAUD``), else ValueError naming what is wrong (not pymavlink's "invalid literal for int()").

    Parameters
    ----------
    url : str
        A pymavlink connection string: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``tcp:HOST:PORT``,
        ``tcpin:HOST:PORT`` (port 0 where the OS may choose) or a serial device path with an optional ``,BAUD``.

    Returns
    -------
    str
        ``url`` unchanged.
    """
    forms = "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or a serial device[,BAUD]"
    if not isinstance(url, str) or not url:
        raise ValueError(f"connection must be {forms}, got {url!r}")
    scheme, _, rest = url.partition(":")
    if scheme in NETWORK_SCHEMES:
        host, sep, port = rest.rpartition(":")
        if not sep or not host or not port.isdigit() or not (0 if NETWORK_SCHEMES[scheme] else 1) <= int(port) \
                <= 65535:
            raise ValueError(f"connection {url!r}: expected {scheme}:HOST:PORT with a port number in "
                             f"{0 if NETWORK_SCHEMES[scheme] else 1}..65535")
        return url
    device, _, baud = url.partition(",")
    if device.startswith(("/", "COM")) and (not baud or baud.isdigit()):
        return url
    raise ValueError(f"connection {url!r}: expected {forms}")


class DatagramReader:
    """Messages of a pymavlink connection. On UDP each datagram is parsed on its own, so a truncated or corrupt
    datagram costs that datagram only (pymavlink's parser would keep waiting for the missing bytes and swallow the
    start of the next datagrams); junk that cannot hold a MAVLink packet is counted without parsing. On TCP and
    serial links (byte streams) frames are cut from the stream by their announced length and parsed one by one; a
    frame that does not parse (a bad CRC: a cut frame that took the start of the next one) is dropped one byte at
    a time until the next magic byte, so the stream resynchronises at the next intact frame (pymavlink's own parser
    skips the whole announced length and loses the frame after it).

    Parameters
    ----------
    link : pymavlink connection
        What ``mavutil.mavlink_connection`` returned (UDP when it has ``udp_server``, else a byte stream).
    wanted : collection of int, optional
        Message ids to decode; a UDP datagram holding exactly one frame of another id is skipped undecoded (the
        id read from its header), counted in ``skipped``. None (the default): decode everything.
    """

    MAGIC_V1, MAGIC_V2 = 0xFE, 0xFD

    def __init__(self, link: Any, wanted: Collection[int] | None = None) -> None:
        self.link = link
        self.udp = hasattr(link, "udp_server")
        self.bad = 0  # datagrams (UDP) or stretches of stream (TCP, serial) that were not MAVLink
        self.skipped = 0  # datagrams of messages not wanted, not decoded
        self.wanted = None if wanted is None else frozenset(wanted)
        self._mav = link.mav
        self._stream = bytearray()

    def _reset(self) -> None:
        mav = self._mav
        mav.buf = bytearray()
        mav.buf_index = 0
        mav.expected_length = 8  # HEADER_LEN_V1 + 2, what pymavlink's parser starts from

    def _length(self, data) -> int | None:
        """The length the frame at the start of ``data`` announces (None: too short to tell or no magic byte)."""
        if len(data) < 3:
            return None
        if data[0] == self.MAGIC_V2:
            return 12 + data[1] + (13 if data[2] & 1 else 0)
        if data[0] == self.MAGIC_V1:
            return 8 + data[1]
        return None

    def _msg_id(self, data) -> int:
        """The message id in the header of the frame at the start of ``data`` (its length already checked)."""
        if data[0] == self.MAGIC_V2:
            return data[7] | (data[8] << 8) | (data[9] << 16)
        return data[5]

    def _decode(self, data: bytes) -> list:
        """The message of a datagram holding exactly one frame: pymavlink's ``decode`` (CRC, signature, fields),
        which its stream parser calls too, without the parser's buffering; [] (counted bad) when it fails."""
        if data[0] == self.MAGIC_V2 and data[2] & ~1:  # an incompatibility flag other than "signed"
            self.bad += 1
            return []
        try:
            msg = self._mav.decode(bytearray(data))
        except Exception:  # a bad CRC, signature or field: this datagram only
            self.bad += 1
            return []
        if msg.get_type() == "BAD_DATA" or msg.get_type().startswith("UNKNOWN"):
            self.bad += 1
            return []
        return [msg]

    def _parse(self, data: bytes) -> tuple[list, bool]:
        """(the good messages of ``data``, whether something in it was bad), with a parser reset around it."""
        self._reset()
        try:
            msgs = self._mav.parse_buffer(bytearray(data)) or []
        except Exception:  # pymavlink raises on some corrupt frames; they must never stop the reader
            msgs = []
        truncated = self._mav.buf_len() > 0
        self._reset()
        # an unknown message id cannot be checked (no CRC extra): junk that looks like a frame, not a message
        good = [m for m in msgs if m.get_type() != "BAD_DATA" and not m.get_type().startswith("UNKNOWN")]
        return good, truncated or len(good) < len(msgs) or not good

    def _frames(self) -> list:
        out, buf = [], self._stream
        while buf:
            starts = [i for i in (buf.find(self.MAGIC_V2), buf.find(self.MAGIC_V1)) if i >= 0]
            if not starts:
                buf.clear()
                self.bad += 1
                break
            if min(starts) > 0:
                del buf[:min(starts)]
                self.bad += 1
            need = self._length(buf)
            if need is None or len(buf) < need:
                break
            good, bad = self._parse(bytes(buf[:need]))
            if good and not bad:
                out += good
                del buf[:need]
            else:  # resynchronise: the next magic byte after this one
                self.bad += 1
                del buf[:1]
        return out

    def read(self) -> list | None:
        """The messages of the next datagram (UDP; [] when it was junk) or of the bytes waiting (streams); None
        when nothing is waiting. BAD_DATA and UNKNOWN_* (an id without a CRC check) are never returned."""
        if not self.udp:
            data = self.link.recv(4096)
            if data:
                self._stream += data
            msgs = self._frames()
            return msgs if msgs or data else None
        data = self.link.recv()
        if not data:
            return None
        length = self._length(data)
        if length is None or len(data) < length:
            self.bad += 1
            return []
        if len(data) == length:  # one frame (what pymavlink and autopilots send): decoded without the parser
            if self.wanted is not None and self._msg_id(data) not in self.wanted:
                self.skipped += 1
                return []
            return self._decode(data)
        good, bad = self._parse(data)
        if bad:
            self.bad += 1
        return good
