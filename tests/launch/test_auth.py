"""`[auth]` in a launch file: validation, the router's and each machine's passwords files, and
the router's access policy."""

from __future__ import annotations

import json
import textwrap
from dataclasses import replace

import pytest

from launch.auth import (
    STATUS_USER,
    access_control,
    as_user,
    launcher_user,
    machine_users,
    make_passwords,
    users,
)
from launch.launchfile import LaunchError, load
from launch.pki import make_certs
from launch.router_config import router_settings
from runtime.zenoh_config import ZenohSettings, build_config

HEAD = """
[run]
name = "guarded"
router = ["tcp/10.0.0.9:7447"]
[auth]
passwords = "secrets/passwords.txt"
[machine.ws]
mode = "client"
[machine.robot]
mode = "{robot_mode}"
[process.world]
machine = "robot"
[process.preprocess]
machine = "robot"
[process.reward]
[process.agent]
agent = "random"
"""


def spec_of(tmp_path, robot_mode: str = "client"):
    path = tmp_path / "run.toml"
    path.write_text(textwrap.dedent(HEAD.format(robot_mode=robot_mode)))
    return load(path)


def test_auth_needs_every_machine_in_client_mode(tmp_path):
    with pytest.raises(LaunchError, match=r"client mode.*\['robot'\]"):
        spec_of(tmp_path, robot_mode="peer")


def _passwords(path) -> dict[str, str]:
    return dict(line.split(":", 1) for line in path.read_text().splitlines())


def test_the_router_holds_every_user_and_each_machine_only_its_own(tmp_path):
    spec = spec_of(tmp_path)
    full, ws, robot = make_passwords(spec)
    secrets = tmp_path / "secrets"
    assert (full, ws, robot) == tuple(
        secrets / f for f in ("passwords.txt", "passwords-ws.txt", "passwords-robot.txt")
    )
    assert all(f.stat().st_mode & 0o777 == 0o600 for f in (full, ws, robot))
    first = _passwords(full)
    assert sorted(first) == sorted(
        ["world", "preprocess", "reward", "agent", "launcher-ws", "launcher-robot", STATUS_USER]
    )
    assert len(set(first.values())) == len(first)
    assert sorted(_passwords(robot)) == sorted(
        ["world", "preprocess", "launcher-robot", STATUS_USER]
    )
    assert sorted(_passwords(ws)) == sorted(machine_users(spec, "ws"))
    assert sorted(machine_users(spec, "ws")) == sorted(
        ["reward", "agent", "launcher-ws", STATUS_USER]
    )
    assert all(first[u] == p for f in (ws, robot) for u, p in _passwords(f).items())
    make_passwords(spec)  # again: every password kept
    assert _passwords(full) == first and set(_passwords(robot).items()) <= set(first.items())


def test_a_process_joins_as_its_own_user_from_its_machines_file_alone(tmp_path):
    spec = spec_of(tmp_path)
    full, ws, _ = make_passwords(spec)
    full.unlink()  # the router's file is not on the machines
    s = as_user(spec, ZenohSettings(mode="client", connect=("tcp/10.0.0.9:7447",)), "agent", "ws")
    password = _passwords(ws)["agent"]
    argv = s.to_args()
    assert argv[-4:] == ["--zenoh.user", "agent", "--zenoh.passwords", str(ws)]
    assert not any(password in a for a in argv)
    creds = json.loads(str(build_config(s).get_json("transport/auth/usrpwd")))
    assert creds["user"] == "agent" and creds["password"] == password
    with pytest.raises(LaunchError, match=r"passwords-robot.txt.*'robot' runs no process 'agent'"):
        as_user(spec, ZenohSettings(), "agent", "robot")


def test_a_machine_may_name_its_own_secrets_file_but_not_share_one(tmp_path):
    path = tmp_path / "run.toml"
    text = textwrap.dedent(HEAD.format(robot_mode="client"))
    path.write_text(text.replace("[machine.robot]\n", '[machine.robot]\npasswords = "robot.txt"\n'))
    assert load(path).machine("robot").passwords == str(tmp_path / "robot.txt")
    path.write_text(
        text.replace(
            "[machine.robot]\n", '[machine.robot]\npasswords = "secrets/passwords-ws.txt"\n'
        )
    )
    with pytest.raises(LaunchError, match=r"a secrets file of its own.*passwords-ws.txt"):
        load(path)
    no_auth = text.replace('[auth]\npasswords = "secrets/passwords.txt"\n', "")
    path.write_text(no_auth.replace("[machine.robot]\n", '[machine.robot]\npasswords = "r.txt"\n'))
    with pytest.raises(LaunchError, match=r"\[machine.robot\] passwords .*no \[auth\]"):
        load(path)


