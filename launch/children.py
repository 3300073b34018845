"""The processes one launcher runs: spawn, restart with backoff, state folder, stop.

Both launchers use a `Children` (the supervisor on its machine, and `MachineLauncher` on every
other machine of the run). A child is started as `python -m MODULE` with the run's facts every
process takes (`runtime.node.NodeConfig`: `--run`, `--task`, `--seed`, the Zenoh settings),
then its own flags from the launch file. A process with a restart policy also gets a state
folder of its own (`--state-dir`, in the system's temp folder, deleted with the run), and when
the policy starts it again, `--restarted`: each process decides what to keep there and how to
come back. Nothing here knows any process's own flags. Where each runs, on how many Zenoh
threads and which CPU, and what its send gate waits for, is `launch.placement`'s.
"""

from __future__ import annotations

import collections
import logging
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from runtime.node import LAUNCHER_PID_ENV
from runtime.step_counter import STEP_COUNTER_ENV, StepCounter
from runtime.zenoh_config import ZenohSettings

from .launchfile import ProcessSpec, RunSpec
from .placement import LEAD_MODULE, PinPolicy, Placement, place
from .placement_trial import PlacementTrial, set_affinity

__all__ = ["Child", "Children", "exit_text"]

MAX_BACKOFF_S = 30.0
"""Longest wait before a restart, however many came before."""
STABLE_S = 5.0
"""A process that ran this long before it died is restarted after its first backoff again: the
backoff doubles only for deaths in quick succession."""
TAIL_LINES = 20
"""Lines of a child's stderr kept to explain its death."""
TERMINATE_WAIT_S = 3.0
"""After SIGTERM, how long a child gets before SIGKILL."""
STEPS_FILE = "lead-world.steps"
"""The lead world's step counter in the run's state folder, while the placement trial runs."""

log = logging.getLogger("supervisor")


@dataclass
class Child:
    """A spawned process and what it said."""

    name: str
    proc: subprocess.Popen[bytes]
    tail: collections.deque[str] = field(
        default_factory=lambda: collections.deque(maxlen=TAIL_LINES)
    )
    pump: threading.Thread | None = None
    """Copies the child's stderr into `tail` (and onto our stderr)."""
    restart_at: float | None = None
    """When its restart policy starts it again (monotonic time); None: not due for one."""
    started: float = field(default_factory=time.monotonic)
    """When it was spawned (monotonic time)."""


