"""Where a process's time goes per message: hop latency, decode, handler, encode and put.

Every node keeps these figures at all times (a few clock reads per message, well under a
microsecond) and reports their percentiles in its final stats, so `becca bench loop` can say
which hop of the lockstep loop costs what, from a real run, without a second instrumented
build. Hop latency is the receiver's wall clock at arrival minus the sender's `stamp_ns`: it
holds the sender's encode and put, the transport, and the receiver's wake-up, and is meaningful
between processes of one host (one clock).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

__all__ = ["Timings", "cpu_and_wakeups"]

CAPACITY = 1 << 16
"""Samples kept per figure: the newest 65,536 (a ring), enough for stable p99s."""
PERCENTILES = (50, 99)


class _Ring:
    """The newest CAPACITY samples of one figure, in ns, in a preallocated array."""

    __slots__ = ("data", "n")

    def __init__(self) -> None:
        self.data = np.zeros(CAPACITY, dtype=np.int64)
        self.n = 0

    def add(self, ns: int) -> None:
        self.data[self.n & (CAPACITY - 1)] = ns
        self.n += 1

    def percentiles_us(self) -> list[float]:
        kept = self.data[: min(self.n, CAPACITY)]
        return [round(float(v) / 1e3, 1) for v in np.percentile(kept, PERCENTILES)]


class Timings:
    """Named figures of one process, e.g. `hop:obs`, `decode:obs`, `handler:obs`, `put:sensors`."""

    def __init__(self) -> None:
        self._rings: dict[str, _Ring] = {}

    def ring(self, name: str) -> _Ring:
        """The ring of `name`, made on first use; callers on the hot path keep it."""
        ring = self._rings.get(name)
        if ring is None:
            ring = self._rings[name] = _Ring()
        return ring

    def summary(self) -> dict[str, float | int]:
        """`<name>.p50_us`, `<name>.p99_us` and `<name>.n` for every figure with samples."""
        out: dict[str, float | int] = {}
        for name, ring in sorted(self._rings.items()):
            if ring.n:
                p50, p99 = ring.percentiles_us()
                out |= {f"{name}.p50_us": p50, f"{name}.p99_us": p99, f"{name}.n": ring.n}
        return out


def cpu_and_wakeups() -> dict[str, float | int]:
    """CPU seconds of the whole process and the context switches of all its threads so far.

    Context switches are the wake-ups the step loop costs; Linux counts them per thread in
    /proc, so elsewhere only the CPU time is given.
    """
    t = os.times()
    out: dict[str, float | int] = {"cpu_s": round(t.user + t.system, 4)}
    tasks = Path("/proc/self/task")
    if tasks.is_dir():
        voluntary = involuntary = 0
        for status in tasks.glob("*/status"):
            try:
                text = status.read_text()
            except OSError:  # a thread that ended while we looked
                continue
            for line in text.splitlines():
                if line.startswith("voluntary_ctxt_switches:"):
                    voluntary += int(line.split()[1])
                elif line.startswith("nonvoluntary_ctxt_switches:"):
                    involuntary += int(line.split()[1])
        out |= {"wakeups": voluntary, "preempted": involuntary}
    return out


ZENOH_THREAD = re.compile(r"^(app|acc|tx|rx|net)-\d+$")
"""The names Zenoh gives its threads: its pool's, then a number (a pool's blocking threads too)."""


def zenoh_threads() -> dict[str, int] | None:
    """Zenoh's threads in this process, counted by pool (from /proc; None elsewhere).

    With every pool handed over to one (`launch.placement`) only `app` threads exist.
    """
    tasks = Path("/proc/self/task")
    if not tasks.is_dir():
        return None
    pools: dict[str, int] = {}
    for comm in tasks.glob("*/comm"):
        try:
            m = ZENOH_THREAD.match(comm.read_text().strip())
        except OSError:  # a thread that ended while we looked
            continue
        if m:
            pools[m[1]] = pools.get(m[1], 0) + 1
    return pools
