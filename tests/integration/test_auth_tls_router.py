"""`[auth]` together with `[tls]`: every machine a client of `becca router --launch FILE` over
mutual TLS (the router with its own certificate from `becca certs`), each process its own user.
A run completes; a session needs both a certificate of the run's CA and its user's password to
join; and the router's per-user policy drops actions from every user but the agent's, and from
the agent's user with another machine's certificate."""

from __future__ import annotations

import json
import signal
import textwrap
from dataclasses import replace
from pathlib import Path

import pytest
import zenoh
from becca_procs import (
    ROLES,
    SPLIT_ROLES,
    assert_routed_run_completes,
    becca_ok,
    flood,
    long_routed_run,
    rejected_by,
    start_routed,
    wait_gone,
)

from launch.auth import STATUS_USER, as_user
from launch.launchfile import load
from launch.machines import machine_settings
from runtime.zenoh_config import ZenohSettings, build_config, free_port, read_passwords
from schemas.keys import RunKeys

pytestmark = [
    pytest.mark.slow,
    pytest.mark.timeout(120),
]

RUN = "auth-tls-run"
ROUTER_HOST = "127.0.0.2"
"""Loopback too, but not in every certificate: the router's must name it for clients to connect."""


def auth_tls_run(tmp: Path, steps: int) -> str:
    """A launch file over client machines A and B through a TLS router, with its certificates."""
    path = tmp / f"{RUN}.toml"
    path.write_text(
        textwrap.dedent(f"""\
        [run]
        name = "{RUN}"
        steps = {steps}
        router = ["tls/{ROUTER_HOST}:{free_port()}"]

        [tls]
        ca = "certs/ca.pem"
        [auth]
        passwords = "certs/passwords.txt"

        [machine.A]
        mode = "client"
        [machine.B]
        mode = "client"
        """)
        + SPLIT_ROLES
    )
    made = becca_ok("certs", str(tmp / "certs"), "--launch", str(path)).stdout.split()
    assert {p.rsplit("/", 1)[-1] for p in made} >= {"router.pem", "router.key", "passwords.txt"}
    return str(path)


LISTENING = r"router \S+ listening on tls/"


def test_a_run_with_users_over_tls_completes(becca, tmp_path):
    path = auth_tls_run(tmp_path, 200)
    # the router listens where [run] router says
    procs = start_routed(path, ["--launch", path], LISTENING, becca)
    assert_routed_run_completes(procs, 200)
    r, a, b = procs
    r.proc.send_signal(signal.SIGINT)
    assert r.wait(10) == 0
    assert not wait_gone({**a.child_modules(), **b.child_modules()}, 10)


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    """A long run through its TLS router: (launch file, its folder, the machines' launchers)."""
    tmp = tmp_path_factory.mktemp("auth-tls")
    path = auth_tls_run(tmp, 10_000_000)
    with long_routed_run(path, ["--launch", path], LISTENING) as (_, a, b):
        yield path, tmp, [a, b]


def _client(path: str, user: str) -> ZenohSettings:
    """A session of machine A (its certificate) as `user` (its password)."""
    spec = load(Path(path))
    return as_user(spec, machine_settings(spec, "A")[1], user, "A")


def _with_cert(settings: ZenohSettings, cert: Path | None) -> ZenohSettings:
    """`settings` trusting the run's CA but showing `cert` (None: no certificate at all)."""
    tls = "transport/link/tls/"
    cfg = tuple(c for c in settings.cfg if not c.startswith(tls) or "root_ca" in c)
    if cert is None:
        return replace(settings, cfg=cfg)
    mine = {
        "connect_certificate": str(cert),
        "connect_private_key": str(cert.with_suffix(".key")),
        "enable_mtls": True,
    }
    cfg += tuple(f"{tls}{k}:{json.dumps(v)}" for k, v in mine.items())
    return replace(settings, cfg=cfg)


def test_it_takes_the_runs_certificate_and_the_users_password_to_join(guarded):
    path, tmp, _ = guarded
    right = _client(path, "agent")
    for settings in (_client(path, STATUS_USER), _with_cert(right, tmp / "certs" / "B.pem")):
        with zenoh.open(build_config(settings)):
            pass  # the run's certificate and the user's password: joins
    becca_ok("certs", str(tmp / "rogue"), "--machine", "A")  # the same machine name, another CA
    wrong = 'transport/auth/usrpwd:{"user": "agent", "password": "not-it"}'  # applied last
    wrong_password = replace(right, cfg=(*right.cfg, wrong))
    for settings in (
        _with_cert(right, None),
        _with_cert(right, tmp / "rogue" / "A.pem"),
        wrong_password,
    ):
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            zenoh.open(build_config(settings))
    rows = json.loads(becca_ok("status", "--launch", path, "--json").stdout)["processes"]
    assert {r["process"] for r in rows} >= set(ROLES)


def test_only_the_agents_user_on_the_agents_machine_may_publish_actions(guarded):
    path, tmp, _ = guarded
    action = RunKeys(RUN).wire(RunKeys(RUN).action)  # where the loop takes actions
    before = rejected_by(path, "preprocess")
    flood(_client(path, "reward"), action)  # machine A's certificate, not the agent's user
    flood(_with_cert(_client(path, "agent"), tmp / "certs" / "B.pem"), action)  # nor machine
    assert rejected_by(path, "preprocess") == before
    flood(_client(path, "agent"), action)  # the agent's user on A: let through, and then
    assert rejected_by(path, "preprocess") > before  # rejected by the wire contract as garbage


def test_no_password_is_on_a_process_command_line(guarded):
    path, _, launchers = guarded
    passwords = read_passwords(Path(load(Path(path)).passwords or ""))
    for pid in (pid for launcher in launchers for pid in launcher.child_modules()):
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().decode().split("\0")
        assert "--zenoh.user" in argv and "--zenoh.passwords" in argv, argv
        assert not any(p in a for p in passwords.values() for a in argv), argv
