"""The supervisor: starts a run's processes, watches them, and stops them all at the end.

It gates the start on every process's liveliness token, and follows the run from stats.

It is a Zenoh peer too: it listens on a loopback port and every child connects there, so the
children find each other by gossip with no router and no multicast. If any child dies before
the run is done, or the run stops making progress, the supervisor names the process and the
reason, stops the rest and raises `RunFailed`.

Across machines (`SupervisorConfig.machine`), it spawns only its own machine's processes, on
that machine's endpoints from the launch file, and waits for the others' liveliness tokens as
well: machine agents (`launch/machine_agent.py`) start and watch the processes elsewhere. A
remote process whose token goes away mid-run fails the run like a local one that dies.

A process with a restart policy comes back where its previous self stopped: the launcher keeps
a state folder for the run (deleted at its end) and gives the world its command journal and the
reward calculator its ledger there; a restarted agent resumes from its checkpoint, a restarted
recorder writes a new file beside its first.
"""

from __future__ import annotations

import collections
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

import zenoh

from runtime.zenoh_config import ZenohSettings, build_config
from schemas.errors import BeccaError, MessageRejected
from schemas.keys import RunKeys
from schemas.messages import Control, Message, Reward, Stats, decode, encode

from .auth import as_user
from .launchfile import ProcessSpec, RunSpec
from .machines import all_machines_key, machine_key, machine_settings

__all__ = ["Supervisor", "RunFailed", "SupervisorConfig"]

M = TypeVar("M", bound=Message)
log = logging.getLogger("supervisor")

START_RESEND_S = 0.25
"""Re-send period of `start` until the first reward shows the loop is closed."""
ZENOH_RUNTIME = "(app: (worker_threads: 1), acc: (worker_threads: 1), tx: (worker_threads: 1), rx: (worker_threads: 1), net: (worker_threads: 1))"
"""One Zenoh worker thread per pool in each child: fewer thread hand-offs per message (~10% more
steps/s on 2 cores); a user's own ZENOH_RUNTIME wins."""
FAILURE_GRACE_S = 2.0
"""After a failure, how long the other processes get to stop before they are terminated."""
PAUSE_WARN_S = 2.0
"""Time without a new step after which the supervisor says the run is paused (a cut link,
a busy machine), long before it fails it on the stall timeout."""
MAX_BACKOFF_S = 30.0
"""Longest wait before a restart, however many came before."""
TAIL_LINES = 20
"""Lines of a child's stderr kept to explain its death."""
STATE_FILES = {
    "world_procs.nodes.world": "journal",
    "world_procs.nodes.reward": "ledger",
    "world_procs.trainer.node": "ledger",  # the reward stage with a trainer's clicks
}
"""Module → the flag naming the file it journals its state to when it may be restarted."""
RECORDER = "recorder.node"
"""The recorder's module: restarted, it is told to keep its first file (`--resume`)."""


class RunFailed(BeccaError, RuntimeError):
    """A process of the run died, never came up, or the run stalled."""


@dataclass
class SupervisorConfig:
    """How the supervisor runs a spec."""

    zenoh: ZenohSettings | None = None
    """Bus settings for every process; None: the embedded loopback default."""
    ready_timeout_s: float = 30.0
    """Longest wait for every process's liveliness token."""
    stall_timeout_s: float = 15.0
    """Longest time without a new reward before the run is declared stalled."""
    stop_timeout_s: float = 10.0
    """Grace after `stop` before a process is terminated."""
    progress: bool = True
    """Show a progress bar on stderr."""
    echo_logs: bool = True
    """Forward the children's log lines to stderr."""
    machine: str | None = None
    """Start only this machine's processes, on its endpoints from the launch file, and wait for
    the other machines' too; None: every process here, on the embedded loopback default."""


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


