"""A process's last step in eight shared bytes: written as it steps, read by its launcher.

The launcher times the run's placement (`launch.placement_trial`) by the lead world's steps. A
subscriber on the bus would cost the loop a second copy of each message it counts, written on
the loop's own CPU while it is pinned, and so would make pinning look slower than it is. A
shared page costs the world one store a step and the bus nothing.
"""

from __future__ import annotations

import mmap
import os
import struct
from pathlib import Path

__all__ = ["STEP_COUNTER_ENV", "StepCounter"]

STEP_COUNTER_ENV = "BECCA_STEP_COUNTER"
"""The counter's file, in the environment of the process whose steps the launcher times."""
_FORMAT = struct.Struct("<q")


class StepCounter:
    """The last step (-1 before the first) in a file both processes map."""

    def __init__(self, path: Path, create: bool = False) -> None:
        """Maps `path`; `create` makes it first, at -1 (the launcher's side)."""
        if create:
            path.write_bytes(_FORMAT.pack(-1))
        fd = os.open(path, os.O_RDWR)
        try:
            self._map = mmap.mmap(fd, _FORMAT.size)
        finally:
            os.close(fd)

    @classmethod
    def from_env(cls) -> StepCounter | None:
        """The counter the launcher made for this process, if any.

        Its name leaves the environment, so that a process this one starts does not write it too.
        """
        path = os.environ.pop(STEP_COUNTER_ENV, "")
        if not path:
            return None
        try:
            return cls(Path(path))
        except (OSError, ValueError):
            return None  # timing the placement is the launcher's business, never a failure here

    def write(self, step: int) -> None:
        """Stores `step` (one aligned 8-byte store: a reader never sees half of it)."""
        _FORMAT.pack_into(self._map, 0, step)

    def read(self) -> int:
        """The last step stored."""
        return _FORMAT.unpack_from(self._map, 0)[0]

    def close(self) -> None:
        """Unmaps it (the file stays until its folder is deleted)."""
        self._map.close()
