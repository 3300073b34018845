"""The README's "Add a world" walk-through works as written: the maze module passes the checks."""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

import pytest

from agent_proc.agents import make_agent
from world_procs.check import check_task
from world_procs.inprocess import oracle_policy, rollout, run_inprocess

README = Path(__file__).resolve().parents[2] / "README.md"


@pytest.fixture(scope="module")
def maze(tmp_path_factory):
    section = README.read_text().split("## Add a world", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    folder = tmp_path_factory.mktemp("readme")
    (folder / "readme_maze.py").write_text(code)
    sys.path.insert(0, str(folder))
    try:
        yield importlib.import_module("readme_maze")
    finally:
        sys.path.remove(str(folder))
        sys.modules.pop("readme_maze", None)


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