def free_port() -> int:
    """A TCP port on loopback that is free right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _exit_text(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


class Supervisor:
    """Runs one `RunSpec` to completion; use `run()`."""

    def __init__(self, spec: RunSpec, cfg: SupervisorConfig | None = None) -> None:
        self.spec = spec
        self.cfg = cfg or SupervisorConfig()
        self.keys = RunKeys(spec.run)
        self.children: list[Child] = []
        self.local: list[ProcessSpec] = (
            spec.processes if self.cfg.machine is None else spec.on(self.cfg.machine)
        )
        """The processes this launcher spawns; the rest run on other machines."""
        self.alive: set[str] = set()
        self.ever_alive: set[str] = set()
        self.restarts: collections.Counter[str] = collections.Counter()
        """Restarts so far per local process."""
        self.machines_alive: set[str] = set()
        self.machines_seen: set[str] = set()
        self._kids = ZenohSettings()
        self.first_reward = threading.Event()
        self.final_stats: dict[str, dict[str, Any]] = {}
        self.latest_stats: dict[str, dict[str, Any]] = {}
        self.rejected: collections.Counter[str] = collections.Counter()
        self.done = threading.Event()
        self.interrupted = threading.Event()
        self._lock = threading.Lock()
        self._echo_lock = threading.Lock()
        self._state_dir: Path | None = None

    def state_dir(self) -> Path:
        """The run's folder of restart state on this machine, made on first use."""
        if self._state_dir is None:
            self._state_dir = Path(tempfile.mkdtemp(prefix=f"becca-{self.spec.run}-"))
        return self._state_dir

    def remove_state(self) -> None:
        """Deletes the run's restart state once the launcher is done with its processes."""
        if self._state_dir is not None:
            shutil.rmtree(self._state_dir, ignore_errors=True)

    # --- bus ----------------------------------------------------------------------------------

    def _settings(self) -> tuple[ZenohSettings, ZenohSettings]:
        """Settings for the supervisor's own session and for the children's."""
        if self.cfg.machine is not None:
            own, kids = machine_settings(self.spec, self.cfg.machine)
            if self.cfg.zenoh is not None and self.cfg.zenoh.config_file is not None:
                file = (
                    self.cfg.zenoh.config_file
                )  # e.g. TLS settings, under the machine's endpoints
                own, kids = replace(own, config_file=file), replace(kids, config_file=file)
            return own, kids
        if self.cfg.zenoh is not None:
            return self.cfg.zenoh, self.cfg.zenoh
        port = free_port()
        own = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
        kids = ZenohSettings(
            connect=(f"tcp/127.0.0.1:{port}",), listen=("tcp/127.0.0.1:0",), multicast=False
        )
        return own, kids

    def _on_alive(self, sample: zenoh.Sample) -> None:
        name = self.keys.process_of_alive(str(sample.key_expr))
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
                self.ever_alive.add(name)
            else:
                self.alive.discard(name)

    def _on_machine(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.machines_alive.add(name)
                self.machines_seen.add(name)
            else:
                self.machines_alive.discard(name)

    def _decode(self, sample: zenoh.Sample, cls: type[M]) -> M | None:
        """The sample as a `cls` message of this run; a bad one is counted and gives None."""
        try:
            msg = decode(sample.payload.to_bytes(), cls)
        except MessageRejected as e:
            self.rejected[e.reason] += 1
            return None
        return msg if msg.run == self.spec.run else None

    def _on_reward(self, sample: zenoh.Sample) -> None:
        """Only the first reward matters here: it shows the loop is closed."""
        if self._decode(sample, Reward) is not None:
            self.first_reward.set()

    def _on_stats(self, sample: zenoh.Sample) -> None:
        msg = self._decode(sample, Stats)
        if msg is None:
            return
        with self._lock:
            self.latest_stats[msg.sender] = msg.values
            if msg.values.get("final"):
                self.final_stats[msg.sender] = msg.values

    def _on_control(self, sample: zenoh.Sample) -> None:
        msg = self._decode(sample, Control)
        if msg is not None and msg.kind == "done" and msg.sender == "world":
            self.done.set()

    # --- children -----------------------------------------------------------------------------

    def _spawn(self, kids: ZenohSettings) -> None:
        self._kids = kids
        for p in self.local:
            self.children.append(self._start(p))

    def _start(self, p: ProcessSpec, restart: bool = False) -> Child:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        env.setdefault("ZENOH_RUNTIME", ZENOH_RUNTIME)
        extra: dict[str, Any] = {"task": self.spec.task}
        if p.name == "agent":
            extra["seed"] = self.spec.seed
            if restart and "save_to" in p.args:
                extra["resume"] = True  # a restarted agent goes on from its last checkpoint
        if p.restart != "never" and p.module in STATE_FILES:
            extra[STATE_FILES[p.module]] = self.state_dir() / f"{p.name}.journal"
        if restart and p.module == RECORDER:
            extra["resume"] = True
        args = {**extra, **p.args}
        spec = replace(p, args=args)
        cmd = [
            sys.executable,
            "-m",
            p.module,
            "--run",
            self.spec.run,
            *self._kid_settings(p).to_args(),
            *spec.argv(),
        ]
        log.debug("spawning %s: %s", p.name, " ".join(cmd))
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

    def _kid_settings(self, p: ProcessSpec) -> ZenohSettings:
        """The bus settings of process `p`: across machines with [auth], as its own user."""
        if self.cfg.machine is None:
            return self._kids
        return as_user(self.spec, self._kids, p.name)

    def _pump(self, child: Child) -> None:
        assert child.proc.stderr is not None
        for raw in child.proc.stderr:
            line = raw.decode(errors="replace").rstrip()
            child.tail.append(line)
            if self.cfg.echo_logs:
                with self._echo_lock:
                    _write_line(line)

    def _dead(self) -> Child | None:
        """A child that died and that its restart policy does not start again.

        Restarts the others, each once its backoff has passed.
        """
        for i, c in enumerate(self.children):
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
                c.restart_at = now + min(p.backoff_s * 2**n, MAX_BACKOFF_S)
                if c.pump is not None:
                    c.pump.join(1.0)
                tail = "\n".join(f"    {line}" for line in list(c.tail)[-4:])
                log.warning(
                    "process %r (pid %d) %s; restarting it in %.1f s (restart %d of %d, policy %s)%s",
                    c.name,
                    c.proc.pid,
                    _exit_text(code),
                    c.restart_at - now,
                    n + 1,
                    p.max_restarts,
                    p.restart,
                    f"; its last lines:\n{tail}" if tail else "",
                )
            elif now >= c.restart_at:
                self.restarts[c.name] += 1
                self.children[i] = self._start(p, restart=True)
                log.info("restarted %r as pid %d", c.name, self.children[i].proc.pid)
        return None

    def _remote(self) -> list[ProcessSpec]:
        local = {p.name for p in self.local}
        return [p for p in self.spec.processes if p.name not in local]

    def _vanished(self) -> ProcessSpec | None:
        """A process of another machine whose liveliness token went away."""
        with self._lock:
            for p in self._remote():
                if p.restart != "never":
                    continue  # its machine restarts it, or leaves the bus when it gives up
                if p.name in self.ever_alive and p.name not in self.alive:
                    return p
        return None

    def _machine_gone(self) -> str | None:
        """Another machine whose launcher left the bus."""
        with self._lock:
            gone = self.machines_seen - self.machines_alive - {self.cfg.machine}
        return min(gone) if gone else None

    def _vanish_report(self, p: ProcessSpec, when: str) -> str:
        with self._lock:
            st = self.latest_stats.get(p.name, {})
            steps = {n: s.get("last_step") for n, s in self.latest_stats.items()}
        return (
            f"process {p.name!r} on machine {p.machine!r} (pid {st.get('pid', '?')} on"
            f" {st.get('host', '?')}) left the bus (liveliness token gone) {when}"
            f"; last step seen per process: {steps}"
        )

    def _death_report(self, c: Child, when: str) -> str:
        code = c.proc.wait()
        if c.pump is not None:
            c.pump.join(1.0)  # its last lines (a traceback) may still be in the pipe
        tail = "\n".join(f"    {line}" for line in list(c.tail)[-8:])
        with self._lock:
            steps = {n: st.get("last_step") for n, st in self.latest_stats.items()}
        n = self.restarts[c.name]
        again = f" after {n} restart{'s' if n > 1 else ''}" if n else ""
        return (
            f"process {c.name!r} (pid {c.proc.pid}) {_exit_text(code)} {when}{again}"
            + f"; last step seen per process: {steps}"
            + (f"; its last lines:\n{tail}" if tail else "")
        )

    def _stop_children(self, grace_s: float | None = None) -> None:
        grace_s = self.cfg.stop_timeout_s if grace_s is None else grace_s
        deadline = time.monotonic() + grace_s
        for c in self.children:
            if c.proc.poll() is None:
                try:
                    c.proc.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    log.warning(
                        "process %r did not stop within %.0f s, terminating", c.name, grace_s
                    )
                    c.proc.terminate()
                    try:
                        c.proc.wait(3)
                    except subprocess.TimeoutExpired:
                        c.proc.kill()
                        c.proc.wait()

    # --- the run ------------------------------------------------------------------------------

    def _pause_report(self, n: int, for_s: float) -> str:
        with self._lock:
            missing = sorted({p.name for p in self.spec.processes} - self.alive)
            steps = {name: st.get("last_step") for name, st in self.latest_stats.items()}
        return (
            f"run paused at step {n}: no new step for {for_s:.1f} s"
            + (f"; not on the bus: {missing}" if missing else "")
            + f"; last step seen per process: {steps}; the run fails after"
            f" {self.cfg.stall_timeout_s:g} s without progress"
        )

    def _stall_diagnosis(self) -> str:
        with self._lock:
            steps = {n: s.get("last_step") for n, s in self.latest_stats.items()}
        return (
            f"no progress for {self.cfg.stall_timeout_s:g} s; last step seen per process: {steps}"
        )

    def run(self) -> dict[str, Any]:
        """Runs the spec; returns the summary, or raises `RunFailed` (KeyboardInterrupt on SIGINT)."""
        t_launch = time.monotonic()
        own, kids = self._settings()
        with zenoh.open(build_config(own)) as session:
            token = None  # held: a dropped token is withdrawn
            if self.cfg.machine is not None:
                token = session.liveliness().declare_token(machine_key(self.keys, self.cfg.machine))
                session.liveliness().declare_subscriber(
                    all_machines_key(self.keys), self._on_machine, history=True
                )
            session.liveliness().declare_subscriber(
                self.keys.all_alive, self._on_alive, history=True
            )
            reward_sub = session.declare_subscriber(self.keys.reward, self._on_reward)
            session.declare_subscriber(self.keys.all_stats, self._on_stats)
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
                self._spawn(kids)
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
                self._stop_children(FAILURE_GRACE_S)
                self.remove_state()
                raise
            self._stop_children()
            self.remove_state()
            self._wait_final_stats()
            del token
        return self._summary(t_launch, t_ready, t_first, t_done)

    def _wait_ready(self) -> None:
        names = {p.name for p in self.spec.processes}
        deadline = time.monotonic() + self.cfg.ready_timeout_s
        while True:
            with self._lock:
                missing = names - self.alive
            if not missing:
                return
            dead = self._dead()
            if dead is not None:
                raise RunFailed(self._death_report(dead, "before the run started"))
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
        """Steps done and the recent mean reward, from the processes' stats."""
        with self._lock:
            world = self.latest_stats.get("world", {})
            reward = self.latest_stats.get("reward", {})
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
                elif now - last_change > self.cfg.stall_timeout_s:
                    raise RunFailed(self._stall_diagnosis())
                elif t_first is not None and not paused and now - last_change > PAUSE_WARN_S:
                    paused = True
                    log.warning("%s", self._pause_report(n, now - last_change))
                dead = self._dead()
                if dead is not None and not self.done.is_set():
                    raise RunFailed(self._death_report(dead, f"at step {n}"))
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
            with self._lock:
                if names <= self.final_stats.keys():
                    return
            time.sleep(0.01)
        log.warning("no final stats from %s", sorted(names - self.final_stats.keys()))

    def _summary(
        self, t_launch: float, t_ready: float, t_first: float, t_done: float
    ) -> dict[str, Any]:
        steps = self.spec.steps
        ledger = self.final_stats.get("reward", {})
        n = ledger.get("rewards", 0)
        agent = self.spec.process("agent").args.get("agent", "becca")
        return {
            "run": self.spec.run,
            "world": self.spec.task,
            "agent": agent,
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
            "processes": self._process_summary(),
            "restarts": dict(self.restarts),
            "rejected": {
                name: st.get("rejected", {}) for name, st in sorted(self.final_stats.items())
            },
            "checkpoint": self.spec.process("agent").args.get("save_to"),
            "supervisor": {"pid": os.getpid(), "rejected": dict(self.rejected)},
        }

    def _process_summary(self) -> list[dict[str, Any]]:
        """Name, pid and exit code of every process (a remote one: its pid from its stats)."""
        if self.cfg.machine is None:
            return [
                {"name": c.name, "pid": c.proc.pid, "exit_code": c.proc.returncode}
                for c in self.children
            ]
        mine = {c.name: c for c in self.children}
        out = []
        for p in self.spec.processes:
            c = mine.get(p.name)
            stats = self.final_stats.get(p.name) or self.latest_stats.get(p.name, {})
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


def _write_line(line: str) -> None:
    try:
        from tqdm import tqdm

        tqdm.write(line, file=sys.stderr)
    except Exception:
        print(line, file=sys.stderr)


def _progress(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", file=sys.stderr, dynamic_ncols=True, mininterval=0.2)
