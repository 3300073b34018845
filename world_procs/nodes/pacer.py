"""Wall-clock pacing of a simulated world (`--wall-clock`): one agent step per control period.

A lockstep sim world normally steps as fast as the run allows. Paced, the world process holds
each new observation back until `period_s` after the previous one went out, so simulated time
runs at the rate of the wall clock, as it would on the robot. A step that is already late goes
out at once and the next is paced from then (no bursts to catch up). The hold runs on a timer
thread rather than in the command handler, which runs in Zenoh's receiving thread and must not
sleep.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["Pacer", "control_period"]


def control_period(world: Any, task: str) -> float:
    """The simulated seconds per agent step of `world`, the period a paced run keeps.

    Raises:
        ValueError: The world has no `control_timestep` (only the MuJoCo worlds have one).
    """
    period = getattr(world, "control_timestep", None)
    if not isinstance(period, int | float) or period <= 0:
        raise ValueError(
            f"--wall-clock paces a world by its control_timestep; task {task!r} has none "
            f"(the MuJoCo worlds arm1d, arm3d, quad3d, handeye and visual_search do)"
        )
    return float(period)


class Pacer:
    """Calls each publish no sooner than `period_s` after the previous one.

    Args:
        period_s: Wall-clock seconds between publishes.
        lock: Held while a delayed publish runs (the node's lock, as its handlers hold it).
    """

    def __init__(self, period_s: float, lock: Any) -> None:
        self.period_s = period_s
        self.lock = lock
        self._last: float | None = None
        self._timer: threading.Timer | None = None

    def mark(self) -> None:
        """Counts now as the last publish (the first observation, sent outside the pacer)."""
        self._last = time.monotonic()

    def publish(self, send: Callable[[], None]) -> None:
        """Runs `send` now if a period has passed since the last publish, else when it has."""
        now = time.monotonic()
        due = now if self._last is None else self._last + self.period_s
        if due <= now:
            self._last = now
            send()
            return
        self._last = due

        def fire() -> None:
            with self.lock:
                send()

        self._timer = threading.Timer(due - now, fire)
        self._timer.daemon = True
        self._timer.start()

    def cancel(self) -> None:
        """Drops a publish still waiting for its time (idempotent)."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
