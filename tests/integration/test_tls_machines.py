"""A run across two machines over mutual TLS (`[tls]` in the launch file, certificates from
`becca certs`): it completes, `becca status` joining with the run's certificates sees it, and a
session with a certificate of another CA, or without TLS, sees nothing of it."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import textwrap

import pytest
from becca_procs import BECCA, ROLES, ROOT, wait_gone

from launch.supervisor import free_port

pytestmark = [
    pytest.mark.slow,
    pytest.mark.timeout(120),
    pytest.mark.skipif(shutil.which("openssl") is None, reason="`becca certs` needs openssl"),
]


def _becca(*args: str) -> subprocess.CompletedProcess[str]:
    r = subprocess.run(
        [*BECCA, *args], cwd=ROOT, stdin=subprocess.DEVNULL, capture_output=True, text=True,
        timeout=60,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return r


def tls_run(tmp_path, run: str, steps: int) -> tuple[str, int]:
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

        [process.world]
        machine = "B"
        [process.preprocess]
        machine = "B"
        [process.reward]
        [process.agent]
        agent = "random"
        """)
    )
    made = _becca("certs", str(tmp_path / "certs"), "--launch", str(path)).stdout.split()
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


def test_only_a_certificate_of_the_runs_ca_joins(becca, tmp_path):
    path, a_port = tls_run(tmp_path, "tls-guarded", 10_000_000)
    rogue = tmp_path / "rogue"
    _becca("certs", str(rogue), "--machine", "A")  # the same machine name, another CA
    b = becca(["launch", path, "--machine", "B"])
    a = becca(["launch", path, "--machine", "A", "--no-progress"])
    a.wait_for_line(r"supervisor INFO first step", timeout_s=60)

    rows = json.loads(_becca("status", "--launch", path, "--json").stdout)["processes"]
    assert {r["process"] for r in rows} >= set(ROLES), rows

    endpoint = f"tls/127.0.0.1:{a_port}"

    def status_with(certs) -> list[dict]:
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
        args = ["--run", "tls-guarded", "--connect", endpoint, "--json", "--cfg", *tls]
        return json.loads(_becca("status", *args).stdout)["processes"]

    assert {r["process"] for r in status_with(tmp_path / "certs")} >= set(ROLES)
    assert status_with(rogue) == []
    plain = f"tcp/127.0.0.1:{a_port}"  # no TLS at all
    r = _becca("status", "--run", "tls-guarded", "--connect", plain, "--json")
    assert json.loads(r.stdout)["processes"] == []

    children = {**a.child_modules(), **b.child_modules()}
    a.proc.send_signal(signal.SIGINT)
    assert a.wait(30) == 130, a.stderr
    assert b.wait(30) == 1, b.stderr
    assert not wait_gone(children, 15)
