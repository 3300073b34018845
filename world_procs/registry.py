"""Task registry: string ids mapped to lazy `module:function` entry points.

The registry never imports a world until it is made, so listing tasks costs nothing and a task
whose dependency (MuJoCo, pymavlink) is missing fails only when it is asked for.

`gym:<EnvId>` names any Gymnasium environment through `world_procs.gym_bridge`; gymnasium is
imported only when such an id is made or checked. The environments of `GYM_SUITE` are also
registered ids, so they are listed, conformance-tested and run by the suite.
"""

from __future__ import annotations

import difflib
import importlib
from typing import Any

from schemas.errors import BeccaError

from .base import Oracle, Task

__all__ = [
    "GYM_PREFIX",
    "GYM_SUITE",
    "HARDWARE_TASKS",
    "REALTIME_WORLD_MODULE",
    "TASKS",
    "TaskNotFound",
    "check",
    "make",
    "names",
    "oracle_for",
]

GYM_PREFIX = "gym:"
"""Task ids that start with this name a Gymnasium environment: `gym:<EnvId>`."""
GYM_SUITE = (
    "gym:FrozenLake-v1",
    "gym:Taxi-v4",
    "gym:CliffWalking-v1",
    "gym:CartPole-v1",
    "gym:MountainCar-v0",
)
"""The Gymnasium environments of the suite (issue 4), as the installed gymnasium 1.4 names them."""

TASKS: dict[str, str] = {
    "grid1d": "world_procs.grid1d:make_task",
    "grid1d_ms": "world_procs.grid1d_ms:make_task",
    "grid1d_noise": "world_procs.grid1d_noise:make_task",
    "grid2d": "world_procs.grid2d:make_task",
    "grid2d_dc": "world_procs.grid2d_dc:make_task",
    "image1d": "world_procs.image1d:make_task",
    "image2d": "world_procs.image2d:make_task",
    "arm1d": "world_procs.arm1d:make_task",
    "quad3d": "world_procs.quad3d:make_task",
    "arm3d": "world_procs.arm3d:make_task",
    "handeye": "world_procs.handeye:make_task",
    "visual_search": "world_procs.visual_search:make_task",
    **dict.fromkeys(GYM_SUITE, "world_procs.gym_bridge:make_gym_task"),
}

HARDWARE_TASKS: dict[str, str] = {
    "mavlink3d": "world_procs.mavlink3d:make_task",
}
"""Tasks whose world is a vehicle, stepped in real time: they need hardware (or `becca
vehicle-sim`), so `names()`, the suite and the conformance tests leave them out."""
REALTIME_WORLD_MODULE = "world_procs.realtime_node"
"""The world process of every hardware task (the lockstep one is `world_procs.world_node`)."""


def _entry(name: str) -> str | None:
    return TASKS.get(name) or HARDWARE_TASKS.get(name)


class TaskNotFound(BeccaError, KeyError):
    """No task is registered under the requested id."""

    def __str__(self) -> str:
        return str(self.args[0])


def names() -> list[str]:
    """The registered task ids, sorted."""
    return sorted(TASKS)


def make(name: str, **world_kwargs: Any) -> Task:
    """Builds the task registered as `name`, suggesting the closest id when it is unknown.

    A `gym:<EnvId>` id makes the Gymnasium environment `EnvId` through the bridge.
    `world_kwargs` go to the task's maker (a hardware world's vehicle and period).
    """
    if name.startswith(GYM_PREFIX):
        from .gym_bridge import make_gym_task

        return make_gym_task(name[len(GYM_PREFIX) :])
    entry = _entry(name)
    if entry is None:
        known = [*TASKS, *HARDWARE_TASKS]
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise TaskNotFound(f"no task {name!r}{hint} (known: {', '.join(sorted(known))})")
    module, func = entry.split(":")
    return getattr(importlib.import_module(module), func)(**world_kwargs)


def check(name: str) -> None:
    """Raises `TaskNotFound` (with a suggestion) unless `name` is a task `make` can build.

    For a `gym:` id this checks Gymnasium's registry only; it does not make the environment.
    """
    if name.startswith(GYM_PREFIX):
        from .gym_bridge import check_env_id

        check_env_id(name[len(GYM_PREFIX) :])
    elif _entry(name) is None:
        close = difflib.get_close_matches(name, [*TASKS, *HARDWARE_TASKS], n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise TaskNotFound(f"no task {name!r}{hint} (known: {', '.join(names())})")


def oracle_for(name: str, task: Task | None = None) -> Oracle | None:
    """The rule-knowing policy of task `name`, or None if it has none.

    Args:
        name: Registered task id.
        task: The task already made for `name` (made afresh when omitted).
    """
    return (make(name) if task is None else task).oracle
