"""Nothing is lost through restarts: each process of a recorded run is killed 10 times while
another process loads every CPU, and every lockstep stream in the log still has every step.

Two things make that so. A process that comes back sends nothing until every process of the run
is on the bus (`runtime.gate`), so the recorder has matched its first message; and it first
sends again the last message its predecessor kept in the state folder (`runtime.lastsent`),
which the SIGKILL may have left with the loop's next process and not with the recorder.

The second test stops the recorder (SIGSTOP) while the agent comes back: the new agent cannot
meet it until it runs again, and the loop, on one Zenoh thread per process, must neither lose
what the recorder has not taken nor stall on a full send queue. The world keeps within its
window of the recorder's progress, the new agent holds its first messages until it has matched
the recorder, and the log has every step. (`tests/runtime/test_gate.py` shows the gate alone:
without it a subscriber that comes late misses what was sent before.)
"""

from __future__ import annotations

import collections
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from becca_procs import BeccaProcess
from test_restart_state import steps_by_topic

from recorder.reader import info
from schemas.keys import LOCKSTEP

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

KILLS = 10
"""Times each process of the loop is killed."""
LOOP = ("world", "preprocess", "reward", "agent")
HOG = "import os\nfor _ in range(os.cpu_count() - 1):\n    if os.fork() == 0:\n        break\nwhile True:\n    pass\n"
"""One process that keeps every CPU busy (it forks one spinner per CPU)."""


def launch_file(tmp_path: Path, run_id: str, log: Path, restart: str, world: str = "") -> str:
    """A lockstep run (random agent) whose loop processes have the restart policy `restart`."""
    path = tmp_path / f"{run_id}.toml"
    path.write_text(
        f'[run]\nname = "{run_id}"\nsteps = 100000000\nseed = 3\n\n'
        f"[process.world]\n{restart}{world}"
        f"[process.preprocess]\n{restart}[process.reward]\n{restart}"
        f'[process.agent]\n{restart}agent = "random"\nsave_to = "{tmp_path / "agent.becca"}"\n'
        f'[process.recorder]\nmodule = "recorder.node"\nout = "{log}"\n'
    )
    return str(path)


def wait_count(run: BeccaProcess, pattern: str, n: int, timeout_s: float = 60.0) -> re.Match:
    """Waits until `pattern` has matched `n` lines of the run's stderr; returns the n-th match."""
    deadline = time.monotonic() + timeout_s
    while True:
        found = list(re.finditer(pattern, run.stderr))
        if len(found) >= n:
            return found[n - 1]
        if time.monotonic() > deadline or run.proc.poll() is not None:
            pytest.fail(f"{pattern!r} matched {len(found)} times, not {n}; stderr:\n{run.stderr}")
        time.sleep(0.05)


def assert_every_step_recorded(log: Path, run_id: str) -> int:
    """Every lockstep stream of the log has every step up to its last; returns the last step."""
    assert info(log)["complete"], info(log)
    recorded = steps_by_topic(log)
    last = {}
    for stream in LOCKSTEP:
        got = set(recorded[f"becca/{run_id}/{stream}"])
        last[stream] = max(got)
        missing = sorted(set(range(last[stream] + 1)) - got)
        assert not missing, (stream, missing[:20], len(missing))
    assert max(last.values()) - min(last.values()) <= 1, last  # the run stopped mid-step
    return min(last.values())


def test_every_process_killed_ten_times_under_load_and_the_log_has_every_step(becca, tmp_path):
    log, run_id = tmp_path / "run.mcap", "ten-restarts"
    restart = f'restart = "on-failure"\nmax_restarts = {KILLS}\nbackoff_s = 0.05\n'
    path = launch_file(tmp_path, run_id, log, restart, "step_timeout_s = 60\n")
    hog = subprocess.Popen([sys.executable, "-c", HOG], start_new_session=True)
    try:
        run = becca(["launch", path, "--no-progress"])
        run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
        t0 = time.monotonic()
        for n in range(1, KILLS + 1):
            for name in LOOP:
                time.sleep(0.3)  # the run goes on a little between two faults
                os.kill(run.children[name], signal.SIGKILL)
                pid = wait_count(run, rf"restarted '{name}' as pid (\d+)", n)[1]
                run.wait_for_line(rf"{name} INFO ready on .*\(pid {pid}\)", 60)
        took = time.monotonic() - t0
        time.sleep(1.0)
        run.proc.send_signal(signal.SIGINT)
        assert run.wait(60) == 130, run.stderr
    finally:
        os.killpg(hog.pid, signal.SIGKILL)
        hog.wait()
    restarts = collections.Counter(
        m[1] for m in re.finditer(r"restarted '(\w+)' as pid", run.stderr)
    )
    assert restarts == {name: KILLS for name in LOOP}
    last = assert_every_step_recorded(log, run_id)
    print(
        f"\n{KILLS * len(LOOP)} kills and restarts under load in {took:.0f} s; every step of"
        f" every lockstep stream recorded, up to step {last}"
    )


def test_a_process_that_comes_back_sends_nothing_until_the_recorder_has_matched_it(becca, tmp_path):
    log, run_id = tmp_path / "run.mcap", "stopped-recorder"
    restart = 'restart = "on-failure"\nbackoff_s = 0.05\n'
    run = becca(["launch", launch_file(tmp_path, run_id, log, restart), "--no-progress"])
    run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    time.sleep(0.5)
    recorder = run.children["recorder"]
    os.kill(recorder, signal.SIGSTOP)  # its token stays (the lease is 10 s); it meets no one new
    try:
        os.kill(run.children["agent"], signal.SIGKILL)
        pid = wait_count(run, r"restarted 'agent' as pid (\d+)", 1)[1]
        run.wait_for_line(rf"agent INFO ready on .*\(pid {pid}\)", 60)
        time.sleep(1.5)  # the loop stops within the window; the new agent has not met the recorder
    finally:
        os.kill(recorder, signal.SIGCONT)
    run.wait_for_line(r"agent INFO the run's processes are all on the bus", 10)
    time.sleep(1.0)
    run.proc.send_signal(signal.SIGINT)
    assert run.wait(60) == 130, run.stderr
    assert_every_step_recorded(log, run_id)
