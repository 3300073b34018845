"""Pinning a process to CPUs: an option for lockstep runs on a small machine, never required.

A lockstep step passes through the processes one after another. On two cores the scheduler
wakes each next process on the other, idle core, which on a virtual machine is a costly wake-up
of a halted CPU with cold caches; pinned to one CPU, each hand-off is a plain context switch on
a warm core. `becca bench loop` measures the loop both ways.
"""

from __future__ import annotations

import os

__all__ = ["check_cpus", "pin_to"]


def check_cpus(cpus: tuple[int, ...]) -> None:
    """Raises `ValueError` unless this platform can pin and every one of `cpus` may be used."""
    if not hasattr(os, "sched_setaffinity"):
        raise ValueError("--cpus: this platform cannot pin a process to CPUs")
    allowed = os.sched_getaffinity(0)
    if not set(cpus) <= allowed:
        raise ValueError(
            f"--cpus {list(cpus)}: this machine lets us use only CPUs {sorted(allowed)}"
        )


def pin_to(cpus: tuple[int, ...]) -> None:
    """Pins the calling thread (and the threads it starts later) to `cpus` (see `check_cpus`)."""
    check_cpus(cpus)
    os.sched_setaffinity(0, cpus)
