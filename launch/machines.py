"""How the processes of one machine of a multi-machine run join the bus.

Each machine's launcher (the supervisor, or a machine launcher) opens a session on the machine's
own endpoints from the launch file and connects to the other machines' (and the router's). In
peer mode its processes listen on the same host as the launcher, on ports the OS picks, and
connect to the launcher: gossip then meshes every process of every machine. In client mode every
process goes through the router. Multicast scouting is always off across machines.
"""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

from runtime.zenoh_config import LOOPBACK_ANY, ZenohSettings, free_port
from schemas.keys import RunKeys

from .auth import as_user, deny_only, launcher_user
from .launchfile import LaunchError, RunSpec

__all__ = [
    "all_machines_key",
    "hosts_of",
    "launcher_settings",
    "machine_key",
    "machine_settings",
    "tls_cfg",
]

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


def hosts_of(endpoints: tuple[str, ...]) -> list[str]:
    """The hosts of `endpoints` (what a machine's certificate must name)."""
    return [_split(ep)[1] for ep in endpoints]


def machine_settings(spec: RunSpec, machine: str) -> tuple[ZenohSettings, ZenohSettings]:
    """Settings of `machine`'s launcher session and of the processes it starts."""
    m = spec.machine(machine)
    upstream = (*m.connect, *(r for r in spec.router if r not in m.connect))
    tls = _tls_cfg(spec, machine)
    if m.mode == "client":
        own = ZenohSettings(mode="client", connect=upstream, multicast=False, cfg=tls)
        return as_user(spec, own, launcher_user(machine), machine), own  # each: its own user
    own = ZenohSettings(mode="peer", listen=m.listen, connect=upstream, multicast=False, cfg=tls)
    kid_listen: list[str] = []
    to_launcher: list[str] = []
    for ep in m.listen:
        proto, host, _ = _split(ep)
        kid_listen.append(f"{proto}/{host}:0")
        to_launcher.append(f"{proto}/{_WILDCARD.get(host, host)}:{_split(ep)[2]}")
    default_listen = "tls/127.0.0.1:0" if tls else LOOPBACK_ANY
    kids = ZenohSettings(
        mode="peer",
        listen=tuple(dict.fromkeys(kid_listen)) or (default_listen,),
        connect=(*to_launcher, *upstream),
        multicast=False,
        cfg=tls,
    )
    return own, kids


def launcher_settings(
    spec: RunSpec, machine: str | None, zenoh: ZenohSettings | None
) -> tuple[ZenohSettings, ZenohSettings]:
    """Settings of a launcher's own session and of the processes it starts.

    Args:
        spec: The run.
        machine: The launcher's machine across machines; None: every process here.
        zenoh: Settings given on the command line (across machines only its config file is
            used, under the machine's endpoints); None: the embedded default.

    With neither a machine nor settings, the launcher listens on a free loopback port and every
    child connects there, so the children find each other by gossip with no router and no
    multicast.
    """
    if machine is not None:
        own, kids = machine_settings(spec, machine)
        if zenoh is not None and zenoh.config_file is not None:
            file = zenoh.config_file  # e.g. TLS settings, under the machine's endpoints
            own, kids = replace(own, config_file=file), replace(kids, config_file=file)
        return own, kids
    if zenoh is not None:
        return zenoh, zenoh
    port = free_port()
    own = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    kids = ZenohSettings(
        connect=(f"tcp/127.0.0.1:{port}",), listen=(LOOPBACK_ANY,), multicast=False
    )
    return own, kids


def _tls_cfg(spec: RunSpec, machine: str) -> tuple[str, ...]:
    """`--cfg` items for mutual TLS with `machine`'s certificate; () without [tls]."""
    if spec.tls_ca is None:
        return ()
    m = spec.machine(machine)
    items = tls_cfg(spec, machine, m.cert, m.key)
    if spec.acl:
        items += (f"access_control:{json.dumps(access_control(spec))}",)
    return items


def tls_cfg(spec: RunSpec, name: str, cert: str | None, key: str | None) -> tuple[str, ...]:
    """`--cfg` items for mutual TLS with the run's CA and the certificate of a machine or the router."""
    assert spec.tls_ca is not None
    files = {"CA": spec.tls_ca, "certificate": cert, "key": key}
    for what, file in files.items():
        if file is None or not Path(file).is_file():
            raise LaunchError(
                f"{spec.source}: {name!r} needs its TLS {what} {file}; make the certificates with"
                f" `becca certs DIR --launch {spec.source}` and copy ca.pem, {name}.pem and"
                f" {name}.key to this machine"
            )
    values = {
        "root_ca_certificate": spec.tls_ca,
        "listen_certificate": cert,
        "listen_private_key": key,
        "connect_certificate": cert,
        "connect_private_key": key,
        "enable_mtls": True,
    }
    return tuple(f"transport/link/tls/{k}:{json.dumps(v)}" for k, v in values.items())


def publishers(spec: RunSpec) -> dict[str, set[str]]:
    """Key prefix chunk (a process, or `supervisor`) → the machines allowed to publish under it."""
    out = {p.name: {p.machine} for p in spec.processes}
    world = {p.machine for p in spec.processes if p.name == "world"}
    out["supervisor"] = {spec.supervisor} | world  # the world announces `done` on control
    return out


def access_control(spec: RunSpec) -> dict:
    """Zenoh access control generated from the launch file.

    A machine (its certificate's common name) may put or delete under `becca/<run>/<process>/`
    only where it runs <process>; every process enforces this on what it receives.
    """
    keys = RunKeys(spec.run)
    allowed = publishers(spec)
    rules, subjects, policies = [], [], []
    for m in spec.machines:
        denied = sorted(k for c, ms in allowed.items() if m not in ms for k in keys.sent_by(c))
        if not denied:
            continue
        rules.append(
            {
                "id": f"deny-{m}",
                "messages": ["put", "delete"],
                "flows": ["ingress"],
                "permission": "deny",
                "key_exprs": denied,
            }
        )
        subjects.append({"id": f"machine-{m}", "cert_common_names": [m]})
        policies.append({"rules": [f"deny-{m}"], "subjects": [f"machine-{m}"]})
    return deny_only(rules, subjects, policies)
