"""A world process restarted with its journal comes back at the run's step, as its world declares.

resume: it loads its last snapshot and replays the commands after it, or replays them all from
the seed, so the observation it publishes again is the one its previous self published (and
the next ones are too); reset: it starts afresh from the seed at that step. The world process
runs here on a real Zenoh session on loopback.
"""

from __future__ import annotations

import numpy as np
import pytest

from runtime.journal import Journal
from runtime.node import Node
from runtime.zenoh_config import ZenohSettings
from schemas.messages import Command, Control, encode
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


def world_process(journal, task: str = "grid1d", snapshot_every: int = 3) -> WorldProcess:
    """A world process on a real Zenoh session, keeping `journal` (and snapshots beside it)."""
    cfg = WorldConfig(
        run="t",
        task=task,
        journal=journal,
        snapshot_every=snapshot_every,
        zenoh=ZenohSettings(listen=("tcp/127.0.0.1:0",), multicast=False),
    )
    t = make(task)
    node = Node("world", cfg, t.interface()).__enter__()
    return WorldProcess(node, cfg, t.world)


def come_back(journal, on_restart: str, monkeypatch) -> WorldProcess:
    monkeypatch.setattr(type(make("grid1d").world), "on_restart", on_restart)
    return world_process(journal)


def run_a_world_process(proc: WorldProcess, commands: list) -> None:
    """Starts `proc` as the supervisor would and applies `commands` as preprocessing sends them."""
    proc.on_control(
        Control(run="t", step=0, sender="supervisor", kind="start", seed=SEED, steps=STEPS)
    )
    for k, arrays in enumerate(commands):
        msg = Command(run="t", step=k, sender="preprocess", seq=k, arrays=arrays)
        proc.on_command(msg, encode(msg))


@pytest.fixture
def closing():
    procs: list[WorldProcess] = []
    yield procs
    for p in procs:
        p.close()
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


def commands_and_observations(task: str, n: int) -> tuple[list, list]:
    """n random commands of `task` and the observations obs(1..n) an uninterrupted world gives."""
    t = make(task)
    t.world.reset(seed=SEED)
    rng = np.random.default_rng(1)
    commands = [t.preprocess.command(rng.uniform(0, 1, t.preprocess.n_actions)) for _ in range(n)]
    return commands, [t.world.step(c) for c in commands]


def assert_same(obs, expected) -> None:
    assert obs.keys() == expected.keys()
    for name, arr in expected.items():
        np.testing.assert_array_equal(obs[name], arr)


def a_world_that_died(journal, closing, commands: list, task: str = "grid1d") -> None:
    """A world process that applied `commands` (journalling and snapshotting them) and stopped."""
    first = world_process(journal, task)
    closing.append(first)
    run_a_world_process(first, commands)
    first.close()


@pytest.mark.parametrize("task", ["grid1d", "arm1d"])
def test_resume_loads_the_last_snapshot_and_replays_only_what_came_after(
    tmp_path, closing, caplog, task
):
    pytest.importorskip("mujoco", reason="arm1d is a MuJoCo world")
    journal = tmp_path / "journal"
    commands, expected = commands_and_observations(task, 2 * APPLIED)
    a_world_that_died(journal, closing, commands[:APPLIED], task)  # snapshots after 3 and 6
    assert sorted(p.name for p in (tmp_path / "journal.snapshots").iterdir()) == [
        "000000000003.snapshot",
        "000000000006.snapshot",
    ]
    with caplog.at_level("INFO"):
        proc = world_process(journal, task)
    closing.append(proc)
    assert "came back at step 7 (replayed 1 commands after the snapshot at step 6" in caplog.text
    assert proc.step == APPLIED and proc.node.last_step == APPLIED - 1
    assert_same(proc.rejoin_obs, expected[APPLIED - 1])
    for k in range(APPLIED, 2 * APPLIED):  # and the future is the uninterrupted world's
        assert_same(proc.world.step(commands[k]), expected[k])


def test_a_torn_snapshot_is_ignored_for_the_one_before(tmp_path, closing, caplog):
    journal = tmp_path / "journal"
    commands, expected = commands_and_observations("grid1d", APPLIED)
    a_world_that_died(journal, closing, commands)
    newest = tmp_path / "journal.snapshots" / "000000000006.snapshot"
    newest.write_bytes(newest.read_bytes()[:-10])  # as a disk that lost the end of it would
    with caplog.at_level("INFO"):
        proc = world_process(journal)
    closing.append(proc)
    assert "ignored snapshot 000000000006.snapshot" in caplog.text
    assert "replayed 4 commands after the snapshot at step 3" in caplog.text
    assert_same(proc.rejoin_obs, expected[APPLIED - 1])


def test_with_snapshots_off_a_restart_replays_from_the_seed(tmp_path, closing, caplog):
    journal = tmp_path / "journal"
    commands, expected = commands_and_observations("grid1d", APPLIED)
    a_world_that_died(journal, closing, commands)
    with caplog.at_level("INFO"):
        proc = world_process(journal, snapshot_every=0)
    closing.append(proc)
    assert f"replayed {APPLIED} commands from seed {SEED}" in caplog.text
    assert_same(proc.rejoin_obs, expected[APPLIED - 1])


@pytest.mark.filterwarnings("ignore:Box observation")  # its unbounded velocities: binned anyway
def test_a_world_that_gives_no_state_comes_back_by_replay(tmp_path, closing, caplog):
    """InvertedPendulum's state is not known to the bridge: no snapshots, a replay instead."""
    pytest.importorskip("gymnasium", reason="a Gymnasium world")
    pytest.importorskip("mujoco", reason="a Gymnasium MuJoCo world")
    journal, task = tmp_path / "journal", "gym:InvertedPendulum-v5"
    commands, expected = commands_and_observations(task, APPLIED)
    first = world_process(journal, task)
    closing.append(first)
    with caplog.at_level("INFO"):
        run_a_world_process(first, commands)
    first.close()
    assert "gives no state: no snapshots" in caplog.text
    assert not (tmp_path / "journal.snapshots").exists()
    with caplog.at_level("INFO"):
        proc = world_process(journal, task)
    closing.append(proc)
    assert f"replayed {APPLIED} commands from seed {SEED}" in caplog.text
    assert_same(proc.rejoin_obs, expected[APPLIED - 1])
