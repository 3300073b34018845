"""The host a benchmark ran on, and how fast it was at the time.

A shared virtual machine's speed drifts with no CPU time stolen: on this 2-core machine
`becca bench agent` gave grid1d 4,899 and then 7,056 steps/s on the same tree an hour apart,
at 0 % steal, and a 10,000,000-step Python loop took 1.17-1.89 s within one hour. So the
benchmarks time two fixed reference workloads before and after their runs, in the units our
code spends its time in: a small numpy call (the agent's step is about a hundred of them) and a
step of a plain Python loop. Rates measured at different times compare only where these agree.
"""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import numpy as np

__all__ = ["describe", "format_host", "reference_speed"]

NUMPY_CALLS = 20_000
"""Small numpy calls per timing: an in-place add of two 16-element arrays."""
LOOP_STEPS = 200_000
"""Plain Python loop steps per timing: an integer sum."""
REPEATS = 3
"""Timings of each workload; the fastest is kept (the others met a busier moment)."""


def _cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, else what `platform` says."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def reference_speed() -> dict[str, float]:
    """Nanoseconds per small numpy call and per plain Python loop step, the best of `REPEATS`."""
    a, b = np.zeros(16), np.ones(16)
    best_call = best_step = float("inf")
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(NUMPY_CALLS):
            np.add(a, b, out=a)
        t1 = time.perf_counter()
        total = 0
        for k in range(LOOP_STEPS):
            total += k
        t2 = time.perf_counter()
        best_call = min(best_call, (t1 - t0) / NUMPY_CALLS)
        best_step = min(best_step, (t2 - t1) / LOOP_STEPS)
    return {"numpy_call_ns": round(1e9 * best_call, 1), "python_step_ns": round(1e9 * best_step, 1)}


def describe() -> dict[str, Any]:
    """The host (CPU, CPUs, Python, numpy) and its reference speed now."""
    return {
        "cpu": _cpu_model(),
        "cpus": os.cpu_count() or 1,
        "python": platform.python_version(),
        "numpy": np.__version__,
        **reference_speed(),
    }


def format_host(host: dict[str, Any]) -> str:
    """One line: the host, and its reference speed before and after the runs (`after`)."""

    def speed(s: dict[str, float]) -> str:
        return (
            f"numpy call {s['numpy_call_ns']:.0f} ns, Python loop step {s['python_step_ns']:.0f} ns"
        )

    return (
        f"host: {host['cpu']}, {host['cpus']} CPUs, Python {host['python']}, numpy "
        f"{host['numpy']}; reference speed before the runs: {speed(host)}; "
        f"after: {speed(host['after'])}"
    )
