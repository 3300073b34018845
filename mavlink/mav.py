"""pymavlink, loaded for MAVLink 2 (the `common`+`ardupilotmega` dialect), and address checks.

pymavlink picks the wire version from the MAVLINK20 environment variable when it is first
imported, so everything in `mavlink` imports it through here.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402 - after choosing MAVLink 2

__all__ = ["ADDRESS_PREFIXES", "mavlink", "mavutil", "check_address"]

mavlink = mavutil.mavlink
ADDRESS_PREFIXES = ("udpin:", "udpout:", "udp:", "tcp:", "tcpin:")
"""Network addresses pymavlink understands; anything else must be a serial device."""


def check_address(address: str) -> str:
    """Returns `address` if pymavlink can open it; raises `ValueError` with a fix-it hint.

    Network addresses are PREFIX:HOST:PORT; a serial device is a path (with --baud).
    """
    if address.startswith(ADDRESS_PREFIXES):
        _, _, rest = address.partition(":")
        host, _, port = rest.rpartition(":")
        if not host or not port.isdigit():
            raise ValueError(
                f"vehicle address {address!r} needs HOST:PORT after the prefix,"
                " e.g. tcp:127.0.0.1:5760 or udpin:0.0.0.0:14550"
            )
        return address
    if address.startswith("/") or address.upper().startswith("COM"):
        return address
    raise ValueError(
        f"vehicle address {address!r} is neither {', '.join(ADDRESS_PREFIXES)}HOST:PORT"
        " nor a serial device path such as /dev/ttyACM0"
    )
