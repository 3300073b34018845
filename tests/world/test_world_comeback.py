"""A world process restarted with its journal comes back at the run's step, as its world declares.

resume: the commands are replayed from the seed, so the observation it publishes again is the
one its previous self published; reset: it starts afresh from the seed at that step. The world
process runs here on a real Zenoh session on loopback.
"""

from __future__ import annotations

import numpy as np
import pytest

from runtime.journal import Journal
from runtime.node import Node
from runtime.zenoh_config import ZenohSettings
from schemas.messages import Command, encode
from world_procs.nodes.world import WorldConfig, WorldProcess
from world_procs.registry import make

SEED, STEPS, APPLIED = 4, 50, 7


def journal_of_a_run(path, task: str = "grid1d") -> np.ndarray:
    """Journals a start and APPLIED commands like a world process does; returns obs(APPLIED)."""
    t = make(task)
    obs = t.world.reset(seed=SEED)
    rng = np.random.default_rng(0)
    with Journal(path) as j:
        j.append({"start": SEED, "steps": STEPS, "step": 0})
        for k in range(APPLIED):
            arrays = t.preprocess.command(rng.uniform(0, 1, t.preprocess.n_actions))
            msg = Command(run="t", step=k, sender="preprocess", seq=k, arrays=arrays)
            j.append({"command": encode(msg)})
            obs = t.world.step(arrays)
    return obs


def come_back(journal, on_restart: str, monkeypatch) -> WorldProcess:
    cfg = WorldConfig(
        run="t", journal=journal, zenoh=ZenohSettings(listen=("tcp/127.0.0.1:0",), multicast=False)
    )
    task = make("grid1d")
    monkeypatch.setattr(type(task.world), "on_restart", on_restart)
    node = Node("world", cfg, task.interface()).__enter__()
    return WorldProcess(node, cfg, task.world)


@pytest.fixture
def closing():
    procs: list[WorldProcess] = []
    yield procs
    for p in procs:
        p.node.close()


def test_resume_replays_the_commands_and_publishes_the_same_observation(
    tmp_path, monkeypatch, closing
):
    journal = tmp_path / "world.journal"
    expected = journal_of_a_run(journal)
    fresh = make("grid1d").world.reset(seed=SEED)
    assert any(not np.array_equal(expected[n], fresh[n]) for n in fresh)  # the commands moved it
    proc = come_back(journal, "resume", monkeypatch)
    closing.append(proc)
    assert proc.step == APPLIED and proc.steps == STEPS and proc.node.last_step == APPLIED - 1
    assert proc.rejoin_obs is not None
    for name, arr in expected.items():
        np.testing.assert_array_equal(proc.rejoin_obs[name], arr)


def test_reset_starts_from_the_seed_at_the_runs_step_and_journals_that(
    tmp_path, monkeypatch, closing
):
    journal = tmp_path / "world.journal"
    journal_of_a_run(journal)
    proc = come_back(journal, "reset", monkeypatch)
    closing.append(proc)
    assert proc.step == APPLIED
    fresh = make("grid1d").world.reset(seed=SEED)
    for name, arr in fresh.items():
        np.testing.assert_array_equal(proc.rejoin_obs[name], arr)
    closing.pop().node.close()
    again = come_back(journal, "reset", monkeypatch)  # restarted once more, no command
    closing.append(again)
    assert again.step == APPLIED


def test_a_world_that_died_before_the_start_waits_for_it(tmp_path, monkeypatch, closing):
    proc = come_back(tmp_path / "world.journal", "resume", monkeypatch)
    closing.append(proc)
    assert proc.step is None and proc.rejoin_obs is None
