"""How the processes of one machine of a multi-machine run join the bus.

Each machine's launcher (the supervisor, or a machine agent) opens a session on the machine's
own endpoints from the launch file and connects to the other machines' (and the router's). In
peer mode its processes listen on the same host as the launcher, on ports the OS picks, and
connect to the launcher: gossip then meshes every process of every machine. In client mode every
process goes through the router. Multicast scouting is always off across machines.
"""

from __future__ import annotations

import re

from schemas.keys import RunKeys

from .launchfile import RunSpec
from .zenoh_config import LOOPBACK_ANY, ZenohSettings

__all__ = ["machine_settings", "machine_key", "all_machines_key"]

_ENDPOINT = re.compile(r"^(?P<proto>[a-z0-9]+)/(?P<host>\[[^\]]*\]|[^:\[\]]*):(?P<port>[^?#]*)")
"""`proto/host:port`, an IPv6 host in brackets, optional `?metadata` or `#config` after."""
_WILDCARD = {"0.0.0.0": "127.0.0.1", "[::]": "[::1]"}
"""A launcher listening on every interface is reached by its own processes on loopback."""


def machine_key(keys: RunKeys, machine: str) -> str:
    """Liveliness token of a machine's launcher: `becca/<run>/@machine/<name>`."""
    return f"{keys.prefix}/@machine/{machine}"


def all_machines_key(keys: RunKeys) -> str:
    """Selector of every machine launcher's token of the run."""
    return f"{keys.prefix}/@machine/*"


def _split(endpoint: str) -> tuple[str, str, str]:
    m = _ENDPOINT.match(endpoint)
    if m is None:
        raise ValueError(f"endpoint {endpoint!r} is not PROTO/HOST:PORT, e.g. tcp/10.0.0.1:7447")
    return m["proto"], m["host"], m["port"]


def machine_settings(spec: RunSpec, machine: str) -> tuple[ZenohSettings, ZenohSettings]:
    """Settings of `machine`'s launcher session and of the processes it starts."""
    m = spec.machine(machine)
    upstream = (*m.connect, *(r for r in spec.router if r not in m.connect))
    if m.mode == "client":
        own = ZenohSettings(mode="client", connect=upstream, multicast=False)
        return own, own
    own = ZenohSettings(mode="peer", listen=m.listen, connect=upstream, multicast=False)
    kid_listen: list[str] = []
    to_launcher: list[str] = []
    for ep in m.listen:
        proto, host, _ = _split(ep)
        kid_listen.append(f"{proto}/{host}:0")
        to_launcher.append(f"{proto}/{_WILDCARD.get(host, host)}:{_split(ep)[2]}")
    kids = ZenohSettings(
        mode="peer",
        listen=tuple(dict.fromkeys(kid_listen)) or (LOOPBACK_ANY,),
        connect=(*to_launcher, *upstream),
        multicast=False,
    )
    return own, kids
