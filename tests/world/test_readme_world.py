"""The README's "Add a world" walk-through works as written: the third-party Gymnasium module
runs by its id in-process and over the bus, and the maze module passes the checks."""

from __future__ import annotations

import importlib
import json
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from mujoco_runs import BECCA, ROOT

from agent_proc.agents import make_agent
from launch.bench.suite import reward_digest
from recorder.reader import info
from world_procs.check import check_task
from world_procs.inprocess import oracle_policy, rollout, run_inprocess
from world_procs.registry import make

README = Path(__file__).resolve().parents[2] / "README.md"
CORRIDOR = "gym:mycorridor:MyCorridor-v0(length=10)"
"""The README's third-party environment, with an argument, as its commands name it."""


def _readme_module(heading: str, folder: Path, name: str) -> Path:
    """Writes the first Python block under `heading` of the README's "Add a world" as NAME.py."""
    section = README.read_text().split("## Add a world", 1)[1].split(heading, 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    (folder / f"{name}.py").write_text(code)
    return folder


@pytest.fixture(scope="module")
def corridor(tmp_path_factory):
    folder = _readme_module(
        "### A Gymnasium environment", tmp_path_factory.mktemp("gym"), "mycorridor"
    )
    sys.path.insert(0, str(folder))
    try:
        yield folder
    finally:
        sys.path.remove(str(folder))
        sys.modules.pop("mycorridor", None)


@pytest.fixture(scope="module")
def maze(tmp_path_factory):
    folder = _readme_module(
        "### A world of its own", tmp_path_factory.mktemp("readme"), "readme_maze"
    )
    sys.path.insert(0, str(folder))
    try:
        yield importlib.import_module("readme_maze")
    finally:
        sys.path.remove(str(folder))
        sys.modules.pop("readme_maze", None)


def test_the_corridor_passes_the_checks_and_its_note_is_dropped(corridor, caplog):
    with caplog.at_level(logging.INFO, logger="world_procs.gym.spaces"):
        assert check_task(CORRIDOR) > 0
    assert any("note (Text)" in r.getMessage() for r in caplog.records)
    iface = make(CORRIDOR).interface()
    assert iface.n_sensors == 10 + 1 and iface.n_actions == 3


@pytest.mark.slow
def test_the_corridor_runs_over_the_bus_by_its_id_with_the_in_process_digest(corridor, tmp_path):
    """Its log says how to repeat it: the summary and the recording name the task, arguments
    and all."""
    log = tmp_path / "run.mcap"
    r = subprocess.run(
        [*BECCA, "run", "gym:mycorridor:MyCorridor-v0", "--env-arg", "length=10"]
        + ["--agent", "random", "--steps", "300", "--json", "--no-progress", "--quiet"]
        + ["--record", str(log)],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        env={**os.environ, "PYTHONPATH": str(corridor), "PYTHONWARNINGS": "ignore"},
    )
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["task"] == CORRIDOR
    assert info(log)["metadata"]["becca.recording"]["task"] == CORRIDOR
    with make(CORRIDOR) as task:
        task.world  # noqa: B018 - made first, as the suite's reference run does
        rewards = rollout(task, 300, 0, agent=make_agent("random", task.interface(), seed=0))
    assert summary["reward_digest"] == reward_digest(rewards)


def test_the_maze_passes_the_conformance_checks(maze):
    assert check_task("readme_maze:make_task") > 0


def test_the_maze_oracle_beats_chance_as_the_readme_says(maze):
    task = maze.make_task()
    oracle = rollout(task, 2000, 0, act=oracle_policy(task.oracle)).mean()
    task = maze.make_task()
    chance = run_inprocess(task, make_agent("random", task.interface(), seed=0), 2000, 0).mean()
    assert round(oracle, 2) == 0.74 and round(chance, 2) == 0.03


def test_the_maze_never_enters_a_wall(maze):
    task = maze.make_task()
    seen = set()
    rollout(
        task,
        3000,
        1,
        agent=make_agent("random", task.interface(), seed=1),
        on_step=lambda s: seen.add(tuple(s.obs["position"].tolist())),
    )
    assert seen and not seen & maze.WALLS
    assert len(seen) == 16 - len(maze.WALLS)
