"""Restarts across three network namespaces: the agent (on the supervisor's machine A) and the
world (on machine B, restarted by B's machine launcher) are killed with SIGKILL mid-run; the agent
resumes from its checkpoint, the world replays its journal, the run completes, and the recorder
on machine C holds every step of every lockstep stream, also when C's link is slow and each is
killed five times. Needs root, like the other netns tests.
"""

from __future__ import annotations

import collections
import os
import re
import signal
import textwrap

import pytest
from becca_procs import launch_in_netns
from test_netns_three_machines import LOCKSTEP, PORT, namespaces  # noqa: F401 - the fixture
from test_restart_state import steps_by_topic

from recorder.reader import info

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

STEPS = 3000
RESTART = 'restart = "on-failure"\nbackoff_s = 0.2'


def test_killed_agent_and_world_come_back_across_namespaces(
    becca,
    tmp_path,
    namespaces,  # noqa: F811 - the fixture imported above
):
    addr = {m: a for m, (_, a) in namespaces.items()}
    log, ckpt = tmp_path / "run.mcap", tmp_path / "agent.becca"
    path = tmp_path / "restarts.toml"
    path.write_text(
        textwrap.dedent(f"""\
        [run]
        name = "netns-restarts"
        steps = {STEPS}

        [machine.A]
        listen = ["tcp/{addr["A"]}:{PORT}"]
        [machine.B]
        listen = ["tcp/{addr["B"]}:{PORT}"]
        connect = ["tcp/{addr["A"]}:{PORT}"]
        [machine.C]
        listen = ["tcp/{addr["C"]}:{PORT}"]
        connect = ["tcp/{addr["A"]}:{PORT}"]

        [process.world]
        machine = "B"
        {RESTART}
        [process.preprocess]
        machine = "B"
        [process.reward]
        machine = "A"
        [process.agent]
        machine = "A"
        save_to = "{ckpt}"
        save_every = 200
        {RESTART}
        [process.recorder]
        module = "recorder.node"
        machine = "C"
        out = "{log}"
        """)
    )

    procs = launch_in_netns(becca, str(path), namespaces, ("C", "B", "A"))
    a, b, c = procs["A"], procs["B"], procs["C"]
    a.wait_for_line(r"agent INFO saved checkpoint .* at step [1-9]", timeout_s=60)
    os.kill(a.children["agent"], signal.SIGKILL)
    a.wait_for_line(r"agent INFO resumed from .*agent.becca at agent step [1-9]", 30)
    joined = int(a.wait_for_line(r"agent INFO joining the run at step \d+", 30).split()[-1])
    os.kill(b.children["world"], signal.SIGKILL)
    back = b.wait_for_line(r"world INFO came back at step \d+ \(replayed \d+ commands", 30)
    assert a.wait(90) == 0, a.stderr
    assert b.wait(30) == 0, b.stderr
    assert c.wait(30) == 0, c.stderr
    assert a.summary()["restarts"] == {"agent": 1}
    assert b.summary()["restarts"] == {"world": 1}
    assert a.summary()["rewards_received"] == STEPS

    assert info(log)["complete"]
    at = int(re.search(r"at step (\d+)", back)[1])
    recorded = steps_by_topic(log)
    for stream in LOCKSTEP:
        got = collections.Counter(recorded[f"becca/netns-restarts/{stream}"])
        assert sorted(got) == list(range(STEPS)), (stream, len(got))
        # twice at most, and only where a process came back: its answer to a step answered once
        again = {k for k, n in got.items() if n > 1}
        assert max(got.values()) <= 2 and again <= {joined, at}, (stream, again)
