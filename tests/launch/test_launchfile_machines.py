"""Launch files across machines: `[machine.NAME]` tables, each process's machine, and the
Zenoh settings each machine's launcher and processes get."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from launch.launchfile import LOCAL, LaunchError, MachineSpec, load
from launch.machines import machine_settings
from runtime.zenoh_config import LOOPBACK_ANY, build_config

ROLES = """
[process.world]
machine = "robot"
[process.preprocess]
machine = "robot"
[process.reward]
[process.agent]
agent = "random"
"""

TWO = (
    """
[run]
name = "demo"
router = ["tcp/10.0.0.9:7447"]

[machine.workstation]
listen = ["tcp/10.0.0.1:7447"]
[machine.robot]
listen = ["tcp/0.0.0.0:7447"]
connect = ["tcp/10.0.0.1:7447"]
"""
    + ROLES
)


@pytest.fixture
def write(tmp_path):
    def write(text: str) -> Path:
        path = tmp_path / "run.toml"
        path.write_text(textwrap.dedent(text))
        return path

    return write


def test_machines_and_where_each_process_runs(write):
    spec = load(write(TWO))
    assert list(spec.machines) == ["workstation", "robot"]
    assert spec.supervisor == "workstation"  # the first machine
    assert spec.machines["robot"] == MachineSpec(
        "robot", ("tcp/0.0.0.0:7447",), ("tcp/10.0.0.1:7447",)
    )
    assert spec.router == ("tcp/10.0.0.9:7447",)
    assert [p.name for p in spec.on("robot")] == ["world", "preprocess"]
    assert [p.name for p in spec.on("workstation")] == ["reward", "agent"]  # the default
    assert "machine" not in spec.process("world").args  # not a flag of the process
    assert spec.run_named


def test_no_machines_is_one_local_machine(write):
    spec = load(write("[run]\n" + ROLES.replace('machine = "robot"', "")))
    assert list(spec.machines) == [LOCAL] and spec.supervisor == LOCAL
    assert spec.on(LOCAL) == spec.processes
    assert not spec.run_named


def test_supervisor_machine_is_chosen_in_run(write):
    spec = load(write(TWO.replace('name = "demo"', 'name = "demo"\nsupervisor = "robot"')))
    assert spec.supervisor == "robot"
    assert [p.name for p in spec.on("robot")] == ["world", "preprocess", "reward", "agent"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('machine = "robot"', 'machine = "robto"'), "did you mean 'robot'?"),
        (('name = "demo"', 'name = "demo"\nsupervisor = "nobody"'), "supervisor = 'nobody'"),
        (("[machine.robot]", "[machine.robot]\nmode = 'router'"), "mode must be one of"),
        (("[machine.robot]", "[machine.robot]\nport = 1"), "unknown keys in [machine.robot]"),
        (('listen = ["tcp/0.0.0.0:7447"]', 'listen = ["0.0.0.0:7447"]'), "needs a protocol"),
        (('listen = ["tcp/0.0.0.0:7447"]', "listen = 7447"), "must be a list of endpoints"),
    ],
)
def test_machine_mistakes_are_named(write, change, message):
    with pytest.raises(LaunchError) as e:
        load(write(TWO.replace(*change)))
    assert message in str(e.value)


def test_a_client_needs_something_to_connect_to(write):
    text = TWO.replace('router = ["tcp/10.0.0.9:7447"]', "").replace(
        '[machine.workstation]\nlisten = ["tcp/10.0.0.1:7447"]',
        "[machine.workstation]\nmode = 'client'",
    )
    with pytest.raises(LaunchError, match="client mode but connects to nothing"):
        load(write(text))


def test_unknown_machine_lookup_suggests(write):
    spec = load(write(TWO))
    with pytest.raises(LaunchError, match="did you mean 'robot'"):
        spec.machine("robt")


def test_settings_of_a_peer_machine(write):
    spec = load(write(TWO))
    own, kids = machine_settings(spec, "robot")
    assert own.mode == "peer" and own.multicast is False
    assert own.listen == ("tcp/0.0.0.0:7447",)
    assert own.connect == ("tcp/10.0.0.1:7447", "tcp/10.0.0.9:7447")
    # processes listen on the launcher's host, any port, and reach the launcher on loopback
    assert kids.listen == ("tcp/0.0.0.0:0",)
    assert kids.connect == ("tcp/127.0.0.1:7447", "tcp/10.0.0.1:7447", "tcp/10.0.0.9:7447")
    assert kids.multicast is False
    own, kids = machine_settings(spec, "workstation")
    assert own.listen == ("tcp/10.0.0.1:7447",) and kids.listen == ("tcp/10.0.0.1:0",)
    assert kids.connect == ("tcp/10.0.0.1:7447", "tcp/10.0.0.9:7447")
    for s in (own, kids):
        build_config(s)  # Zenoh accepts them


def test_settings_of_a_client_machine_and_of_one_without_endpoints(write):
    text = TWO.replace("[machine.robot]", "[machine.robot]\nmode = 'client'")
    own, kids = machine_settings(load(write(text)), "robot")
    assert own == kids and own.mode == "client" and own.listen == ()
    assert own.connect == ("tcp/10.0.0.1:7447", "tcp/10.0.0.9:7447")
    text = TWO.replace('listen = ["tcp/10.0.0.1:7447"]', "")
    own, kids = machine_settings(load(write(text)), "workstation")
    assert own.listen == () and kids.listen == (LOOPBACK_ANY,)
    assert kids.connect == ("tcp/10.0.0.9:7447",)


def test_restart_policy_of_a_process(write):
    text = TWO.replace(
        'agent = "random"',
        'agent = "random"\nrestart = "on-failure"\nmax_restarts = 5\nbackoff_s = 0.5',
    )
    spec = load(write(text))
    agent = spec.process("agent")
    assert (agent.restart, agent.max_restarts, agent.backoff_s) == ("on-failure", 5, 0.5)
    assert agent.args == {"agent": "random"}  # not flags of the process
    world = spec.process("world")
    assert (world.restart, world.max_restarts, world.backoff_s) == ("never", 3, 1.0)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('restart = "sometimes"', "restart must be one of ['never', 'on-failure', 'always']"),
        ("max_restarts = -1", "max_restarts must be a whole number ≥ 0"),
        ("max_restarts = 1.5", "max_restarts must be a whole number ≥ 0"),
        ('backoff_s = "1"', "backoff_s must be a number of seconds ≥ 0"),
    ],
)
def test_restart_policy_mistakes(write, line, message):
    with pytest.raises(LaunchError) as e:
        load(write(TWO.replace('agent = "random"', f'agent = "random"\n{line}')))
    assert "process 'agent'" in str(e.value) and message in str(e.value)


TLS = (
    TWO.replace("tcp/", "tls/").replace("[machine.robot]", '[machine.robot]\ncert = "robot/me.pem"')
    + '\n[tls]\nca = "certs/ca.pem"\n'
)


def test_tls_paths_are_relative_to_the_launch_file(write):
    path = write(TLS)
    spec = load(path)
    assert spec.tls_ca == str(path.parent / "certs/ca.pem")
    ws, robot = spec.machines["workstation"], spec.machines["robot"]
    assert (ws.cert, ws.key) == (
        str(path.parent / "certs/workstation.pem"),
        str(path.parent / "certs/workstation.key"),
    )
    assert robot.cert == str(path.parent / "robot/me.pem")
    assert robot.key == str(path.parent / "certs/robot.key")


def test_tls_needs_tls_endpoints_and_a_ca(write):
    with pytest.raises(LaunchError, match="every endpoint must be tls/HOST:PORT"):
        load(write(TWO + '\n[tls]\nca = "certs/ca.pem"\n'))
    with pytest.raises(LaunchError, match=r"\[tls\] needs ca = "):
        load(write(TLS.replace('ca = "certs/ca.pem"', "ca = 1")))
    with pytest.raises(LaunchError, match=r"unknown keys in \[tls\]: \['cert'\]"):
        load(write(TLS.replace('ca = "certs/ca.pem"', 'ca = "x"\ncert = "y"')))


def test_tls_settings_name_the_machines_certificate(write, tmp_path):
    spec = load(write(TLS))
    with pytest.raises(LaunchError, match="becca certs DIR --launch"):
        machine_settings(spec, "workstation")  # no files yet
    for f in (spec.tls_ca, spec.machines["workstation"].cert, spec.machines["workstation"].key):
        Path(f).parent.mkdir(parents=True, exist_ok=True)
        Path(f).write_text("x")
    own, kids = machine_settings(spec, "workstation")
    assert own.cfg == kids.cfg
    assert f'transport/link/tls/root_ca_certificate:"{spec.tls_ca}"' in own.cfg
    assert "transport/link/tls/enable_mtls:true" in own.cfg
    assert kids.listen == ("tls/10.0.0.1:0",)


def test_access_control_from_the_launch_file(write):
    from launch.machines import access_control

    spec = load(write(TLS))
    assert spec.acl  # on by default with [tls]
    acl = access_control(spec)
    assert acl["enabled"] and acl["default_permission"] == "allow"
    rules = {r["id"]: r for r in acl["rules"]}
    # the robot runs world and preprocessing (the world also sends `done` on the control key)
    # each process's keys, and its wire keys, batches and handed-over last messages
    assert rules["deny-robot"]["key_exprs"] == [
        "becca/demo/@batch/agent",
        "becca/demo/@batch/reward",
        "becca/demo/@last/agent/**",
        "becca/demo/@last/reward/**",
        "becca/demo/@step/agent/**",
        "becca/demo/@step/reward/**",
        "becca/demo/agent/**",
        "becca/demo/reward/**",
    ]
    assert rules["deny-workstation"]["key_exprs"] == [
        "becca/demo/@batch/preprocess",
        "becca/demo/@batch/world",
        "becca/demo/@last/preprocess/**",
        "becca/demo/@last/world/**",
        "becca/demo/@step/preprocess/**",
        "becca/demo/@step/world/**",
        "becca/demo/preprocess/**",
        "becca/demo/world/**",
    ]
    assert all(r["flows"] == ["ingress"] and r["permission"] == "deny" for r in rules.values())
    assert {s["id"]: s["cert_common_names"] for s in acl["subjects"]} == {
        "machine-workstation": ["workstation"],
        "machine-robot": ["robot"],
    }


def test_access_control_needs_peer_mode(write):
    text = TLS.replace("[machine.robot]", "[machine.robot]\nmode = 'client'")
    with pytest.raises(LaunchError, match="set acl = false"):
        load(write(text))
    assert not load(
        write(text.replace('ca = "certs/ca.pem"', 'ca = "certs/ca.pem"\nacl = false'))
    ).acl
