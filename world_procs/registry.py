"""Task registry: string ids mapped to lazy `module:function` entry points.

The registry never imports a world until it is made, so listing tasks costs nothing and a task
whose dependency (MuJoCo, pymavlink) is missing fails only when it is asked for.
"""

from __future__ import annotations

import difflib
import importlib

from schemas.errors import BeccaError

from .base import Task

__all__ = ["TASKS", "TaskNotFound", "make", "names"]

TASKS: dict[str, str] = {
    "grid1d": "world_procs.grid1d:make_task",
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
