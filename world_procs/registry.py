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

from schemas.errors import BeccaError

from .base import Oracle, Task

__all__ = [
    "GYM_PREFIX",
    "GYM_SUITE",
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
    **dict.fromkeys(GYM_SUITE, "world_procs.gym_bridge:make_gym_task"),
}


class TaskNotFound(BeccaError, KeyError):
    """No task is registered under the requested id."""

    def __str__(self) -> str:
        return str(self.args[0])


def names() -> list[str]:
    """The registered task ids, sorted."""
    return sorted(TASKS)


def make(name: str) -> Task:
    """Builds the task registered as `name`, suggesting the closest id when it is unknown.

    A `gym:<EnvId>` id makes the Gymnasium environment `EnvId` through the bridge.
    """
    if name.startswith(GYM_PREFIX):
        from .gym_bridge import make_gym_task

        return make_gym_task(name[len(GYM_PREFIX) :])
    try:
        entry = TASKS[name]
    except KeyError:
        close = difflib.get_close_matches(name, TASKS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise TaskNotFound(f"no task {name!r}{hint} (known: {', '.join(names())})") from None
    module, func = entry.split(":")
    return getattr(importlib.import_module(module), func)()


def check(name: str) -> None:
    """Raises `TaskNotFound` (with a suggestion) unless `name` is a task `make` can build.

    For a `gym:` id this checks Gymnasium's registry only; it does not make the environment.
    """
    if name.startswith(GYM_PREFIX):
        from .gym_bridge import check_env_id

        check_env_id(name[len(GYM_PREFIX) :])
    elif name not in TASKS:
        close = difflib.get_close_matches(name, TASKS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise TaskNotFound(f"no task {name!r}{hint} (known: {', '.join(names())})")


def oracle_for(name: str, task: Task | None = None) -> Oracle | None:
    """The rule-knowing policy of task `name`, or None if it has none.

    Args:
        name: Registered task id.
        task: The task already made for `name` (made afresh when omitted).
    """
    return (make(name) if task is None else task).oracle
