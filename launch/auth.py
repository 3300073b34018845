"""User/password authentication with one Zenoh user per process, and the router's access policy.

With `[auth]` in the launch file every process joins the bus as its own user (its process name;
machine launchers as `launcher-<machine>`, `becca status` as `status`). `becca certs DIR --launch
FILE` writes the passwords (`user:password` lines, mode 0600): every user's into the file
`[auth] passwords` names, which only the router reads, and into each machine's own file
(`passwords-NAME.txt` beside it) only the users of that machine: its processes, its launcher
and `becca status`. A machine that is taken over then cannot join as a process of another
machine, the agent included. `becca router --launch FILE` accepts only the run's users and
drops, on arrival, every put, delete, queryable, reply and liveliness token a user sends under
another process's keys: only the agent publishes actions, only the preprocessing sensors and
commands, and so on.

Why through a router: in Zenoh 1.x only the side that accepts a connection checks the user
(the opening side sends it, and learns nothing of the other's), so in a mesh of peers half of
the links would carry no user to check. Every process of an `[auth]` run is therefore a client
of the router, which accepts every connection and so knows every sender.
"""

from __future__ import annotations

import json
import os
import secrets
from dataclasses import replace
from pathlib import Path

from runtime.zenoh_config import ZenohSettings, read_passwords
from schemas.keys import RunKeys

from .launchfile import ROUTER, LaunchError, RunSpec

__all__ = [
    "STATUS_USER",
    "as_user",
    "deny_only",
    "launcher_user",
    "machine_users",
    "make_passwords",
    "router_auth",
    "users",
    "write_private",
]

STATUS_USER = "status"
"""The user of `becca status`: it reads the bus and publishes nothing."""
PASSWORD_BYTES = 18
"""Random bytes per password (24 URL-safe characters)."""
GUARDED = ["put", "delete", "declare_queryable", "reply", "liveliness_token"]
"""Zenoh ACL message kinds a user may send only under the keys of its own process."""


def launcher_user(machine: str) -> str:
    """The user of a machine's launcher (the supervisor or a machine launcher)."""
    return f"launcher-{machine}"


def users(spec: RunSpec) -> list[str]:
    """Every user of the run: its processes, the machine launchers, and `becca status`."""
    return [
        *(p.name for p in spec.processes),
        *(launcher_user(m) for m in spec.machines),
        STATUS_USER,
    ]


def machine_users(spec: RunSpec, machine: str) -> list[str]:
    """The users whose passwords `machine` holds: its processes, its launcher, `becca status`.

    `status` publishes nothing under the run (the router's policy), so every machine may hold it.
    """
    return [*(p.name for p in spec.on(machine)), launcher_user(machine), STATUS_USER]


