"""Restart policies: a killed process with `restart = "on-failure"` is started again by its
launcher (the supervisor, or the machine agent of its machine) and the run completes; past
`max_restarts` its death fails the run, naming it.

The restarted process is the monitor (`launch.monitor`), which is off the step path. A lockstep
role (world, preprocessing, reward, agent) restarted mid-run cannot yet resume its place in the
loop, so the run stalls and fails on the stall timeout.
"""

from __future__ import annotations

import os
import re
import signal
import textwrap

import pytest
from becca_procs import wait_gone

from launch.supervisor import free_port

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

MONITOR = """
[process.monitor]
module = "launch.monitor"
machine = "{machine}"
every_s = 1.0
restart = "on-failure"
max_restarts = {max_restarts}
backoff_s = 0.2
"""


def write(tmp_path, run: str, steps: int, max_restarts: int, machines: bool) -> str:
    head = f'[run]\nname = "{run}"\nsteps = {steps}\n'
    if machines:
        a, b = free_port(), free_port()
        head += textwrap.dedent(f"""
        [machine.A]
        listen = ["tcp/127.0.0.1:{a}"]
        [machine.B]
        listen = ["tcp/127.0.0.1:{b}"]
        connect = ["tcp/127.0.0.1:{a}"]
        """)
    roles = "[process.world]\n[process.preprocess]\n[process.reward]\n[process.agent]\n"
    roles += 'agent = "random"\n'
    monitor = MONITOR.format(machine="B" if machines else "local", max_restarts=max_restarts)
    path = tmp_path / f"{run}.toml"
    path.write_text(head + roles + monitor)
    return str(path)


def _kill_monitor(launcher) -> int:
    pid = launcher.children["monitor"]
    os.kill(pid, signal.SIGKILL)
    return pid


def test_a_killed_process_is_restarted_and_the_run_completes(becca, tmp_path):
    path = write(tmp_path, "restart-local", 4000, 2, machines=False)
    run = becca(["launch", path, "--json", "--no-progress"])
    run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    old = _kill_monitor(run)
    run.wait_for_line(r"restarting it in 0\.2 s \(restart 1 of 2, policy on-failure\)", 10)
    run.wait_for_line(r"restarted 'monitor' as pid \d+", 10)
    assert run.wait(60) == 0, run.stderr
    s = run.summary()
    assert s["restarts"] == {"monitor": 1}
    assert s["rewards_received"] == 4000
    new = {p["name"]: p["pid"] for p in s["processes"]}["monitor"]
    assert new != old and s["processes"][-1]["exit_code"] == 0
    assert not wait_gone(run.child_modules(), 10)


def test_past_max_restarts_the_death_fails_the_run(becca, tmp_path):
    path = write(tmp_path, "restart-limit", 10_000_000, 1, machines=False)
    run = becca(["launch", path, "--no-progress"])
    run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    _kill_monitor(run)
    line = run.wait_for_line(r"restarted 'monitor' as pid \d+", 10)
    pid = int(re.search(r"pid (\d+)", line)[1])
    run.wait_for_line(rf"monitor INFO ready on .*\(pid {pid}\)", 30)
    os.kill(pid, signal.SIGKILL)
    assert run.wait(30) == 1, run.stderr
    failure = run.wait_for_line(r"run failed", timeout_s=1)
    assert f"process 'monitor' (pid {pid}) killed by SIGKILL" in failure, failure
    assert "after 1 restart" in failure, failure


def test_a_machine_agent_restarts_its_process(becca, tmp_path):
    path = write(tmp_path, "restart-remote", 4000, 2, machines=True)
    b = becca(["launch", path, "--machine", "B", "--json"])
    a = becca(["launch", path, "--machine", "A", "--json", "--no-progress"])
    a.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    b.wait_for_line(r"monitor INFO ready on", timeout_s=5)
    _kill_monitor(b)
    b.wait_for_line(r"restarted 'monitor' as pid \d+", 10)
    assert a.wait(60) == 0, a.stderr
    assert b.wait(30) == 0, b.stderr
    assert b.summary()["restarts"] == {"monitor": 1}
    assert a.summary()["rewards_received"] == 4000
