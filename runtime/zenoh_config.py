"""One place that builds every process's Zenoh configuration.

Layered like zenoh's own examples: an optional JSON5 file, then the flags, then `--cfg KEY:VALUE`
overrides. With no file and no endpoints it is the embedded default: peer mode, listening on
loopback only. When endpoints are given, multicast scouting is off (it costs ~0.5 s per session
and is often unavailable on real networks); gossip over the given endpoints finds the other peers.
Every link gets the largest send queue Zenoh allows (`TX_QUEUE_BATCHES`), before the overrides:
the readers' window (`runtime.gate`) is sized to fit in it.
"""

from __future__ import annotations

import json
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import zenoh

__all__ = [
    "ZenohSettings",
    "build_config",
    "free_port",
    "read_passwords",
    "LOOPBACK_ANY",
    "TX_QUEUE_BATCHES",
    "TX_QUEUE_BYTES",
]

LOOPBACK_ANY = "tcp/127.0.0.1:0"
"""Listen on loopback, on a port the OS picks."""
CONNECT_RETRY_MS = 50
"""First retry of a failed connect: peers start in parallel, so the first try may be early."""
TX_QUEUE_BATCHES = 16
"""Batches in a link's send queue for the data priority: Zenoh's most (default 2). Batches are
allocated as they are needed, so a link that keeps up holds one or two."""
BATCH_BYTES = 65535
"""Zenoh's batch size (its default and most)."""
TX_QUEUE_BYTES = TX_QUEUE_BATCHES * BATCH_BYTES
"""What a link's send queue holds before a put has to wait for it to drain (measured: a 750 KB
message from a handler on one Zenoh thread went through, a 900 KB one stalled)."""


@dataclass
class ZenohSettings:
    """How a process joins the bus."""

    mode: Literal["peer", "client", "router"] = "peer"
    """Zenoh session mode; peers find each other, clients need a router."""
    connect: tuple[str, ...] = ()
    """Endpoints to connect to, e.g. tcp/192.168.1.10:7447."""
    listen: tuple[str, ...] = ()
    """Endpoints to listen on (default: loopback, any port)."""
    multicast: bool | None = None
    """Multicast scouting; default on only when no endpoint is given."""
    config_file: Path | None = None
    """A Zenoh JSON5 config file, applied first."""
    cfg: tuple[str, ...] = ()
    """Overrides KEY:VALUE, the value JSON5, applied last (transport/unicast/qos/enabled:false)."""
    user: str | None = None
    """Join as this Zenoh user, with its password from --zenoh.passwords."""
    passwords: Path | None = None
    """A `user:password` file (mode 0600): read here so no password is on a command line."""

    def to_args(self) -> list[str]:
        """The same settings as command-line flags of a child process."""
        args = ["--zenoh.mode", self.mode]
        if self.connect:
            args += ["--zenoh.connect", *self.connect]
        if self.listen:
            args += ["--zenoh.listen", *self.listen]
        if self.multicast is not None:
            args += ["--zenoh.multicast", str(self.multicast)]
        if self.config_file is not None:
            args += ["--zenoh.config-file", str(self.config_file)]
        if self.cfg:
            args += ["--zenoh.cfg", *self.cfg]
        if self.user is not None:
            args += ["--zenoh.user", self.user]
        if self.passwords is not None:
            args += ["--zenoh.passwords", str(self.passwords)]
        return args


def free_port() -> int:
    """A TCP port on loopback that is free right now (for a listen endpoint picked in advance)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def read_passwords(path: Path) -> dict[str, str]:
    """User → password of a `user:password` file; {} when it does not exist."""
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        return {}
    out = {}
    for line in lines:
        user, sep, password = line.partition(":")
        if sep and user and password:
            out[user] = password
    return out


def _usrpwd(settings: ZenohSettings) -> str:
    """The `transport/auth/usrpwd` value for `settings.user`, its password from the file."""
    if settings.passwords is None:
        raise ValueError(f"Zenoh user {settings.user!r} needs --zenoh.passwords FILE")
    password = read_passwords(settings.passwords).get(str(settings.user))
    if password is None:
        raise ValueError(f"no password for Zenoh user {settings.user!r} in {settings.passwords}")
    return json.dumps({"user": settings.user, "password": password})


def build_config(settings: ZenohSettings) -> zenoh.Config:
    """The `zenoh.Config` for `settings`; raises `ValueError` naming the bad item on bad input."""
    if settings.config_file is not None:
        if not settings.config_file.is_file():
            raise ValueError(f"Zenoh config file {settings.config_file} does not exist")
        conf = zenoh.Config.from_file(str(settings.config_file))
    else:
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(settings.mode))
        listen = list(settings.listen) or ([LOOPBACK_ANY] if settings.mode == "peer" else [])
        if listen:
            conf.insert_json5("listen/endpoints", json.dumps(listen))
    if settings.connect:
        conf.insert_json5("connect/endpoints", json.dumps(list(settings.connect)))
        conf.insert_json5(
            "connect/retry",
            json.dumps(
                {
                    "period_init_ms": CONNECT_RETRY_MS,
                    "period_max_ms": 1000,
                    "period_increase_factor": 2,
                }
            ),
        )
    if settings.config_file is None or settings.multicast is not None:
        multicast = settings.multicast if settings.multicast is not None else not settings.connect
        conf.insert_json5("scouting/multicast/enabled", json.dumps(multicast))
    if settings.user is not None:
        conf.insert_json5("transport/auth/usrpwd", _usrpwd(settings))
    conf.insert_json5("transport/link/tx/queue/size/data", str(TX_QUEUE_BATCHES))
    for item in settings.cfg:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--cfg expects KEY:VALUE, got {item!r}")
        try:
            conf.insert_json5(key, value)
        except zenoh.ZError as e:
            raise ValueError(f"--cfg {item!r} rejected by Zenoh: {e}") from None
    return conf
