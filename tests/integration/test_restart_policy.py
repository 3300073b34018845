"""Restart policies: a killed process with `restart = "on-failure"` is started again by its
launcher (the supervisor, or the machine launcher of its machine) and the run completes; past
`max_restarts` its death fails the run, naming it.

Off the step path the restarted process is the monitor (`launch.monitor`). On the step path a
restarted preprocessing rejoins when the world re-sends its unanswered observation, and the run's
rewards stay those of a clean run; a restarted agent goes on from its last checkpoint.
"""

from __future__ import annotations

import os
import re
import signal
import textwrap

import pytest
from becca_procs import wait_gone

from runtime.zenoh_config import free_port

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


def test_a_machine_launcher_restarts_its_process(becca, tmp_path):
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


LOCKSTEP = """[run]
name = "{run}"
steps = {steps}
seed = 2

[process.world]
[process.preprocess]
restart = "on-failure"
backoff_s = 0.2
[process.reward]
[process.agent]
agent = "{agent}"
restart = "on-failure"
backoff_s = 0.2
{agent_args}
"""


def test_a_restarted_preprocess_rejoins_and_the_run_equals_a_clean_one(becca, tmp_path):
    def launch(run: str, kill: bool) -> dict:
        path = tmp_path / f"{run}.toml"
        path.write_text(LOCKSTEP.format(run=run, steps=3000, agent="random", agent_args=""))
        proc = becca(["launch", str(path), "--json", "--no-progress"])
        proc.wait_for_line(r"supervisor INFO first step", timeout_s=60)
        if kill:
            os.kill(proc.children["preprocess"], signal.SIGKILL)
            proc.wait_for_line(r"restarted 'preprocess' as pid \d+", 20)
        assert proc.wait(90) == 0, proc.stderr
        return proc.summary()

    killed = launch("rejoin-killed", kill=True)
    clean = launch("rejoin-clean", kill=False)
    assert killed["restarts"] == {"preprocess": 1}
    assert killed["rewards_received"] == 3000
    assert killed["reward_digest"] == clean["reward_digest"]


def test_a_restarted_agent_resumes_from_its_checkpoint(becca, tmp_path):
    ckpt = tmp_path / "agent.becca"
    path = tmp_path / "resume.toml"
    args = f'save_to = "{ckpt}"\nsave_every = 200'
    path.write_text(LOCKSTEP.format(run="resume", steps=4000, agent="becca", agent_args=args))
    proc = becca(["launch", str(path), "--json", "--no-progress"])
    proc.wait_for_line(r"saved checkpoint .* at step [1-9]", timeout_s=60)
    os.kill(proc.children["agent"], signal.SIGKILL)
    proc.wait_for_line(r"resumed from .*agent.becca at agent step [1-9]\d*", 30)
    proc.wait_for_line(r"joining the run at step \d+", 30)
    assert proc.wait(120) == 0, proc.stderr
    s = proc.summary()
    assert s["restarts"] == {"agent": 1}
    assert s["rewards_received"] == 4000
