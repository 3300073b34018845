"""Where a run's processes run: each one's Zenoh threads and CPU, and what each waits for.

- **One Zenoh thread for each process of the loop.** The world, preprocessing, reward stage
  and agent of a lockstep run hand every Zenoh pool to one thread (`ZENOH_RUNTIME_ONE_THREAD`):
  a message is read, handled and answered, and the answer written, without waking another
  thread (about 5 wake-ups a step instead of 18). That is safe because no put there can wait on
  the thread that drains its queue: the send gate (`runtime.gate`) holds what may not go at
  once for the main thread, a link's send queue holds 16 batches, every message of the run is
  at most a quarter of that (`FAST_MAX_MESSAGE_BYTES`), and the world keeps within a window of
  steps of the run's readers. Every other process (a recorder, a viewer, a monitor, anything a
  launch file adds) keeps one thread per pool (`ZENOH_RUNTIME`), where a put may wait while
  another thread drains; so does every process of a hardware run, which steps by the clock,
  and of a run whose messages are larger. A `ZENOH_RUNTIME` in the environment wins.
- **One CPU for the loop, where that is faster** (unless pinning is off, or a process names its
  own `cpus`): each hand-off of a step is then a plain switch on a warm core instead of a
  wake-up of another one, but the loop's work all waits for that core. Which is faster
  depends on the run's work and on the host's state at the hour, so the loop starts pinned and
  the launcher times the run's first seconds both ways (`launch.placement_trial`), then keeps
  the faster. A run of fewer than `MEASURE_FROM_STEPS` steps would spend most of its time in
  the trial, and a machine's loop without the world has no steps to time it by: the OS places
  them, untried. It leases the CPU for the run with a lock file, so concurrent runs on one
  machine take different CPUs; when every CPU is leased the OS places the run. While the loop
  is pinned, the readers get the other CPUs.
- **What the gate waits for:** every process is given the run's process list (`--expect`),
  and the lockstep world the run's readers (`--readers`).
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from schemas.interface import Interface

from .launchfile import ProcessSpec, RunSpec
from .placement_trial import TrialResult

__all__ = [
    "CpuLease",
    "PinPolicy",
    "Placement",
    "place",
    "take_lock",
    "LEAD_MODULE",
    "LOOP_MODULES",
    "READER_MODULES",
    "ZENOH_RUNTIME",
    "ZENOH_RUNTIME_ONE_THREAD",
    "FAST_MAX_MESSAGE_BYTES",
    "MEASURE_FROM_STEPS",
    "describe_placement",
]

ZENOH_RUNTIME = "(app: (worker_threads: 1), acc: (worker_threads: 1), tx: (worker_threads: 1), rx: (worker_threads: 1), net: (worker_threads: 1))"
"""One Zenoh worker thread per pool: a put may wait for its queue while the tx thread drains it
(fewer hand-offs than Zenoh's default of two receive threads)."""
ZENOH_RUNTIME_ONE_THREAD = "(app: (worker_threads: 1), acc: (handover: app), tx: (handover: app), rx: (handover: app), net: (handover: app))"
"""Every Zenoh pool of a process on one thread: no put there may ever wait (see above)."""
LOOP_MODULES = frozenset(
    {
        "world_procs.nodes.world",
        "world_procs.nodes.preprocess",
        "world_procs.nodes.reward",
        "world_procs.trainer.node",
        "agent_proc.node",
    }
)
"""The processes of a lockstep loop: each answers what it receives, in step."""
LEAD_MODULE = "world_procs.nodes.world"
"""The process that leads the lockstep loop: it sends each step's first message."""
READER_MODULES = frozenset({"recorder.node", "recorder.rerun_node"})
"""Processes that take every message of the run at their own pace and report how far they got."""
FAST_MAX_MESSAGE_BYTES = 256 * 1024
"""Largest per-step message of a run on one Zenoh thread: a quarter of a link's send queue
(`runtime.zenoh_config.TX_QUEUE_BYTES`), so a handler's answers always fit."""
PinPolicy = Literal["measured", "always", "never"]
"""Whether the loop's processes share one leased CPU: where the run timed faster that way (the
default), always (`becca bench loop`'s pinned column), or never (`--no-pin`)."""
MEASURE_FROM_STEPS = 5_000
"""Shortest run whose placement is tried: below it, the trial's 2 s, half of them in the slower
placement, would be most of the run (grid1d: 4,000 steps at 2,000 steps/s)."""
LOCK_PREFIX = "becca-cpu-"
"""Lock files of the CPU leases, in the system's temp folder: becca-cpu-N.lock."""


def largest_message(iface: Interface) -> int:
    """Bytes of the largest per-step array payload of a run with interface `iface`."""
    return max(
        sum(s.nbytes() for s in iface.obs_spec.values()),
        sum(s.nbytes() for s in iface.command_spec.values()),
        8 * (iface.n_sensors + iface.n_basic),
        8 * iface.n_actions,
    )


def one_thread_fits(spec: RunSpec) -> bool:
    """Whether `spec`'s loop may run on one Zenoh thread per process (see the module docstring)."""
    from world_procs.registry import HARDWARE_TASKS, interface

    if spec.task in HARDWARE_TASKS:
        return False
    return largest_message(interface(spec.task)) <= FAST_MAX_MESSAGE_BYTES


def take_lock(path: Path) -> int | None:
    """An exclusive `flock` on `path` (made if missing): its descriptor, to close to give it up.

    None where another process holds it, or the file is another user's (theirs to take). The OS
    drops the lock when its holder exits, however it exits.
    """
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


class CpuLease:
    """One CPU of this machine for one run's loop, held with a lock file until `release`.

    The lock is an advisory `flock`: the OS drops it when the holder exits, however it exits,
    so a crashed launcher never keeps a CPU.
    """

    def __init__(self, cpu: int, fd: int) -> None:
        self.cpu = cpu
        self._fd: int | None = fd

    @classmethod
    def take(cls, folder: Path | None = None) -> CpuLease | None:
        """The lease of the first CPU this process may use that no other run holds; None if all are."""
        if not hasattr(os, "sched_getaffinity"):
            return None
        folder = folder or Path(tempfile.gettempdir())
        for cpu in sorted(os.sched_getaffinity(0)):
            fd = take_lock(folder / f"{LOCK_PREFIX}{cpu}.lock")
            if fd is not None:
                return cls(cpu, fd)
        return None

    def release(self) -> None:
        """Gives the CPU back (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


@dataclass
class Placement:
    """Each local process's Zenoh threads and extra flags, and the CPU lease they use."""

    runtime: dict[str, str] = field(default_factory=dict)
    """Process name → its ZENOH_RUNTIME (unless the environment sets one)."""
    args: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Process name → flags added to its own (never replacing one it names)."""
    lease: CpuLease | None = None
    """The CPU the loop's processes are pinned to; None: the OS places them."""
    movable: dict[str, bool] = field(default_factory=dict)
    """The processes placed here that a trial moves: name → True for the loop's, False for a
    reader (which gets the other CPUs while the loop is pinned)."""
    trial: bool = False
    """Whether the pin is still to be decided by timing the run (`launch.placement_trial`)."""
    tried: TrialResult | None = None
    """What the trial timed, once it has."""

    def release(self) -> None:
        """Gives the CPU lease back."""
        if self.lease is not None:
            self.lease.release()

    def cpus(self, pinned: bool) -> dict[str, set[int]]:
        """Where each movable process goes with the loop pinned, or not, to the leased CPU."""
        allowed = os.sched_getaffinity(0)
        if not pinned or self.lease is None:
            return {name: allowed for name in self.movable}
        cpu = self.lease.cpu
        others = allowed - {cpu} or allowed
        return {name: {cpu} if loop else others for name, loop in self.movable.items()}

    def settle(self, result: TrialResult) -> None:
        """Keeps the placement the trial found faster: a restart starts there too."""
        self.tried, self.trial = result, False
        if result.pinned:
            return
        for name in self.movable:
            self.args[name].pop("cpus", None)
        self.release()
        self.lease = None

    def summary(self) -> dict[str, Any]:
        """For a run's summary: the loop's CPU (None: the OS placed it) and what was timed."""
        return {
            "loop_cpu": self.lease.cpu if self.lease is not None else None,
            "measured": None if self.tried is None else self.tried.as_dict(),
        }


def place(
    spec: RunSpec,
    local: list[ProcessSpec],
    pin: PinPolicy = "measured",
    locks: Path | None = None,
) -> Placement:
    """Where each of `local` runs (see the module docstring); takes a CPU lease if it pins.

    Args:
        spec: The run.
        local: The processes this launcher starts.
        pin: Whether the loop's processes share a leased CPU (see `PinPolicy`).
        locks: The folder of the CPU leases' lock files (default: the system's temp folder).
    """
    fast = one_thread_fits(spec)
    loop = [p for p in local if p.module in LOOP_MODULES and "cpus" not in p.args]
    short = spec.steps < MEASURE_FROM_STEPS
    # the trial times the run by the lead world's steps, so it can run only where the world does
    timed = LEAD_MODULE in {p.module for p in loop}
    pins = pin == "always" or (pin == "measured" and timed and not short)
    out = Placement(lease=CpuLease.take(locks) if pins and fast and loop else None)
    out.trial = out.lease is not None and pin == "measured"
    names = [p.name for p in spec.processes]
    readers = [p.name for p in spec.processes if p.module in READER_MODULES]
    others = (
        sorted(os.sched_getaffinity(0) - {out.lease.cpu})
        if out.lease is not None and hasattr(os, "sched_getaffinity")
        else []
    )
    for p in local:
        in_loop = p.module in LOOP_MODULES
        out.runtime[p.name] = ZENOH_RUNTIME_ONE_THREAD if fast and in_loop else ZENOH_RUNTIME
        extra: dict[str, Any] = {"expect": names}
        if fast and p.module == LEAD_MODULE and readers:
            extra["readers"] = readers
        if "cpus" not in p.args and out.lease is not None:
            if in_loop:
                extra["cpus"] = [out.lease.cpu]
                out.movable[p.name] = True
            elif p.module in READER_MODULES and others:
                extra["cpus"] = others
                out.movable[p.name] = False
        out.args[p.name] = extra
    return out


def describe_placement(placement: dict[str, Any]) -> str:
    """A run summary's `placement`, for people: where the loop ran, and what was timed."""
    cpu, m = placement.get("loop_cpu"), placement.get("measured")
    where = f"pinned to CPU {cpu}" if cpu is not None else "left to the OS"
    return where if m is None else f"{where} ({TrialResult(**m).describe()})"
