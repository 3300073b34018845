"""Which interfaces only this machine can reach: what a served page binds by default.

The trainer's page and the served Rerun viewer bind loopback unless the user names another
interface; both ask here whether a host is loopback before they warn or demand a token.
"""

from __future__ import annotations

import ipaddress

__all__ = ["is_loopback"]


def is_loopback(host: str) -> bool:
    """True for localhost and loopback addresses, where only this machine can reach the page."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
