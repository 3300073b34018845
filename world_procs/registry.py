"""Task registry: string ids mapped to lazy `module:make_task` entry points.

The registry never imports a task module until the task is asked for, so listing tasks costs
nothing and a task whose dependency (MuJoCo, pymavlink) is missing fails only when it is made.
Each entry names a task module's `make_task`, a `TaskSpec`: `spec(name)` is the declaration,
`interface(name)` the run's interface (no world is made), `make(name)` a `Task` whose parts are
made on first use.

`gym:[MODULE:]EnvId[(KEY=VALUE, ...)]` names any Gymnasium environment through
`world_procs.gym` (`task_id`); gymnasium is imported only when such an id is made or checked. The environments of `GYM_SUITE` are also registered
ids, so they are listed, conformance-tested and run by the suite.
"""

from __future__ import annotations

import difflib
import importlib
from dataclasses import dataclass
from typing import Any

from schemas.interface import Interface

from .base import Oracle, Task, TaskNotFound, TaskSpec

__all__ = [
    "GYM_PREFIX",
    "GYM_SUITE",
    "HARDWARE_TASKS",
    "LATTICE_TASKS",
    "TASKS",
    "TaskNotFound",
    "Tasks",
    "canonical",
    "check",
    "interface",
    "make",
    "names",
    "oracle_for",
    "spec",
    "VEHICLE_WORLD_MODULE",
]

GYM_PREFIX = "gym:"
"""Task ids that start with this name a Gymnasium environment: `gym:<EnvId>`."""
GYM_SUITE = (
    "gym:FrozenLake-v1",
    "gym:Taxi-v4",
    "gym:CliffWalking-v1",
    "gym:CartPole-v1",
    "gym:MountainCar-v0",
    "gym:Acrobot-v1",
    "gym:FrozenLake8x8-v1",
    "gym:CliffWalkingSlippery-v1",
    "gym:Blackjack-v1",
    "gym:Pendulum-v1",
    "gym:MountainCarContinuous-v0",
)
"""The Gymnasium environments of the suite (issues 4 and 23), as the installed gymnasium 1.4
names them: each has an oracle (`world_procs/gym/oracles.py`), so each has a normalised score."""

LATTICE_TASKS = (
    "grid1d",
    "grid1d_ms",
    "grid1d_noise",
    "grid1d_cont",
    "grid2d",
    "grid2d_dc",
    "grid2d_cont",
    "image1d",
    "image2d",
)
"""The paper's lattice worlds: task `NAME` is `world_procs/lattice/NAME.py`'s `make_task`."""

TASKS: dict[str, str] = {
    **{name: f"world_procs.lattice.{name}:make_task" for name in LATTICE_TASKS},
    "cue": "world_procs.recall.cue:make_task",
    "arm1d": "world_procs.mujoco.arm1d:make_task",
    "arm3d": "world_procs.mujoco.arm3d:make_task",
    "handeye": "world_procs.mujoco.handeye:make_task",
    "visual_search": "world_procs.mujoco.visual_search:make_task",
    "quad3d": "world_procs.vehicle.quad3d:make_task",
    **dict.fromkeys(GYM_SUITE, "world_procs.gym:gym_task_spec"),
}
"""Every task a run, the suite and the conformance checks take, id → `module:make_task`."""

HARDWARE_TASKS: dict[str, str] = {
    "mavlink3d": "world_procs.vehicle.mavlink3d:make_task",
}
"""Tasks whose world is a vehicle, stepped in real time: they need hardware (or `becca
vehicle-sim`), so `names()`, the suite and the conformance tests leave them out."""
VEHICLE_WORLD_MODULE = "world_procs.nodes.vehicle_world"
"""The world process of every hardware task (the lockstep one is `world_procs.nodes.world`)."""


def _entry(name: str) -> str | None:
    return TASKS.get(name) or HARDWARE_TASKS.get(name)


def _not_found(name: str) -> TaskNotFound:
    known = [*TASKS, *HARDWARE_TASKS]
    close = difflib.get_close_matches(name, known, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return TaskNotFound(f"no task {name!r}{hint} (known: {', '.join(sorted(known))})")


def canonical(name: str) -> str:
    """The id as every summary spells it: a `gym:` id with its arguments sorted, else `name`.

    Raises:
        BadEnvArg: A `gym:` id whose arguments cannot be read.
    """
    if name.startswith(GYM_PREFIX):
        from .gym import parse_task

        return parse_task(name).task
    return name


def names() -> list[str]:
    """The registered task ids, sorted."""
    return sorted(TASKS)


def spec(name: str) -> TaskSpec:
    """The declaration of the task registered as `name`; nothing of the task is made.

    A `gym:<EnvId>` id gives the Gymnasium environment `EnvId`'s declaration through the bridge,
    and a `module:make_task` entry point the declaration it names (a task not registered yet,
    as `becca check` takes it).

    Raises:
        TaskNotFound: No task is registered as `name` (the message suggests the closest id).
        TypeError: The entry point names something that is not a `TaskSpec`.
        ImportError: Its module cannot be imported.
    """
    if name.startswith(GYM_PREFIX):
        from .gym import gym_task_spec

        return gym_task_spec(name)
    entry = name if ":" in name else _entry(name)
    if entry is None:
        raise _not_found(name)
    module, _, attr = entry.partition(":")
    declared = getattr(importlib.import_module(module), attr)
    if not isinstance(declared, TaskSpec):
        named = entry if entry == name else f"task {name!r}: {entry}"
        raise TypeError(f"{named} is a {type(declared).__name__}, not a TaskSpec")
    return declared


def make(name: str, **world_kwargs: Any) -> Task:
    """The task registered as `name`, its parts made on first use.

    `world_kwargs` go to the task's world (a hardware world's vehicle and period).

    Raises:
        TaskNotFound: No task is registered as `name` (the message suggests the closest id).
    """
    return spec(name)(**world_kwargs)


def interface(name: str) -> Interface:
    """The interface of a run on task `name`, from its declaration: no world is made."""
    return spec(name).interface()


def check(name: str) -> None:
    """Raises `TaskNotFound` (with a suggestion) unless `name` is a task `make` can build.

    For a `gym:` id this checks Gymnasium's registry only; it does not make the environment.
    """
    if name.startswith(GYM_PREFIX):
        from .gym import check_gym_task

        check_gym_task(name)
    elif _entry(name) is None:
        raise _not_found(name)


def oracle_for(name: str, task: Task | None = None) -> Oracle | None:
    """The rule-knowing policy of task `name`, or None if it has none.

    Args:
        name: Registered task id.
        task: The task already made for `name` (made afresh when omitted).
    """
    return (make(name) if task is None else task).oracle


@dataclass
class Tasks:
    """List the registered tasks (`becca tasks`): paper worlds, robots, gym:<EnvId> bridges."""

    def main(self) -> int:
        """Prints one task id a line, the hardware tasks last; returns the exit code."""
        print("\n".join(names() + [f"{t} (hardware: --vehicle)" for t in HARDWARE_TASKS]))
        return 0
