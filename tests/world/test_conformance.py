"""One conformance check, applied to every registered task (dm_env test_utils / Gymnasium
test_envs style), through the checker users run too (`becca check TASK`, world_procs/check.py):
spec conformance, ranges, finiteness, no extra keys, the wire accepting what the task produces,
the declared interface being the world's, the same seed giving the same trajectory, and a
snapshot of the world's state, loaded into a fresh world, giving the same future."""

from __future__ import annotations

import numpy as np
import pytest

from world_procs.base import Task, TaskSpec
from world_procs.check import TaskCheckFailed, actions_for, check_snapshot, check_task, trajectory
from world_procs.registry import make, names, spec


def _check(name: str, seed: int) -> None:
    try:
        check_task(name, seed=seed)
    except ImportError as e:  # an optional dependency (MuJoCo, pymavlink) is not installed
        pytest.skip(f"task {name!r} needs a missing dependency: {e}")


@pytest.mark.parametrize("name", names(), ids=names())
def test_task_conforms(name):
    _check(name, seed=0)


@pytest.mark.parametrize("name", names(), ids=names())
def test_task_conforms_for_another_seed(name):
    _check(name, seed=12345)


def test_the_check_catches_a_broken_task():
    """The conformance check itself fails on a task that breaks the contract."""
    task = make("grid1d")

    class OutOfRange(type(task.preprocess)):
        def sensors(self, obs):
            return super().sensors(obs) * 2.0

    bad = Task("grid1d", task.world, OutOfRange(), task.reward)
    with pytest.raises(TaskCheckFailed, match=r"outside \[0, 1\]"):
        trajectory(bad, 0, actions_for(8, np.random.default_rng(0)), check=True)
    assert issubclass(TaskCheckFailed, AssertionError)


def test_a_task_module_not_registered_is_checked_by_its_entry_point():
    assert check_task("world_procs.lattice.grid2d:make_task") > 0


@pytest.mark.parametrize("name", names(), ids=names())
def test_every_registered_world_snapshots(name):
    """No registered world falls back to replaying a whole run when it is restarted."""
    try:
        task = make(name)
        world = task.world
    except ImportError as e:
        pytest.skip(f"task {name!r} needs a missing dependency: {e}")
    with task:
        world.reset(seed=0)
        assert world.state() is not None


def test_the_snapshot_check_catches_a_world_that_forgets_part_of_its_state():
    declared = spec("grid1d")

    class ForgetsItsGenerator(declared.world):  # type: ignore[misc, valid-type]
        def load_state(self, state):
            super().load_state({**state, "rng": np.random.default_rng(99).bit_generator.state})

    forgetful = TaskSpec("grid1d", ForgetsItsGenerator, declared.preprocess, declared.reward)
    actions = actions_for(8, np.random.default_rng(0), 200)
    assert check_snapshot(declared, 0, actions) == 100
    with pytest.raises(TaskCheckFailed, match="after a snapshot"):
        check_snapshot(forgetful, 0, actions)