def test_the_router_refuses_a_passwords_file_that_lacks_a_user(tmp_path):
    spec = spec_of(tmp_path)
    full, *_ = make_passwords(spec)
    full.write_text("".join(f"{u}:{p}\n" for u, p in _passwords(full).items() if u != "agent"))
    with pytest.raises(LaunchError, match=r"lacks users \['agent'\]"):
        router_settings(spec, ZenohSettings("router", listen=spec.router, multicast=False))


def _denied(policy: dict, user: str) -> list[str]:
    return {r["id"]: r["key_exprs"] for r in policy["rules"]}[f"deny-{user}"]


def test_only_the_agent_may_publish_actions_and_only_the_supervisor_control(tmp_path):
    spec = spec_of(tmp_path)
    policy = access_control(spec)
    actions = [
        "becca/guarded/agent/**",
        "becca/guarded/@step/agent/**",
        "becca/guarded/@batch/agent",
    ]
    for user in users(spec):
        for action in actions:  # its own keys, its wire keys, its batches
            assert (action in _denied(policy, user)) == (user != "agent"), (user, action)
    assert "becca/guarded/supervisor/**" not in _denied(policy, "world")  # it announces `done`
    assert "becca/guarded/supervisor/**" not in _denied(policy, launcher_user("ws"))
    assert "becca/guarded/supervisor/**" in _denied(policy, launcher_user("robot"))
    assert "becca/guarded/@alive/agent" in _denied(policy, "world")
    assert "becca/guarded/@alive/world" not in _denied(policy, "world")
    assert {s["id"]: s["usernames"] for s in policy["subjects"]}["user-agent"] == ["agent"]


TLS = """
[run]
name = "guarded"
router = ["tls/10.0.0.9:7447"]
[tls]
ca = "certs/ca.pem"
[auth]
passwords = "certs/passwords.txt"
[machine.{name}]
mode = "client"
[process.world]
[process.preprocess]
[process.reward]
[process.agent]
"""


def tls_spec(tmp_path, name: str = "robot"):
    path = tmp_path / "run.toml"
    path.write_text(TLS.format(name=name))
    return load(path)


def test_auth_with_tls_loads_without_the_per_machine_acl(tmp_path):
    spec = tls_spec(tmp_path)
    assert spec.tls_ca is not None and spec.passwords is not None and not spec.acl
    with pytest.raises(LaunchError, match=r"\[machine.router\].*another name"):
        tls_spec(tmp_path, name="router")


def test_the_tls_router_takes_its_own_certificate_and_the_runs_users(tmp_path):
    spec = tls_spec(tmp_path)
    certs = tmp_path / "certs"
    make_certs(certs, {"robot": [], "router": ["10.0.0.9"]})
    make_passwords(spec)
    listen = ZenohSettings("router", listen=spec.router, multicast=False)
    cfg = router_settings(spec, listen).cfg
    assert f'transport/link/tls/listen_certificate:"{certs / "router.pem"}"' in cfg
    assert "transport/link/tls/enable_mtls:true" in cfg
    assert any(c.startswith("transport/auth/usrpwd/dictionary_file:") for c in cfg)
    assert any(c.startswith("access_control:") for c in cfg)
    build_config(replace(listen, cfg=cfg))  # Zenoh takes it
    with pytest.raises(LaunchError, match=r"tls/HOST:PORT.*tcp/0.0.0.0:7447"):
        router_settings(spec, replace(listen, listen=("tcp/0.0.0.0:7447",)))


def _subjects(spec) -> dict[str, dict]:
    return {s["id"]: s for s in access_control(spec)["subjects"]}


def test_with_tls_a_user_counts_only_with_its_machines_certificate(tmp_path):
    subjects = _subjects(tls_spec(tmp_path))
    assert subjects["user-agent"]["cert_common_names"] == ["robot"]
    assert subjects["user-agent-elsewhere"]["cert_common_names"] == ["router"]
    assert "cert_common_names" not in subjects[f"user-{STATUS_USER}"]  # it may run anywhere
    assert "cert_common_names" not in _subjects(spec_of(tmp_path))["user-agent"]  # without TLS
