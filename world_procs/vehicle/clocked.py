"""Clocked worlds: a vehicle that moves whether or not the agent answers.

A lockstep world waits for each command; a clocked world is stepped by the clock instead
(`world_procs.nodes.vehicle_world`): every `period_s` it is observed and the observation published,
and a command is applied the moment it arrives. A step with no command holds the last target.
When the agent vanishes the world goes to its safe state (a vehicle holds, then lands).
"""

from __future__ import annotations

import abc
import time
from typing import Any

from ..base import Arrays, World

__all__ = ["ClockedWorld"]


class ClockedWorld(World):
    """A world stepped by the clock; `step` also works in-process (apply, wait, observe)."""

    period_s: float
    """Seconds between observations (one agent step)."""

    @abc.abstractmethod
    def apply(self, command: Arrays) -> None:
        """Acts on a command now, without waiting for its effect."""

    @abc.abstractmethod
    def observe(self) -> Arrays:
        """The observation of the world as it is now (after the last command applied)."""

    @abc.abstractmethod
    def agent_lost(self, gone: bool) -> None:
        """The agent vanished (True) or is back (False): go to, or leave, the safe state."""

    def begin(self) -> None:  # noqa: B027 - a world with no agent watchdog needs nothing
        """The run starts: from now on a command is expected every period."""

    def stats(self) -> dict[str, Any]:
        """Numbers for the world process's stats (vehicle state, incomplete moves)."""
        return {}

    def step(self, command: Arrays) -> Arrays:
        """Applies the command, waits one period and observes (for in-process use)."""
        self.apply(command)
        time.sleep(self.period_s)
        return self.observe()
