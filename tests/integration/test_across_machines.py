"""Runs across "machines" on loopback: one `becca launch FILE --machine NAME` per machine.

Each machine listens on its own loopback port, so the processes meet only through the endpoints
of the launch file (multicast off), as they would across a network. Also `becca status` on a
running run, a remote process that dies, and `becca router` as the only meeting point.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import textwrap

import pytest
from becca_procs import BECCA, ROLES, ROOT, SPLIT_ROLES, wait_gone
from test_becca_run import reference

from runtime.zenoh_config import free_port

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

STEPS = 300
ON_B = ("world", "preprocess")
"""The world side runs on machine B (the robot), the rest with the supervisor on A."""


def launch_file(tmp_path, run: str, steps: int, machines: str, head: str = "") -> str:
    path = tmp_path / f"{run}.toml"
    path.write_text(
        textwrap.dedent(f"""\
        [run]
        name = "{run}"
        steps = {steps}
        {head}
        """)
        + textwrap.dedent(machines)
        + SPLIT_ROLES
    )
    return str(path)


def two_machines(tmp_path, run: str, steps: int) -> tuple[str, int]:
    """A launch file with machines A and B on loopback ports; returns it and A's port."""
    a, b = free_port(), free_port()
    machines = f"""
    [machine.A]
    listen = ["tcp/127.0.0.1:{a}"]
    [machine.B]
    listen = ["tcp/127.0.0.1:{b}"]
    connect = ["tcp/127.0.0.1:{a}"]
    """
    return launch_file(tmp_path, run, steps, machines), a


def both_pids(a, b) -> dict[int, str]:
    return {**a.child_modules(), **b.child_modules()}


def test_a_run_across_two_machines_completes(becca, tmp_path):
    path, _ = two_machines(tmp_path, "two-machines", STEPS)
    b = becca(["launch", path, "--machine", "B", "--json"])
    a = becca(["launch", path, "--machine", "A", "--json", "--no-progress"])
    assert a.wait(60) == 0, a.stderr
    assert b.wait(30) == 0, b.stderr
    s = a.summary()
    assert s["rewards_received"] == STEPS
    digest, _ = reference(STEPS, 0)
    assert s["reward_digest"] == digest  # the same run as in one process
    by_name = {p["name"]: p for p in s["processes"]}
    assert set(by_name) == set(ROLES)
    for name in ROLES:
        assert by_name[name]["machine"] == ("B" if name in ON_B else "A")
        assert by_name[name]["host"] == socket.gethostname()
    assert {n: by_name[n]["pid"] for n in ON_B} == {n: b.children[n] for n in ON_B}
    assert set(a.children) == {"reward", "agent"} and set(b.children) == set(ON_B)
    assert b.summary()["stop"] == "end of run"
    assert not wait_gone(both_pids(a, b), 10)


def _status(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*BECCA, "status", *args],
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=30,
    )


def test_status_sees_the_processes_of_a_running_run(becca, tmp_path):
    path, a_port = two_machines(tmp_path, "status-run", 10_000_000)
    b = becca(["launch", path, "--machine", "B"])
    a = becca(["launch", path, "--machine", "A", "--no-progress"])
    a.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    r = _status("--run", "status-run", "--connect", f"tcp/127.0.0.1:{a_port}", "--json")
    assert r.returncode == 0, r.stderr
    rows = {row["process"]: row for row in json.loads(r.stdout)["processes"]}
    pids = {**a.children, **b.children}
    for name in ROLES:
        row = rows[name]
        assert row["run"] == "status-run" and row["pid"] == pids[name], row
        assert row["host"] == socket.gethostname()
        assert row["last_step"] >= 0 and row["steps_per_s"] >= 0 and row["rejected"] == 0
    assert {"[machine A]", "[machine B]"} <= rows.keys()
    table = _status("--run", "status-run", "--connect", f"tcp/127.0.0.1:{a_port}").stdout
    assert table.splitlines()[0].split()[:3] == ["RUN", "PROCESS", "HOST"], table
    assert all(name in table for name in ROLES), table

    children = both_pids(a, b)
    a.proc.send_signal(signal.SIGINT)
    assert a.wait(30) == 130, a.stderr
    assert b.wait(30) == 1, b.stderr  # stopped by the supervisor, not a normal end
    assert "supervisor stopping: KeyboardInterrupt" in b.stderr
    assert not wait_gone(children, 15)


