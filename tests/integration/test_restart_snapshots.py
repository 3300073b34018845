"""A world killed with SIGKILL comes back from its last good snapshot, not from step 0.

The world keeps its journal where the test can reach it (`journal = ...`) and snapshots every
`EVERY` steps. Killed mid-run, the test tears its newest snapshot before the launcher starts it
again: the new world logs that it ignored that one, loads the one before, replays only the
commands journalled after it, and the run's reward digest and score are those of a clean run.
"""

from __future__ import annotations

import os
import re
import signal
import time
from pathlib import Path

import pytest
from becca_procs import wait_gone
from test_becca_run import reference

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

SEED, STEPS, EVERY = 3, 3000, 100
BACKOFF_S = 1.0
"""The launcher's wait before it starts the killed world again: time to tear its snapshot."""


def snapshots(folder: Path) -> list[Path]:
    return sorted(folder.glob("*.snapshot")) if folder.is_dir() else []


def test_a_killed_world_comes_back_from_its_last_good_snapshot(becca, tmp_path):
    journal = tmp_path / "world.journal"
    folder = tmp_path / "world.journal.snapshots"
    path = tmp_path / "snap.toml"
    path.write_text(
        f'[run]\nname = "snap"\nsteps = {STEPS}\nseed = {SEED}\n\n'
        f'[process.world]\nrestart = "on-failure"\nbackoff_s = {BACKOFF_S}\n'
        f'journal = "{journal}"\nsnapshot_every = {EVERY}\n'
        '[process.preprocess]\n[process.reward]\n[process.agent]\nagent = "random"\n'
    )
    run = becca(["launch", str(path), "--json", "--no-progress"])
    run.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    deadline = time.monotonic() + 30
    while len(snapshots(folder)) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    pid = run.children["world"]
    os.kill(pid, signal.SIGKILL)
    assert not wait_gone({pid: "world_procs.nodes.world"}, 5)
    newest = snapshots(folder)[-1]
    torn_at = int(newest.stem)
    newest.write_bytes(newest.read_bytes()[:20])  # what a disk that lost its end would hold
    run.wait_for_line(rf"world WARNING ignored snapshot {newest.name}", 30)
    back = run.wait_for_line(r"world INFO came back at step \d+ \(replayed \d+ commands", 10)
    at, replayed, loaded = (
        int(v) for v in re.search(r"(\d+) \(replayed (\d+) .* (\d+),", back).groups()
    )
    assert loaded == torn_at - EVERY, back
    assert at == loaded + replayed and replayed < 3 * EVERY and 0 < at < STEPS, back
    assert run.wait(90) == 0, run.stderr
    s = run.summary()
    assert s["restarts"] == {"world": 1}
    digest, score = reference(STEPS, SEED)
    assert s["reward_digest"] == digest
    assert s["score"] == pytest.approx(score)
