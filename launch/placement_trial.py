"""Whether the loop runs faster on one CPU or where the OS puts it, tried on the run itself.

A lockstep step is a chain of hand-offs: a process writes, the next one wakes. Pinned to one
CPU, each hand-off is a switch on a warm core, but every process's work waits for that core;
left to the OS, the stages that may run side by side do (the reward stage beside the critical
path, a camera world's rendering), and each hand-off may wake a halted core instead. Which wins
depends on the run's work as much as on the host's state at the hour. On this 2-core virtual
machine (`becca bench loop`, `becca run`, medians of interleaved runs):

| run | pinned | OS-placed |
|---|---:|---:|
| grid1d, random agent | 2,506 steps/s | 1,870 |
| grid1d, BECCA | 1,470 | 1,933 |
| arm1d, BECCA | 974 | 1,158 |
| handeye (rendering 1.6 ms a step) | 232 | 348–392 |

A probe that timed hand-offs between two bare processes could see the host but not the run: it
left the random agent to the OS and pinned handeye, each the slower way. So the launcher starts
the loop pinned to its leased CPU and, once steps flow, times the run in both placements by
turns, counting the lead world's steps in a page it shares with the launcher
(`runtime.step_counter`: nothing is added to the bus). Each phase holds `PHASE_S` and
`PHASE_MIN_STEPS` steps at least, in the order `ORDER` (a drift in the run's own speed, as an
agent grows, falls equally on both); the launcher keeps the faster by the median of each
placement's phases, or after half of them where one is clearly faster (`CLEAR_MARGIN`). One
phase alone says little here: over half-second phases of one
grid1d run with the random agent, pinned 1,224–1,634 steps/s, OS-placed 772–1,372; with BECCA,
pinned 961–1,319, OS-placed 1,237–1,909. It takes 1–2 s, and the run steps throughout.
"""

from __future__ import annotations

import os
import statistics
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["PlacementTrial", "TrialResult", "set_affinity", "thread_ids"]

SETTLE_S = 0.2
"""Untimed after the first step: the processes' first steps allocate and warm their caches."""
PHASE_S = 0.25
"""Shortest phase: at grid1d's 2,000 steps/s, 500 steps (a phase's first steps are a
process's moves to its new CPUs)."""
PHASE_MIN_STEPS = 100
"""Fewest steps a phase counts, so that a slow run's phases still hold enough steps to time."""
PHASE_MAX_S = 2.0
"""Longest phase, however few steps it holds: a slow run's trial still ends within seconds."""
CLEAR_MARGIN = 0.15
"""After the first `CLEAR_AFTER` phases, a placement this much faster is kept at once: trials of
BECCA on grid1d and arm1d here timed the OS's placement 14–36 % faster, of the random agent on
grid1d 8–27 % either way, so the close calls take all of `ORDER`."""
CLEAR_AFTER = 4
"""Phases before an early decision: `ORDER`'s first half, symmetric by itself."""
ORDER = (True, False, False, True, True, False, False, True)
"""The phases' placements (True: pinned): each placement's phases sit at the same mean position,
and their two middle ones too, so a steady drift in the run's speed moves both medians alike."""


def thread_ids(pid: int) -> list[int]:
    """Every thread of process `pid` (Linux's /proc); empty once it is gone."""
    try:
        return [int(t) for t in os.listdir(Path("/proc") / str(pid) / "task")]
    except OSError:
        return []


def set_affinity(pid: int, cpus: set[int]) -> None:
    """Moves every thread of process `pid` onto `cpus` (threads it starts later inherit them).

    A process or thread that ends meanwhile is passed over: a restarted one is placed at start.
    """
    for tid in thread_ids(pid):
        try:
            os.sched_setaffinity(tid, cpus)
        except (ProcessLookupError, PermissionError):
            continue


@dataclass(frozen=True)
class TrialResult:
    """The steps/s timed in each placement, and the one kept."""

    pinned_steps_per_s: float
    free_steps_per_s: float

    @property
    def pinned(self) -> bool:
        """Whether the loop stays on one CPU: only where that timed faster."""
        return self.pinned_steps_per_s > self.free_steps_per_s

    @property
    def margin(self) -> float:
        """How much faster the faster placement ran, as a share of the slower's rate."""
        slow = min(self.pinned_steps_per_s, self.free_steps_per_s)
        fast = max(self.pinned_steps_per_s, self.free_steps_per_s)
        return fast / slow - 1.0 if slow > 0 else float("inf")

    def describe(self) -> str:
        """One line for the launcher's log."""
        return (
            f"the loop ran {self.pinned_steps_per_s:,.0f} steps/s on one CPU and"
            f" {self.free_steps_per_s:,.0f} where the OS placed it"
        )

    def as_dict(self) -> dict[str, float]:
        """For the run's summary."""
        return {
            "pinned_steps_per_s": round(self.pinned_steps_per_s, 1),
            "free_steps_per_s": round(self.free_steps_per_s, 1),
        }


@dataclass
class PlacementTrial:
    """Times the run's phases in each placement; `tick` it with the steps done so far.

    It only decides: `tick` says which placement to put the loop in now, and the launcher moves
    the processes (`set_affinity`).
    """

    started: float | None = None
    """When the first step was seen (monotonic time)."""
    phase: int = -1
    """Index into `ORDER`; -1 while settling."""
    phase_start: tuple[float, int] = (0.0, 0)
    """(time, steps) when the current phase began."""
    rates: dict[bool, list[float]] = field(default_factory=lambda: {True: [], False: []})
    result: TrialResult | None = None

    def tick(self, now: float, steps: int) -> bool | None:
        """The placement to move the loop to now (True: pinned), or None to leave it as it is."""
        if self.result is not None or steps <= 0:
            return None
        if self.started is None:
            self.started = now
            return None
        if self.phase < 0:
            if now - self.started < SETTLE_S:
                return None
            return self._begin(0, now, steps)
        t0, n0 = self.phase_start
        long_enough = now - t0 >= PHASE_S and steps - n0 >= PHASE_MIN_STEPS
        if not long_enough and now - t0 < PHASE_MAX_S:
            return None
        self.rates[ORDER[self.phase]].append((steps - n0) / (now - t0))
        done = self.phase + 1
        if done < CLEAR_AFTER:
            return self._begin(done, now, steps)
        result = TrialResult(
            statistics.median(self.rates[True]), statistics.median(self.rates[False])
        )
        if done < len(ORDER) and result.margin < CLEAR_MARGIN:
            return self._begin(done, now, steps)
        self.result = result
        return result.pinned

    def _begin(self, phase: int, now: float, steps: int) -> bool:
        self.phase, self.phase_start = phase, (now, steps)
        return ORDER[phase]