def test_a_remote_process_that_dies_fails_the_run_by_name(becca, tmp_path):
    path, _ = two_machines(tmp_path, "remote-death", 10_000_000)
    b = becca(["launch", path, "--machine", "B"])
    a = becca(["launch", path, "--machine", "A", "--no-progress"])
    a.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    children = both_pids(a, b)
    os.kill(b.children["world"], signal.SIGKILL)
    assert a.wait(30) == 1, a.stderr
    failure = a.wait_for_line(r"run failed", timeout_s=1)
    assert "process 'world' on machine 'B'" in failure and "left the bus" in failure, failure
    assert b.wait(30) == 1, b.stderr
    assert f"process 'world' (pid {b.children['world']}) killed by SIGKILL" in b.stderr
    assert not wait_gone(children, 15)


@pytest.mark.parametrize("mode", ["client", "peer"])
def test_the_router_is_the_meeting_point(becca, tmp_path, mode):
    port = free_port()
    router = becca(["router", "--listen", f"tcp/127.0.0.1:{port}"])
    router.wait_for_line(r"router INFO router \w+ listening on", timeout_s=30)
    machines = f"""
    [machine.A]
    mode = "{mode}"
    [machine.B]
    mode = "{mode}"
    """
    run = f"via-router-{mode}"
    path = launch_file(tmp_path, run, STEPS, machines, f'router = ["tcp/127.0.0.1:{port}"]')
    b = becca(["launch", path, "--machine", "B"])
    a = becca(["launch", path, "--machine", "A", "--json", "--no-progress"])
    assert a.wait(60) == 0, a.stderr
    assert b.wait(30) == 0, b.stderr
    assert a.summary()["rewards_received"] == STEPS
    router.wait_for_line(rf"run {run}: process world alive", timeout_s=5)
    router.wait_for_line(r"(client|peer) \w+ connected", timeout_s=1)
    router.proc.send_signal(signal.SIGINT)
    assert router.wait(15) == 0, router.stderr
    assert "router stopped" in router.stderr


@pytest.mark.parametrize(
    ("edit", "args", "message"),
    [
        (("name = ", "# name = "), [], "needs a fixed run id"),
        ((), ["--machine", "C"], "no machine 'C'"),
        ((), ["--record", "x.mcap"], "--record starts the recorder on the supervisor's machine"),
    ],
    ids=["unnamed-run", "unknown-machine", "record-elsewhere"],
)
def test_machine_launch_mistakes_are_clear_errors(tmp_path, edit, args, message):
    path, _ = two_machines(tmp_path, "mistakes", STEPS)
    if edit:
        text = open(path).read().replace(*edit)
        open(path, "w").write(text)
    machine = [] if "--machine" in args else ["--machine", "B"]
    r = subprocess.run(
        [*BECCA, "launch", path, *machine, *args],
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2, r.stderr
    assert "becca: error:" in r.stderr and message in r.stderr and "Traceback" not in r.stderr
    assert "ready on" not in r.stderr


@pytest.mark.parametrize("sub", ["router", "status", "certs"])
def test_help_of_the_machine_commands(sub):
    r = subprocess.run(
        [*BECCA, sub, "--help"], cwd=ROOT, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0 and "usage: becca" in r.stdout, r.stderr


def test_sigterm_to_a_machine_stops_its_processes_and_fails_the_run(becca, tmp_path):
    path, _ = two_machines(tmp_path, "sigterm-machine", 10_000_000)
    b = becca(["launch", path, "--machine", "B"])
    a = becca(["launch", path, "--machine", "A", "--no-progress"])
    a.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    children = both_pids(a, b)
    b.proc.send_signal(signal.SIGTERM)
    assert b.wait(30) == 130, b.stderr
    assert not wait_gone(b.child_modules(), 10)  # the machine's own processes are gone
    assert a.wait(30) == 1, a.stderr
    failure = a.wait_for_line(r"run failed", timeout_s=1)
    assert "on machine 'B'" in failure or "machine 'B' left the bus" in failure, failure
    assert not wait_gone(children, 15)