def write_private(path: Path, data: bytes) -> Path:
    """Writes a secret (passwords, a key) to `path`, readable by its owner only from the start."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    path.chmod(0o600)  # an older file keeps its mode through O_TRUNC
    return path


def _write_passwords(path: Path, passwords: dict[str, str]) -> Path:
    """Writes `user:password` lines to `path` (mode 0600)."""
    return write_private(path, "".join(f"{u}:{p}\n" for u, p in passwords.items()).encode())


def make_passwords(spec: RunSpec) -> list[Path]:
    """Writes the router's file with every user, and each machine's with only its own.

    A user already in the router's file keeps its password, so machines can be added later;
    returns the router's file first, then each machine's.
    """
    assert spec.passwords is not None
    known = read_passwords(Path(spec.passwords))
    for user in users(spec):
        known.setdefault(user, secrets.token_urlsafe(PASSWORD_BYTES))
    written = [_write_passwords(Path(spec.passwords), known)]
    for name, m in spec.machines.items():
        assert m.passwords is not None  # set for every machine with [auth]
        own = {u: known[u] for u in machine_users(spec, name)}
        written.append(_write_passwords(Path(m.passwords), own))
    return written


def as_user(spec: RunSpec, settings: ZenohSettings, user: str, machine: str) -> ZenohSettings:
    """`settings` joining as `user` with `machine`'s own secrets file (unchanged without `[auth]`).

    They name the user and the file, not the password: a child process reads it from the file,
    so no password shows on a command line (`ps`). Only the machine's own file is read: the
    router's, with every user, need not be on the machine.
    """
    if spec.passwords is None:
        return settings
    own = spec.machine(machine).passwords
    assert own is not None  # set for every machine with [auth]
    path = Path(own).resolve()
    if user not in read_passwords(path):
        where = (
            f"machine {machine!r} runs no process {user!r}"
            if user not in machine_users(spec, machine)
            else f"make it with `becca certs DIR --launch {spec.source}` and copy it there"
        )
        raise LaunchError(
            f"{spec.source}: no password for user {user!r} in {own}, machine {machine!r}'s own"
            f" secrets file; {where}"
        )
    return replace(settings, user=user, passwords=path)


def _allowed(spec: RunSpec) -> dict[str, set[str]]:
    """User → the key chunks (`becca/<run>/<chunk>/**`) it may publish under."""
    out = {p.name: {p.name} for p in spec.processes}
    if "world" in out:
        out["world"].add("supervisor")  # the world announces `done` on the control stream
    out[launcher_user(spec.supervisor)] = {"supervisor"}
    return out


def _homes(spec: RunSpec) -> dict[str, str]:
    """User → the machine whose certificate it must show (`becca status` may run anywhere)."""
    out = {p.name: p.machine for p in spec.processes}
    return out | {launcher_user(m): m for m in spec.machines}


def deny_only(rules: list[dict], subjects: list[dict], policies: list[dict]) -> dict:
    """A Zenoh `access_control` section that allows all but what `policies` deny their subjects.

    Both generated policies (per machine under [tls], per user under [auth]) have this shape.
    """
    return {
        "enabled": True,
        "default_permission": "allow",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def access_control(spec: RunSpec) -> dict:
    """The router's policy: a user's messages under another process's keys are dropped.

    With [tls], so are all of a user's messages in the run that come with another certificate of
    the run than its machine's: a password that leaks to another machine is of no use there.
    """
    keys = RunKeys(spec.run)
    prefix = keys.prefix
    allowed = _allowed(spec)
    chunks = sorted({c for cs in allowed.values() for c in cs})
    tokens = {p.name: f"{prefix}/@alive/{p.name}" for p in spec.processes}
    tokens |= {launcher_user(m): f"{prefix}/@machine/{m}" for m in spec.machines}
    homes = _homes(spec)
    rules, subjects, policies = [], [], []
    for user in users(spec):
        denied = [k for c in chunks if c not in allowed.get(user, set()) for k in keys.sent_by(c)]
        denied += [key for owner, key in sorted(tokens.items()) if owner != user]
        rules.append(
            {
                "id": f"deny-{user}",
                "messages": GUARDED,
                "flows": ["ingress"],
                "permission": "deny",
                "key_exprs": denied,
            }
        )
        home = homes.get(user) if spec.tls_ca is not None else None
        others = [m for m in (*spec.machines, ROUTER) if m != home] if home is not None else []
        subject = {"id": f"user-{user}", "usernames": [user]}
        if home is not None:  # Zenoh 1.10 applied only one of two overlapping subjects (tried)
            subject["cert_common_names"] = [home]
        subjects.append(subject)
        policies.append({"rules": [f"deny-{user}"], "subjects": [f"user-{user}"]})
        if not others:
            continue
        rules.append(
            {
                "id": f"deny-{user}-elsewhere",
                "messages": GUARDED,
                "flows": ["ingress"],
                "permission": "deny",
                "key_exprs": keys.everything,
            }
        )
        subjects.append(
            {"id": f"user-{user}-elsewhere", "usernames": [user], "cert_common_names": others}
        )
        policies.append(
            {"rules": [f"deny-{user}-elsewhere"], "subjects": [f"user-{user}-elsewhere"]}
        )
    return deny_only(rules, subjects, policies)


def router_auth(spec: RunSpec) -> tuple[str, ...]:
    """The router's `--cfg` items: the run's users (no one else may connect) and its policy."""
    if spec.passwords is None:
        return ()
    path = Path(spec.passwords)
    missing = sorted(set(users(spec)) - set(read_passwords(path)))
    if missing:
        raise LaunchError(
            f"{spec.source}: the router's passwords file {path} lacks users {missing}; make it"
            f" with `becca certs DIR --launch {spec.source}` (it keeps the passwords it has)"
        )
    return (
        f"transport/auth/usrpwd/dictionary_file:{json.dumps(str(path.resolve()))}",
        f"access_control:{json.dumps(access_control(spec))}",
    )
