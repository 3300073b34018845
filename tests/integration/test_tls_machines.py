"""A run across two machines over mutual TLS (`[tls]` in the launch file, certificates from
`becca certs`): it completes, `becca status` joining with the run's certificates sees it, a
session with a certificate of another CA, or without TLS, sees nothing of it, and the access
control generated from the launch file drops actions from a machine that does not run the agent."""

from __future__ import annotations

import json
import signal
import textwrap
from pathlib import Path

import pytest
from becca_procs import (
    ROLES,
    SPLIT_ROLES,
    BeccaProcess,
    becca_ok,
    flood,
    rejected_by,
    status_rows,
    wait_gone,
)

from launch.launchfile import load
from launch.machines import machine_settings
from runtime.zenoh_config import free_port
from schemas.keys import RunKeys

pytestmark = [
    pytest.mark.slow,
    pytest.mark.timeout(120),
]


def tls_run(tmp_path: Path, run: str, steps: int) -> tuple[str, int]:
    a, b = free_port(), free_port()
    path = tmp_path / f"{run}.toml"
    path.write_text(
        textwrap.dedent(f"""\
        [run]
        name = "{run}"
        steps = {steps}

        [tls]
        ca = "certs/ca.pem"

        [machine.A]
        listen = ["tls/127.0.0.1:{a}"]
        [machine.B]
        listen = ["tls/127.0.0.1:{b}"]
        connect = ["tls/127.0.0.1:{a}"]
        """)
        + SPLIT_ROLES
    )
    made = becca_ok("certs", str(tmp_path / "certs"), "--launch", str(path)).stdout.split()
    assert sorted(p.rsplit("/", 1)[-1] for p in made) == sorted(
        ["ca.pem", "ca.key", "A.pem", "A.key", "B.pem", "B.key"]
    )
    return str(path), a


def test_a_tls_run_across_two_machines_completes(becca, tmp_path):
    path, _ = tls_run(tmp_path, "tls-run", 300)
    b = becca(["launch", path, "--machine", "B", "--json"])
    a = becca(["launch", path, "--machine", "A", "--json", "--no-progress"])
    assert a.wait(60) == 0, a.stderr
    assert b.wait(30) == 0, b.stderr
    assert a.summary()["rewards_received"] == 300
    assert not wait_gone({**a.child_modules(), **b.child_modules()}, 10)


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    """A long TLS run on machines A and B: (launch file, A's port, the launch file's folder)."""
    tmp = tmp_path_factory.mktemp("guarded")
    path, a_port = tls_run(tmp, "tls-guarded", 10_000_000)
    b = BeccaProcess(["launch", path, "--machine", "B"])
    a = BeccaProcess(["launch", path, "--machine", "A", "--no-progress"])
    try:
        a.wait_for_line(r"supervisor INFO first step", timeout_s=60)
        yield path, a_port, tmp
        children = {**a.child_modules(), **b.child_modules()}
        a.proc.send_signal(signal.SIGINT)
        assert a.wait(30) == 130, a.stderr
        assert b.wait(30) == 1, b.stderr
        assert not wait_gone(children, 15)
    finally:
        a.cleanup()
        b.cleanup()


def test_only_a_certificate_of_the_runs_ca_joins(guarded):
    path, a_port, tmp = guarded
    rogue = tmp / "rogue"
    becca_ok("certs", str(rogue), "--machine", "A")  # the same machine name, another CA
    assert {r["process"] for r in status_rows("--launch", path)} >= set(ROLES)

    endpoint = f"tls/127.0.0.1:{a_port}"

    def status_with(certs: Path) -> list[dict]:
        tls = [
            f"transport/link/tls/{k}:{json.dumps(str(certs / f))}"
            for k, f in [
                ("root_ca_certificate", "ca.pem"),
                ("connect_certificate", "A.pem"),
                ("connect_private_key", "A.key"),
                ("listen_certificate", "A.pem"),
                ("listen_private_key", "A.key"),
            ]
        ] + ["transport/link/tls/enable_mtls:true"]
        return status_rows("--run", "tls-guarded", "--connect", endpoint, "--cfg", *tls)

    assert {r["process"] for r in status_with(tmp / "certs")} >= set(ROLES)
    assert status_with(rogue) == []
    plain = f"tcp/127.0.0.1:{a_port}"  # no TLS at all
    assert status_rows("--run", "tls-guarded", "--connect", plain) == []


def test_the_access_control_lets_only_the_agents_machine_publish_actions(guarded):
    path, _, _ = guarded
    spec = load(Path(path))
    keys = RunKeys("tls-guarded")
    action = keys.wire(keys.action)  # preprocessing (on B) reads it; the agent runs on A
    before = rejected_by(path, "preprocess")
    flood(machine_settings(spec, "B")[1], action)  # B's certificate: denied on arrival
    assert rejected_by(path, "preprocess") == before
    flood(machine_settings(spec, "A")[1], action)  # A's: let through, and then rejected
    assert rejected_by(path, "preprocess") > before  # by the wire contract as garbage
