"""Processes killed with SIGKILL mid-run come back where their previous selves stopped.

A restarted world replays its journal of commands from the seed and a restarted reward
calculator rebuilds its ledger, so a run that loses both still has the rewards, digest and score
of a clean run, and the recorder, which outlives them, holds one message of every step on every
lockstep stream. A restarted agent goes on from its checkpoint and its new actions are recorded
(its sequence numbers start again at 0), and so is its predecessor's last one, which it hands to
the recorder. A restarted recorder keeps its first file and writes the rest of the run beside
it.
"""

from __future__ import annotations

import collections
import os
import re
import signal
import time
from pathlib import Path

import pytest
from test_becca_run import reference

from recorder.envelope import peek
from recorder.reader import LogReader, info
from schemas.keys import LOCKSTEP

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

SEED = 2
RESTARTABLE = 'restart = "on-failure"\nbackoff_s = 0.2\n'


def launch_file(tmp_path: Path, run: str, steps: int, log: Path, agent: str) -> str:
    """A lockstep run where every process (and a recorder) is restarted when it dies."""
    text = (
        f'[run]\nname = "{run}"\nsteps = {steps}\nseed = {SEED}\n\n'
        f"[process.world]\n{RESTARTABLE}[process.preprocess]\n{RESTARTABLE}"
        f"[process.reward]\n{RESTARTABLE}[process.agent]\n{RESTARTABLE}{agent}\n"
        f'[process.recorder]\nmodule = "recorder.node"\nout = "{log}"\n{RESTARTABLE}'
    )
    path = tmp_path / f"{run}.toml"
    path.write_text(text)
    return str(path)


def steps_by_topic(path: Path) -> dict[str, list[int]]:
    """Topic → the step of every message recorded on it, in file order."""
    out: dict[str, list[int]] = {}
    for m in LogReader(path).messages():
        env = peek(m.data)
        if env is not None:
            out.setdefault(m.topic, []).append(env.step)
    return out


def kill(proc, name: str) -> int:
    pid = proc.children[name]
    os.kill(pid, signal.SIGKILL)
    return pid


def test_a_killed_world_and_reward_come_back_and_the_run_equals_a_clean_one(becca, tmp_path):
    steps, log = 6000, tmp_path / "run.mcap"
    path = launch_file(tmp_path, "back-world", steps, log, 'agent = "random"')
    run = becca(["launch", path, "--json", "--no-progress"])
    run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    time.sleep(0.5)
    kill(run, "world")
    back = run.wait_for_line(r"world INFO came back at step \d+ \(replayed \d+ commands", 30)
    at = int(re.search(r"at step (\d+)", back)[1])
    assert 0 < at < steps, back
    pid = re.search(r"pid (\d+)", run.wait_for_line(r"restarted 'world' as pid \d+", 10))[1]
    run.wait_for_line(rf"world INFO ready on .*\(pid {pid}\)", 10)
    time.sleep(0.5)  # one fault at a time: the new world settles on the bus first
    kill(run, "reward")
    rebuilt = run.wait_for_line(
        r"reward INFO rebuilt the ledger from .*: \d+ rewards up to step \d+", 30
    )
    booked = int(re.search(r"up to step (\d+)", rebuilt)[1])
    assert run.wait(90) == 0, run.stderr
    s = run.summary()
    assert s["restarts"] == {"world": 1, "reward": 1}
    assert s["rewards_received"] == steps
    digest, score = reference(steps, SEED)
    assert s["reward_digest"] == digest
    assert s["score"] == pytest.approx(score)

    i = info(log)
    assert i["complete"] and not i["bad_chunks"], i
    recorded = steps_by_topic(log)
    for stream in LOCKSTEP:
        got = collections.Counter(recorded[f"becca/back-world/{stream}"])
        assert sorted(got) == list(range(steps)), (stream, len(got))
        # twice only where the world died (the new world's obs(at), and the answers to it) and
        # the reward its calculator had booked when killed: sent maybe to the recorder alone,
        # it is sent again when the loop re-sends that step's obs
        again = {k for k, n in got.items() if n > 1}
        assert again <= ({at, booked} if stream == "reward/reward" else {at}), (stream, again)


def test_a_killed_agent_resumes_and_every_action_is_recorded(becca, tmp_path):
    steps, log, ckpt = 3000, tmp_path / "run.mcap", tmp_path / "agent.becca"
    agent = f'agent = "becca"\nsave_to = "{ckpt}"\nsave_every = 200'
    run = becca(["launch", launch_file(tmp_path, "back-agent", steps, log, agent), "--json"])
    run.wait_for_line(r"saved checkpoint .* at step [1-9]", timeout_s=60)
    kill(run, "agent")
    joined = int(run.wait_for_line(r"agent INFO joining the run at step \d+", 30).split()[-1])
    assert run.wait(90) == 0, run.stderr
    assert run.summary()["restarts"] == {"agent": 1}
    actions = collections.Counter(steps_by_topic(log)["becca/back-agent/agent/action"])
    # the killed agent's last action may have reached preprocessing (so the run went on) but not
    # the recorder, on its own link, before the SIGKILL: the new agent hands it over
    assert sorted(actions) == list(range(steps))
    # the new agent's actions, numbered from 0 again, are not taken for re-sends; a step has two
    # only where the killed agent's last action reached no one and the new one acted on it too
    again = {k for k, n in actions.items() if n > 1}
    assert again <= {joined} and max(actions.values()) <= 2, again


def test_a_restarted_recorder_keeps_its_file_and_records_the_rest(becca, tmp_path):
    log = tmp_path / "run.mcap"
    run = becca(["launch", launch_file(tmp_path, "back-rec", 10_000_000, log, 'agent = "random"')])
    run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    time.sleep(1.0)
    kill(run, "recorder")
    pid = re.search(r"pid (\d+)", run.wait_for_line(r"restarted 'recorder' as pid \d+", 10))[1]
    run.wait_for_line(rf"recorder INFO ready on .*\(pid {pid}\)", 30)
    time.sleep(1.0)  # the run goes on, and the new recorder records it
    run.proc.send_signal(signal.SIGINT)
    assert run.wait(30) == 130, run.stderr
    first = steps_by_topic(log)["becca/back-rec/reward/reward"]
    rest = steps_by_topic(tmp_path / "run_r1.mcap")["becca/back-rec/reward/reward"]
    assert first and first == list(range(len(first)))  # the killed file, as far as it goes
    assert len(rest) > 10 and rest == list(range(rest[0], rest[0] + len(rest)))
    assert rest[0] > first[-1]
    assert info(tmp_path / "run_r1.mcap")["complete"]
