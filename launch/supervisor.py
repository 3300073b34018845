"""The supervisor: starts a run's processes, gates the start, follows the run, and stops it.

It gates the start on every process's liveliness token, sends `start` until the first reward
shows the loop is closed, and follows the run from the processes' stats: the world's last step
is the progress bar, and when it stops moving for `stall_timeout_s` the run has stalled. Its
processes are a `Children` (`launch/children.py`: spawn, restart with backoff, state folder),
what it sees of the run a `RunWatch` (`launch/watch.py`); the launcher of every other machine
(`launch/machine_launcher.py`) is built of the same two parts.

It is a Zenoh peer too: it listens on a loopback port and every child connects there, so the
children find each other by gossip with no router and no multicast. If any child dies before
the run is done, or the run stops making progress, the supervisor names the process and the
reason, stops the rest and raises `RunFailed`.

Across machines (`SupervisorConfig.machine`), it spawns only its own machine's processes, on
that machine's endpoints from the launch file, and waits for the others' liveliness tokens as
well: machine launchers start and watch the processes elsewhere. A remote process whose token
goes away mid-run fails the run like a local one that dies.

A process with a restart policy comes back where its previous self stopped: its launcher gives
it a state folder for the run (deleted at its end), where the world keeps its command journal
and the reward calculator its ledger; a restarted agent resumes from its checkpoint, a
restarted recorder writes a new file beside its first.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from runtime.zenoh_config import ZenohSettings, build_config
from schemas.errors import BeccaError
from schemas.keys import RunKeys
from schemas.messages import Control, Reward, encode

from .auth import as_user
from .children import Children
from .launchfile import ProcessSpec, RunSpec
from .machines import all_machines_key, launcher_settings, machine_key
from .placement import PinPolicy
from .watch import RunWatch

__all__ = ["Supervisor", "RunFailed", "SupervisorConfig"]

log = logging.getLogger("supervisor")

START_RESEND_S = 0.25
"""Re-send period of `start` until the first reward shows the loop is closed."""
FAILURE_GRACE_S = 2.0
"""After a failure, how long the other processes get to stop before they are terminated."""
PAUSE_WARN_S = 2.0
"""Time without a new step after which the supervisor says the run is paused (a cut link,
a busy machine), long before it fails it on the stall timeout."""


class RunFailed(BeccaError, RuntimeError):
    """A process of the run died, never came up, or the run stalled."""


@dataclass
class SupervisorConfig:
    """How a launcher (the supervisor, or a machine's launcher) runs a spec."""

    zenoh: ZenohSettings | None = None
    """Bus settings for every process; None: the embedded loopback default."""
    ready_timeout_s: float = 30.0
    """Longest wait for every process's liveliness token."""
    stall_timeout_s: float = 15.0
    """Longest time without a new step (the world's `last_step` in its stats) before the run
    is declared stalled."""
    stop_timeout_s: float = 10.0
    """Grace after `stop` before a process is terminated."""
    progress: bool = True
    """Show a progress bar on stderr."""
    echo_logs: bool = True
    """Forward the children's log lines to stderr."""
    machine: str | None = None
    """Start only this machine's processes, on its endpoints from the launch file, and wait for
    the other machines' too; None: every process here, on the embedded loopback default."""
    pin: PinPolicy = "measured"
    """Whether the lockstep loop's processes share one CPU of this machine, leased for the run so
    that concurrent runs take different ones: where the run times faster that way, always, or
    never (`launch.placement`)."""


def process_settings(
    spec: RunSpec, kids: ZenohSettings, machine: str | None
) -> Callable[[ProcessSpec], ZenohSettings]:
    """The bus settings of each process a launcher starts.

    Across machines with [auth], each process joins as its own user, from its machine's file.
    """

    def settings(p: ProcessSpec) -> ZenohSettings:
        return kids if machine is None else as_user(spec, kids, p.name, machine)

    return settings


class Supervisor:
    """Runs one `RunSpec` to completion; use `run()`."""

    def __init__(self, spec: RunSpec, cfg: SupervisorConfig | None = None) -> None:
        self.spec = spec
        self.cfg = cfg or SupervisorConfig()
        self.keys = RunKeys(spec.run)
        self.local: list[ProcessSpec] = (
            spec.processes if self.cfg.machine is None else spec.on(self.cfg.machine)
        )
        """The processes this launcher spawns; the rest run on other machines."""
        self.own, kids = launcher_settings(spec, self.cfg.machine, self.cfg.zenoh)
        self.children = Children(
            spec,
            self.local,
            process_settings(spec, kids, self.cfg.machine),
            self.cfg.echo_logs,
            pin=self.cfg.pin,
        )
        self.watch = RunWatch(self.keys)
        self.machines_alive: set[str] = set()
        self.machines_seen: set[str] = set()
        self.first_reward = threading.Event()
        self.done = threading.Event()
        self._lock = threading.Lock()

    @property
    def final_stats(self) -> dict[str, dict[str, Any]]:
        """The stats each process sent as it exited."""
        return self.watch.final_stats

    # --- bus ----------------------------------------------------------------------------------

    def _on_machine(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.machines_alive.add(name)
                self.machines_seen.add(name)
            else:
                self.machines_alive.discard(name)

    def _on_reward(self, sample: zenoh.Sample) -> None:
        """Only the first reward matters here: it shows the loop is closed."""
        if self.watch.decode(sample, Reward) is not None:
            self.first_reward.set()

    def _on_control(self, sample: zenoh.Sample) -> None:
        msg = self.watch.decode(sample, Control)
        if msg is not None and msg.kind == "done" and msg.sender == "world":
            self.done.set()

    # --- other machines -----------------------------------------------------------------------

    def _remote(self) -> list[ProcessSpec]:
        local = {p.name for p in self.local}
        return [p for p in self.spec.processes if p.name not in local]

    def _vanished(self) -> ProcessSpec | None:
        """A process of another machine whose liveliness token went away."""
        with self.watch.lock:
            for p in self._remote():
                if p.restart != "never":
                    continue  # its machine restarts it, or leaves the bus when it gives up
                if p.name in self.watch.ever_alive and p.name not in self.watch.alive:
                    return p
        return None

    def _machine_gone(self) -> str | None:
        """Another machine whose launcher left the bus."""
        with self._lock:
            gone = self.machines_seen - self.machines_alive - {self.cfg.machine}
        return min(gone) if gone else None

    def _vanish_report(self, p: ProcessSpec, when: str) -> str:
        st = self.watch.stats_of(p.name)
        return (
            f"process {p.name!r} on machine {p.machine!r} (pid {st.get('pid', '?')} on"
            f" {st.get('host', '?')}) left the bus (liveliness token gone) {when}"
            f"; last step seen per process: {self.watch.steps()}"
        )

    # --- the run ------------------------------------------------------------------------------

    def _pause_report(self, n: int, for_s: float) -> str:
        missing = sorted(self.watch.missing({p.name for p in self.spec.processes}))
        return (
            f"run paused at step {n}: no new step for {for_s:.1f} s"
            + (f"; not on the bus: {missing}" if missing else "")
            + f"; last step seen per process: {self.watch.steps()}; the run fails after"
            f" {self.cfg.stall_timeout_s:g} s without progress"
        )

    def _stall_diagnosis(self) -> str:
        return (
            f"no progress for {self.cfg.stall_timeout_s:g} s; last step seen per process:"
            f" {self.watch.steps()}"
        )

    def run(self) -> dict[str, Any]:
        """Runs the spec; returns the summary, or raises `RunFailed` (KeyboardInterrupt on SIGINT)."""
        t_launch = time.monotonic()
        with zenoh.open(build_config(self.own)) as session:
            token = None  # held: a dropped token is withdrawn
            if self.cfg.machine is not None:
                token = session.liveliness().declare_token(machine_key(self.keys, self.cfg.machine))
                session.liveliness().declare_subscriber(
                    all_machines_key(self.keys), self._on_machine, history=True
                )
            self.watch.follow(session)
            reward_sub = session.declare_subscriber(
                self.keys.wire(self.keys.reward), self._on_reward
            )
            session.declare_subscriber(self.keys.control, self._on_control)
            control = session.declare_publisher(
                self.keys.control, congestion_control=zenoh.CongestionControl.BLOCK
            )
            seq = iter(range(1 << 62))

            def send(kind: str, **body: Any) -> None:
                msg = Control(
                    run=self.spec.run, step=0, sender="supervisor", seq=next(seq), kind=kind, **body
                )
                control.put(encode(msg))

            try:
                self.children.spawn_all()
                self._wait_ready()
                t_ready = time.monotonic()
                log.info(
                    "all %d processes alive after %.2f s; starting %d steps",
                    len(self.spec.processes),
                    t_ready - t_launch,
                    self.spec.steps,
                )
                t_first, t_done = self._step_loop(send, t_launch, reward_sub)
                send("stop", reason="end of run")
            except BaseException as e:
                send("stop", reason=f"supervisor stopping: {type(e).__name__}")
                self.children.stop(FAILURE_GRACE_S)
                self.children.done()
                raise
            self.children.stop(self.cfg.stop_timeout_s)
            self.children.done()
            self._warn_unclean_exits()
            self._wait_final_stats()
            del token
        return self._summary(t_launch, t_ready, t_first, t_done)

    def _warn_unclean_exits(self) -> None:
        """Logs each process that exited non-zero after the last step, with its last lines.

        The run still counts, but a traceback at exit (a resource freed badly, a file not
        finished) must not go unseen.
        """
        for c in self.children.all:
            if c.proc.returncode != 0:
                report = self.children.death_report(c, "after the last step", self.watch.steps())
                log.warning("%s", report)

    def _wait_ready(self) -> None:
        names = {p.name for p in self.spec.processes}
        deadline = time.monotonic() + self.cfg.ready_timeout_s
        while True:
            missing = self.watch.missing(names)
            if not missing:
                return
            dead = self.children.dead()
            if dead is not None:
                raise RunFailed(
                    self.children.death_report(dead, "before the run started", self.watch.steps())
                )
            if time.monotonic() > deadline:
                where = {self.spec.process(n).machine for n in missing} - {self.cfg.machine}
                hint = (
                    f" (is `becca launch {self.spec.source} --machine NAME` running on"
                    f" {', '.join(sorted(where))}, and can it reach this machine?)"
                    if self.cfg.machine is not None and where
                    else ""
                )
                raise RunFailed(
                    f"processes {sorted(missing)} never came up within {self.cfg.ready_timeout_s:g} s"
                    + hint
                )
            time.sleep(0.005)

    def _progress_numbers(self) -> tuple[int, float | None]:
        """Steps done (the world's last step) and the recent mean reward, from the stats."""
        with self.watch.lock:
            world = self.watch.latest_stats.get("world", {})
            reward = self.watch.latest_stats.get("reward", {})
        return int(world.get("last_step", -1)) + 1, reward.get("recent_mean_reward")

    def _step_loop(self, send: Any, t_launch: float, reward_sub: Any) -> tuple[float, float]:
        bar = _progress(self.spec.steps, self.cfg.progress)
        last_sent = 0.0
        last_n, last_change = 0, time.monotonic()
        paused = False
        t_first: float | None = None
        try:
            while not self.done.wait(0.02):
                now = time.monotonic()
                if t_first is None:
                    if self.first_reward.is_set():
                        t_first = now
                        reward_sub.undeclare()  # the supervisor stays off the per-step path
                        log.info("first step %.2f s after launch", now - t_launch)
                    elif now - last_sent > START_RESEND_S:
                        send("start", seed=self.spec.seed, steps=self.spec.steps)
                        last_sent = now
                self.children.tick_placement(now)
                n, recent = self._progress_numbers()
                if n != last_n:
                    if paused:
                        paused = False
                        log.info("run resumed at step %d after %.1f s", n, now - last_change)
                    last_n, last_change = n, now
                    if bar is not None:
                        bar.update(n - bar.n)
                        if recent is not None:
                            bar.set_postfix_str(
                                f"mean reward (last 100) {recent:+.3f}", refresh=False
                            )
                elif self.children.restarting():
                    last_change = now  # waiting out a restart's backoff is not a stall
                elif now - last_change > self.cfg.stall_timeout_s:
                    raise RunFailed(self._stall_diagnosis())
                elif t_first is not None and not paused and now - last_change > PAUSE_WARN_S:
                    paused = True
                    log.warning("%s", self._pause_report(n, now - last_change))
                dead = self.children.dead()
                if dead is not None and not self.done.is_set():
                    raise RunFailed(
                        self.children.death_report(dead, f"at step {n}", self.watch.steps())
                    )
                gone = self._vanished()
                if gone is not None and not self.done.is_set():
                    raise RunFailed(self._vanish_report(gone, f"at step {n}"))
                machine = self._machine_gone()
                if machine is not None and not self.done.is_set():
                    raise RunFailed(
                        f"the launcher of machine {machine!r} left the bus at step {n}"
                        " (see its log for why)"
                    )
            if bar is not None:
                bar.update(self.spec.steps - bar.n)
        finally:
            if bar is not None:
                bar.close()
        return (t_first if t_first is not None else time.monotonic()), time.monotonic()

    def _wait_final_stats(self, timeout_s: float = 2.0) -> None:
        deadline = time.monotonic() + timeout_s
        names = {p.name for p in self.spec.processes}
        while time.monotonic() < deadline:
            with self.watch.lock:
                if names <= self.watch.final_stats.keys():
                    return
            time.sleep(0.01)
        log.warning("no final stats from %s", sorted(names - self.watch.final_stats.keys()))

    def _summary(
        self, t_launch: float, t_ready: float, t_first: float, t_done: float
    ) -> dict[str, Any]:
        steps = self.spec.steps
        ledger = self.watch.stats_of("reward")
        agent = self.watch.stats_of("agent")
        n = ledger.get("rewards", 0)
        return {
            "run": self.spec.run,
            "task": self.spec.task,
            "agent": agent.get("agent"),
            "steps": steps,
            "seed": self.spec.seed,
            "score": ledger.get("score"),
            "mean_reward": ledger["reward_sum"] / n if n else None,
            "rewards_received": n,
            "reward_digest": ledger.get("reward_digest"),
            # a trainer as the reward stage (becca run --trainer): its clicks and rule tally
            "trainer": {
                k.removeprefix("trainer_"): v for k, v in ledger.items() if k.startswith("trainer_")
            }
            or None,
            "steps_per_s": round(steps / max(t_done - t_first, 1e-9), 1),
            "startup_s": round(t_ready - t_launch, 3),
            "first_step_s": round(t_first - t_launch, 3),
            "wall_s": round(t_done - t_launch, 3),
            "processes": process_summary(self.spec, self.children, self.watch, self.cfg.machine),
            "placement": self.children.placement.summary(),
            "restarts": dict(self.children.restarts),
            "rejected": {
                name: st.get("rejected", {}) for name, st in sorted(self.final_stats.items())
            },
            "checkpoint": agent.get("checkpoint"),
            "timing": {
                name: st["timing"]
                for name, st in sorted(self.final_stats.items())
                if "timing" in st
            },
            "supervisor": {"pid": os.getpid(), "rejected": dict(self.watch.rejected)},
        }


def process_summary(
    spec: RunSpec, children: Children, watch: RunWatch, machine: str | None
) -> list[dict[str, Any]]:
    """Name, pid and exit code of every process of the run.

    Across machines, a remote process's pid comes from its stats, with its machine and host.
    """
    if machine is None:
        return [
            {"name": c.name, "pid": c.proc.pid, "exit_code": c.proc.returncode}
            for c in children.all
        ]
    mine = children.by_name()
    out = []
    for p in spec.processes:
        c = mine.get(p.name)
        stats = watch.stats_of(p.name)
        out.append(
            {
                "name": p.name,
                "machine": p.machine,
                "host": stats.get("host"),
                "pid": c.proc.pid if c else stats.get("pid"),
                "exit_code": c.proc.returncode if c else None,
            }
        )
    return out


def _progress(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", file=sys.stderr, dynamic_ncols=True, mininterval=0.2)
