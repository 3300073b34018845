"""Whether the loop runs faster on one CPU or where the OS puts it, measured before each run.

A lockstep step is a chain of hand-offs: a process writes, the next one wakes. Pinning the
loop's processes to one CPU (`launch.placement`) makes each hand-off a switch on a warm core,
but puts every process's work on that one core; left to the OS, the reward stage runs beside
the critical path on another core, and each hand-off may wake a core instead. Which wins
changes with the host's state. On this 2-core virtual machine (grid1d, random agent, `becca
run` medians of interleaved runs; hand-off round trips as measured here):

| machine | busy | round trip, one CPU / OS-placed | pinned | OS-placed |
|---|---:|---:|---:|---:|
| idle | 0–9 % | 9–13 / 9–17 µs | 1,559 steps/s | 2,060 |
| one CPU busy with another job | 50 % | 9–20 / 9–10 µs | 1,548 | 1,576 |
| both CPUs busy with other jobs | 91–100 % | 11–22 / 35–40 µs | 1,534 | 1,177 |
| idle, another day (issue 24's first round) | | (not measured) | 1,319 | 955 |

That other day a wake-up of the other core cost about 45 µs of CPU more per hand-off (922
against 1,204 µs of CPU a step). So the launcher measures both things that decide it: how busy
the CPUs are (`/proc/stat` over `BUSY_SAMPLE_S`) and what a hand-off costs across CPUs more than
on one (two fresh processes pass a byte back and forth over pipes, pinned together to the
leased CPU and then where the OS puts them, in turns). It pins when other work keeps the CPUs
at least `PIN_WHEN_BUSY` busy, or when an OS-placed round trip costs `PIN_WHEN_DEARER_US` more:
about the reward stage's CPU a step, which the OS's placement wins back, over a step's six
hand-offs. The probe runs as a process of its own (about 0.15 s), since a launcher with Zenoh's
threads running must not fork.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass

__all__ = ["Handoffs", "measure_handoffs", "PIN_WHEN_BUSY", "PIN_WHEN_DEARER_US"]

PIN_WHEN_BUSY = 0.5
"""Pin when other work keeps this share of the CPUs busy (the table above: a tie at 50 %)."""
PIN_WHEN_DEARER_US = 50.0
"""Pin when an OS-placed round trip (two hand-offs) costs this much more than a shared CPU's:
the reward stage's 150 µs of CPU a step, over six hand-offs a step, times two."""
BUSY_SAMPLE_S = 0.05
"""How long the CPUs' busy share is sampled, before the hand-offs are."""
ROUND_TRIPS = 200
"""Round trips of one measurement; `ROUNDS` of each placement, in turns."""
ROUNDS = 3
PROBE_TIMEOUT_S = 10.0
"""Longest the probe may take; past it the launcher pins, as it did before it measured."""


@dataclass(frozen=True)
class Handoffs:
    """How busy the CPUs were, and a byte's median round trip between two processes in µs."""

    busy: float
    """Share of the CPUs' time that went to work other than idling (steal included)."""
    shared_us: float
    """Round trip with both processes on one CPU."""
    free_us: float
    """Round trip where the OS puts them."""

    @property
    def pin_helps(self) -> bool:
        """Whether the loop should share one CPU (see the module's docstring)."""
        return self.busy >= PIN_WHEN_BUSY or self.free_us - self.shared_us >= PIN_WHEN_DEARER_US

    def describe(self) -> str:
        """One line for the launcher's log."""
        return (
            f"CPUs {100 * self.busy:.0f} % busy; a hand-off round trip takes"
            f" {self.shared_us:.1f} µs on one CPU, {self.free_us:.1f} µs where the OS places it"
        )


def measure_handoffs(cpu: int) -> Handoffs:
    """Runs the probe in a process of its own, sharing `cpu` for the one-CPU measurement.

    Raises:
        RuntimeError: The probe failed or ran past `PROBE_TIMEOUT_S`.
    """
    cmd = [sys.executable, "-m", "launch.handoff_probe", str(cpu)]
    try:
        out = subprocess.run(
            cmd, capture_output=True, text=True, timeout=PROBE_TIMEOUT_S, check=True
        )
        got = json.loads(out.stdout)
        return Handoffs(float(got["busy"]), float(got["shared_us"]), float(got["free_us"]))
    except (subprocess.SubprocessError, OSError, ValueError, KeyError, TypeError) as e:
        raise RuntimeError(f"the hand-off probe failed: {e}") from None


def _cpu_times(cpus: set[int]) -> tuple[int, int]:
    """(busy, all) clock ticks of `cpus` so far, from /proc/stat (idle and iowait are not busy)."""
    busy = total = 0
    with open("/proc/stat") as f:
        for line in f:
            name, *fields = line.split()
            if not name.startswith("cpu") or name == "cpu" or int(name[3:]) not in cpus:
                continue
            ticks = [int(x) for x in fields[:8]]  # user nice system idle iowait irq softirq steal
            total += sum(ticks)
            busy += sum(ticks) - ticks[3] - ticks[4]
    return busy, total


def _busy_share(seconds: float) -> float:
    """Share of the allowed CPUs' time spent busy over the next `seconds` (this process sleeps)."""
    cpus = os.sched_getaffinity(0)
    b0, t0 = _cpu_times(cpus)
    time.sleep(seconds)
    b1, t1 = _cpu_times(cpus)
    return (b1 - b0) / (t1 - t0) if t1 > t0 else 0.0


def _round_trips(cpu: int | None, n: int) -> float:
    """Mean µs of `n` round trips between this process and a child, both on `cpu` if given."""
    child_reads, parent_writes = os.pipe()
    parent_reads, child_writes = os.pipe()
    allowed = os.sched_getaffinity(0)
    pid = os.fork()
    if pid == 0:  # the child: answer every byte, then leave without Python's clean-up
        if cpu is not None:
            os.sched_setaffinity(0, {cpu})
        for _ in range(n + 1):
            os.read(child_reads, 1)
            os.write(child_writes, b"x")
        os._exit(0)
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    os.write(parent_writes, b"x")  # one untimed round trip: the child is up and placed
    os.read(parent_reads, 1)
    t0 = time.perf_counter()
    for _ in range(n):
        os.write(parent_writes, b"x")
        os.read(parent_reads, 1)
    mean_us = (time.perf_counter() - t0) / n * 1e6
    os.waitpid(pid, 0)
    os.sched_setaffinity(0, allowed)
    for fd in (child_reads, parent_writes, parent_reads, child_writes):
        os.close(fd)
    return mean_us


def main(argv: list[str] | None = None) -> int:
    """`python -m launch.handoff_probe CPU`: prints the busy share and the two medians as JSON."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or not args[0].isdigit():
        print("usage: python -m launch.handoff_probe CPU", file=sys.stderr)
        return 2
    cpu = int(args[0])
    busy = _busy_share(BUSY_SAMPLE_S)
    shared, free = [], []
    for _ in range(ROUNDS):
        shared.append(_round_trips(cpu, ROUND_TRIPS))
        free.append(_round_trips(None, ROUND_TRIPS))
    result = {
        "busy": busy,
        "shared_us": statistics.median(shared),
        "free_us": statistics.median(free),
    }
    print(json.dumps({k: round(v, 3) for k, v in result.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
