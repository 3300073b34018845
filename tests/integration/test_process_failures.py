"""A process killed mid-run, and SIGINT or SIGTERM to the supervisor: the run stops, says why, leaks nothing."""

from __future__ import annotations

import os
import signal

import pytest
from becca_procs import ROLES, wait_gone

from recorder.reader import LogReader

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

LONG = ["run", "--agent", "random", "--steps", "200000", "--no-progress"]
"""A run far longer than any test waits for."""


def _running(becca):
    run = becca(LONG)
    run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    assert set(run.children) == set(ROLES), run.stderr
    assert run.proc.poll() is None
    return run


@pytest.mark.parametrize("victim", ["agent", "preprocess"])
def test_killed_process_fails_the_run_and_is_named(becca, victim):
    run = _running(becca)
    children = run.child_modules()
    os.kill(run.children[victim], signal.SIGKILL)
    code = run.wait(30)
    assert code == 1, run.stderr
    failure = run.wait_for_line(r"run failed", timeout_s=1)
    assert f"process {victim!r} (pid {run.children[victim]}) killed by SIGKILL" in failure, (
        run.stderr
    )
    left = wait_gone(children, 15)
    assert not left, f"children left running after the run failed: {left}\n{run.stderr}"
    assert run.stdout.strip() == ""  # no summary for a failed run


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_every_process(becca, sig):
    run = _running(becca)
    children = run.child_modules()
    run.proc.send_signal(sig)
    code = run.wait(30)
    assert code == 130, run.stderr
    assert "interrupted" in run.stderr
    left = wait_gone(children, 15)
    assert not left, f"children left running after {sig.name}: {left}\n{run.stderr}"


def test_a_killed_supervisor_leaves_no_run_behind(becca, tmp_path):
    log = tmp_path / "run.mcap"
    run = becca([*LONG, "--record", str(log)])
    run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    children = run.child_modules()
    assert len(children) == len(ROLES) + 1, run.stderr  # the loop and the recorder
    run.proc.kill()  # SIGKILL: the supervisor stops nothing itself
    run.wait(10)
    left = wait_gone(children, 15)
    assert not left, f"children left running after their supervisor was killed: {left}"
    steps = [m for m in LogReader(log).messages() if m.topic.endswith("/reward")]
    assert steps, "the recorder closed its log without the run's steps"  # flushed as on SIGTERM
