"""pymavlink set-up shared by the simulator, the bridge and the tests: MAVLink 2, signing keys, link addresses."""

from __future__ import annotations

import os
from pathlib import Path


def mavutil():
    """pymavlink's ``mavutil`` speaking MAVLink 2 (MAVLINK20 is set before the dialect is loaded)."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil as mu

    if getattr(mu.mavlink, "WIRE_PROTOCOL_VERSION", "1.0") != "2.0":
        mu.set_dialect(mu.current_dialect)
    return mu


def read_signing_key(path: str | os.PathLike) -> bytes:
    """The 32-byte MAVLink 2 secret key of a key file: 32 raw bytes or 64 hexadecimal characters."""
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


def link_address(link) -> tuple[str, int] | None:
    """(host, port) a pymavlink udpin/tcpin link listens on (the OS-assigned port for port 0), else None."""
    sock = getattr(link, "listen", None) or getattr(link, "port", None)
    try:
        host, port = sock.getsockname()[:2]
    except (AttributeError, OSError, TypeError, ValueError):
        return None
    return str(host), int(port)
