"""Task registry: string ids mapped to lazy `module:function` entry points.

The registry never imports a world until it is made, so listing tasks costs nothing and a task
whose dependency (MuJoCo, pymavlink) is missing fails only when it is asked for.
"""

from __future__ import annotations

import difflib
import importlib

from schemas.errors import BeccaError

from .base import Oracle, Task

__all__ = ["TASKS", "TaskNotFound", "make", "names", "oracle_for"]

TASKS: dict[str, str] = {
    "grid1d": "world_procs.grid1d:make_task",
    "grid1d_ms": "world_procs.grid1d_ms:make_task",
    "grid1d_noise": "world_procs.grid1d_noise:make_task",
    "grid2d": "world_procs.grid2d:make_task",
    "grid2d_dc": "world_procs.grid2d_dc:make_task",
    "image1d": "world_procs.image1d:make_task",
    "image2d": "world_procs.image2d:make_task",
}


class TaskNotFound(BeccaError, KeyError):
    """No task is registered under the requested id."""

    def __str__(self) -> str:
        return str(self.args[0])


def names() -> list[str]:
    """The registered task ids, sorted."""
    return sorted(TASKS)


def make(name: str) -> Task:
    """Builds the task registered as `name`, suggesting the closest id when it is unknown."""
    try:
        entry = TASKS[name]
    except KeyError:
        close = difflib.get_close_matches(name, TASKS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise TaskNotFound(f"no task {name!r}{hint} (known: {', '.join(names())})") from None
    module, func = entry.split(":")
    return getattr(importlib.import_module(module), func)()


def oracle_for(name: str, task: Task | None = None) -> Oracle | None:
    """The rule-knowing policy of task `name`, or None if it has none.

    Args:
        name: Registered task id.
        task: The task already made for `name` (made afresh when omitted).
    """
    return (make(name) if task is None else task).oracle