def exit_text(code: int) -> str:
    """How a process ended, in words: `exited with code 1`, `killed by SIGKILL`."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


class Children:
    """Spawns one launcher's processes, restarts them by policy, and stops them.

    Args:
        spec: The run.
        local: The processes this launcher runs (the rest run on other machines).
        settings: The bus settings of each process.
        echo_logs: Forward the children's log lines to stderr.
        log: The launcher's logger (restarts are logged there).
        pin: Whether the loop's processes share one CPU leased for the run (`launch.placement`).
    """

    def __init__(
        self,
        spec: RunSpec,
        local: list[ProcessSpec],
        settings: Callable[[ProcessSpec], ZenohSettings],
        echo_logs: bool = True,
        log: logging.Logger = log,
        pin: PinPolicy = "measured",
    ) -> None:
        self.spec = spec
        self.local = local
        self.settings = settings
        self.echo_logs = echo_logs
        self.log = log
        self.pin = pin
        self.placement = Placement()
        """Each process's Zenoh threads, flags and CPU (`spawn_all` takes the CPU's lease)."""
        self._trial = PlacementTrial()
        self._steps: StepCounter | None = None
        """The lead world's steps, shared with it while the trial runs (None: no trial now)."""
        self.all: list[Child] = []
        """The children, in the order of `local` (a restarted one replaces its predecessor)."""
        self.restarts: collections.Counter[str] = collections.Counter()
        """Restarts so far per process."""
        self._quick: collections.Counter[str] = collections.Counter()
        """Restarts per process since it last ran for STABLE_S: the backoff's exponent."""
        self._state_dir: Path | None = None
        self._echo_lock = threading.Lock()

    # --- the state folder ---------------------------------------------------------------------

    def state_dir(self) -> Path:
        """The run's folder of restart state on this machine, made on first use."""
        if self._state_dir is None:
            self._state_dir = Path(tempfile.mkdtemp(prefix=f"becca-{self.spec.run}-"))
        return self._state_dir

    def done(self) -> None:
        """Deletes the run's restart state and gives its CPU back, once the processes are gone."""
        if self._steps is not None:
            self._steps.close()
            self._steps = None
        if self._state_dir is not None:
            shutil.rmtree(self._state_dir, ignore_errors=True)
        self.placement.release()

    # --- spawning -----------------------------------------------------------------------------

    def spawn_all(self) -> None:
        """Places every local process (`launch.placement`), then starts each."""
        self.placement = place(self.spec, self.local, self.pin)
        placed = self.placement
        if placed.trial:
            self._steps = StepCounter(self.state_dir() / STEPS_FILE, create=True)
            self.log.info(
                "the loop's processes start on CPU %d; its first seconds are timed both ways",
                placed.lease.cpu,
            )
        elif placed.lease is not None:
            self.log.info("the loop's processes run on CPU %d", placed.lease.cpu)
        for p in self.local:
            self.all.append(self.start(p))

    def tick_placement(self, now: float) -> None:
        """Drives the placement trial by the lead world's steps (`launch.placement_trial`).

        Moves the loop's processes between its CPU and the OS's placement as the trial says,
        and once it has decided, keeps the faster placement.
        """
        if self._steps is None:  # no trial, or it has decided
            return
        pinned = self._trial.tick(now, self._steps.read() + 1)
        if pinned is not None:
            where = self.placement.cpus(pinned)
            for c in self.all:
                if c.name in where:
                    set_affinity(c.proc.pid, where[c.name])
        result = self._trial.result
        if result is not None:
            cpu = self.placement.lease.cpu if self.placement.lease is not None else None
            self.placement.settle(result)
            self._steps.close()
            self._steps = None
            kept = f"keeps it on CPU {cpu}" if result.pinned else "leaves it to the OS"
            self.log.info("%s: the launcher %s", result.describe(), kept)

    def command(self, p: ProcessSpec, restart: bool = False) -> list[str]:
        """The command line of process `p`: the run's facts, then its own flags."""
        run = {"task": self.spec.task, "seed": self.spec.seed}
        if p.restart != "never":
            run["state_dir"] = self.state_dir() / p.name
        if restart:
            run["restarted"] = True
        placed = self.placement.args.get(p.name, {})
        flags = ProcessSpec(p.name, p.module, {**run, **placed, **p.args}).argv()  # the file's win
        return [
            sys.executable,
            "-m",
            p.module,
            "--run",
            self.spec.run,
            *self.settings(p).to_args(),
            *flags,
        ]

    def start(self, p: ProcessSpec, restart: bool = False) -> Child:
        """Spawns process `p` (its stderr pumped into the child's `tail`)."""
        env = dict(os.environ, PYTHONUNBUFFERED="1", **{LAUNCHER_PID_ENV: str(os.getpid())})
        env.setdefault("ZENOH_RUNTIME", self.placement.runtime[p.name])
        if self._steps is not None and p.module == LEAD_MODULE:
            env[STEP_COUNTER_ENV] = str(self.state_dir() / STEPS_FILE)
        cmd = self.command(p, restart)
        self.log.debug("spawning %s: %s", p.name, " ".join(cmd))
        proc = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env=env,
            start_new_session=True,
        )
        child = Child(p.name, proc)
        child.pump = threading.Thread(target=self._pump, args=(child,), daemon=True)
        child.pump.start()
        return child

    def _pump(self, child: Child) -> None:
        assert child.proc.stderr is not None
        for raw in child.proc.stderr:
            line = raw.decode(errors="replace").rstrip()
            child.tail.append(line)
            if self.echo_logs:
                with self._echo_lock:
                    write_line(line)

    # --- watching -----------------------------------------------------------------------------

    def dead(self) -> Child | None:
        """A child that died and that its restart policy does not start again.

        Restarts the others, each once its backoff has passed.
        """
        for i, c in enumerate(self.all):
            code = c.proc.poll()
            if code is None:
                continue
            p = self.spec.process(c.name)
            n = self.restarts[c.name]
            wanted = p.restart == "always" or (p.restart == "on-failure" and code != 0)
            if not wanted or n >= p.max_restarts:
                return c
            now = time.monotonic()
            if c.restart_at is None:
                if now - c.started >= STABLE_S:
                    self._quick[c.name] = 0
                c.restart_at = now + min(p.backoff_s * 2 ** self._quick[c.name], MAX_BACKOFF_S)
                if c.pump is not None:
                    c.pump.join(1.0)
                tail = "\n".join(f"    {line}" for line in list(c.tail)[-4:])
                self.log.warning(
                    "process %r (pid %d) %s; restarting it in %.1f s (restart %d of %d, policy %s)%s",
                    c.name,
                    c.proc.pid,
                    exit_text(code),
                    c.restart_at - now,
                    n + 1,
                    p.max_restarts,
                    p.restart,
                    f"; its last lines:\n{tail}" if tail else "",
                )
            elif now >= c.restart_at:
                self.restarts[c.name] += 1
                self._quick[c.name] += 1
                self.all[i] = self.start(p, restart=True)
                self.log.info("restarted %r as pid %d", c.name, self.all[i].proc.pid)
        return None

    def restarting(self) -> bool:
        """Whether a child is dead and waiting for its restart policy's backoff."""
        return any(c.restart_at is not None and c.proc.poll() is not None for c in self.all)

    def death_report(self, c: Child, when: str, steps: dict[str, Any]) -> str:
        """Why child `c` died: its exit, its restarts, the run's last steps and its last lines."""
        code = c.proc.wait()
        if c.pump is not None:
            c.pump.join(1.0)  # its last lines (a traceback) may still be in the pipe
        tail = "\n".join(f"    {line}" for line in list(c.tail)[-8:])
        n = self.restarts[c.name]
        again = f" after {n} restart{'s' if n > 1 else ''}" if n else ""
        return (
            f"process {c.name!r} (pid {c.proc.pid}) {exit_text(code)} {when}{again}"
            + f"; last step seen per process: {steps}"
            + (f"; its last lines:\n{tail}" if tail else "")
        )

    # --- stopping -----------------------------------------------------------------------------

    def stop(self, grace_s: float) -> None:
        """Waits up to `grace_s` for every child to exit; terminates the rest (SIGTERM, SIGKILL)."""
        deadline = time.monotonic() + grace_s
        for c in self.all:
            if c.proc.poll() is None:
                try:
                    c.proc.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    self.log.warning(
                        "process %r did not stop within %.0f s, terminating", c.name, grace_s
                    )
                    c.proc.terminate()
                    try:
                        c.proc.wait(TERMINATE_WAIT_S)
                    except subprocess.TimeoutExpired:
                        c.proc.kill()
                        c.proc.wait()

    def terminate(self, grace_s: float) -> None:
        """Sends SIGTERM to every child still running, then stops them as `stop` does."""
        for c in self.all:
            if c.proc.poll() is None:
                c.proc.terminate()
        self.stop(grace_s)

    def by_name(self) -> dict[str, Child]:
        """The current child of each process."""
        return {c.name: c for c in self.all}


def write_line(line: str) -> None:
    """Writes one child's log line to stderr, above the progress bar if there is one."""
    try:
        from tqdm import tqdm

        tqdm.write(line, file=sys.stderr)
    except Exception:
        print(line, file=sys.stderr)
