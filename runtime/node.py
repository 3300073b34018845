"""The per-process node runtime every process of a run is built on.

A `Node` opens the Zenoh session, declares reliable publishers (blocking congestion control, so
a slow reader slows the writer instead of losing steps), decodes and validates every incoming
message (a bad one is logged, counted by reason and dropped; the process keeps running),
serialises handlers under one lock, announces the process with a liveliness token once it is
ready, publishes its stats twice a second (`STATS_PERIOD_S`) and at exit, and stops cleanly on
SIGINT/SIGTERM.

Every message but the stats goes through the node's send gate (`runtime.gate`): it goes out at
once when every process the run expects is on the bus and the readers keep up, else the main
thread (`run_forever`) sends it when they do, so no handler ever waits on a put. A lockstep
message goes on its wire key to the loop's processes and in the process's next batch to the
readers (`runtime.batch`). A process with a state folder keeps there what the readers may not
have yet (its batches in progress, and its last message of each other stream and of each
lockstep one too large for a batch: `runtime.lastsent`), and the one that replaces it hands
that to the readers before it sends anything of its own.

On the fast loop's single Zenoh thread (`launch.placement`) a handler's puts go on the wire
once it returns, so work that need not delay them (the agent's learning after its action) is
handed to `after`: the main thread runs it while Zenoh sends, or the next handler runs it first.
"""

from __future__ import annotations

import collections
import logging
import os
import signal
import socket
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import zenoh

from schemas.errors import MessageRejected
from schemas.fast_decode import build_decoder
from schemas.interface import Interface
from schemas.keys import RunKeys
from schemas.layout import Layout, layout_for
from schemas.messages import Control, Message, RunInterface, Stats, decode, encode

from .affinity import pin_to
from .batch import BATCH_EVERY_S, BATCH_MAX_BYTES, ReaderBatch
from .gate import SendGate, window_steps
from .lastsent import LastSent
from .step_counter import StepCounter
from .threadstate import keep_thread_state
from .timing import Timings, cpu_and_wakeups, zenoh_threads
from .zenoh_config import ZenohSettings, build_config

__all__ = ["LAUNCHER_PID_ENV", "Node", "NodeConfig", "Publisher", "configure_logging"]

M = TypeVar("M", bound=Message)

STATS_PERIOD_S = 0.5
"""How often a process reports its health on the bus (the progress bar follows it)."""
REJECT_LOG_FIRST = 5
"""Rejections of one reason on one key logged in full before logging every REJECT_LOG_EVERY-th."""
REJECT_LOG_EVERY = 1000
INTERFACE_QUERY_S = 1.0
"""Longest wait for one answer to the interface query; the query is repeated until one comes."""
INTERFACE_LOG_EVERY_S = 10.0
"""How often a process still waiting for the run's interface says so."""
LAUNCHER_PID_ENV = "BECCA_LAUNCHER_PID"
"""The launcher's pid, in the environment of each process it starts. A process whose parent is
no longer that pid has lost its launcher (SIGKILLed, crashed): it stops as on SIGTERM, so a
killed launcher leaves no run behind it still stepping and taking the machine's CPUs."""


def _take_launcher_pid() -> int | None:
    """The pid of the launcher that started this process, if one did.

    It leaves the environment here, so a process this one starts is not taken for the
    launcher's own.
    """
    value = os.environ.pop(LAUNCHER_PID_ENV, "")
    return int(value) if value.isdigit() else None


def configure_logging(process: str, level: str = "INFO") -> logging.Logger:
    """One line per event, on stderr, named after the process."""
    logging.basicConfig(
        level=level.upper(),
        format=f"%(asctime)s.%(msecs)03d {process} %(levelname)s %(message)s",
        datefmt="%H:%M:%S",
    )
    return logging.getLogger(process)


@dataclass
class NodeConfig:
    """What every process of a run needs to join it, and what its launcher tells every process.

    The launcher (the supervisor, or a machine's launcher) gives every process the run's id,
    task and seed, and a process it starts again by its restart policy `--restarted` and a
    state folder; it knows no process's own flags.
    """

    run: str = "demo"
    """Run id: the key prefix `becca/<run>` that isolates this run's traffic."""
    task: str = ""
    """The run's task (the launch file's `[run] task`): the world's processes make its parts;
    the others know no world and at most record its name (the recorder)."""
    seed: int = 0
    """The run's seed: a process that draws random numbers (the agent) seeds them from it."""
    zenoh: ZenohSettings = field(default_factory=ZenohSettings)
    """How to join the bus."""
    log_level: str = "INFO"
    """Logging level: DEBUG, INFO, WARNING or ERROR."""
    restarted: bool = False
    """This process replaces one of the run that died: it comes back where that one stopped
    (its launcher sets this when a restart policy starts it again)."""
    state_dir: Path | None = None
    """A folder for what this process needs to come back after a crash (its launcher gives
    one to every process with a restart policy, and deletes it at the end of the run)."""
    cpus: tuple[int, ...] = ()
    """Pin this process, and every Zenoh thread it starts, to these CPUs (default: wherever the
    OS puts it). On a small machine every process of a lockstep run on one CPU hands each step
    to a warm core instead of waking another: `becca bench loop` measures both."""
    nice: int = 0
    """Lower this process's scheduling priority by this much (Unix nice, 0 to 19): a process
    off the step's path (the recorder) then runs in the loop's idle time, not before it."""
    expect: tuple[str, ...] = ()
    """The run's processes (its launcher gives every process the list): this one sends nothing
    but its stats while any of them is off the bus, so a process that comes back, or a new
    one, never sends a message a subscriber of the run has not matched yet (`runtime.gate`)."""
    readers: tuple[str, ...] = ()
    """The run's processes that take every message at their own pace (a recorder, a viewer),
    given to the process that leads the loop (the lockstep world): it keeps within a window
    of steps of the slowest one's reports, so no send queue between them ever fills."""


class Publisher:
    """Publishes messages on one key, filling in their envelope (run, sender, sequence number).

    Reliable by default: blocking congestion control, so a slow reader slows the writer
    instead of losing steps; `reliable=False` drops under load instead.
    """

    def __init__(
        self,
        node: Node,
        key: str,
        *,
        reliable: bool = True,
        gated: bool = True,
        readers_only: bool = False,
    ) -> None:
        cc = zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP
        self.key = key
        self._node = node
        wire = node.keys.wire(key)
        self._pub = node.session.declare_publisher(wire, congestion_control=cc)
        self._gate = node.gate if gated else None
        self._batch = node.batch if gated and (wire != key or readers_only) else None
        """A lockstep stream's messages reach the readers in the process's batches."""
        self._readers_only = self._batch is not None and readers_only
        """Only in the batches: a stream no process of the loop takes (the agent's internals)."""
        self._keep = node.last_sent if gated else None
        """Where the last message is kept for a successor: of a stream the batches do not carry,
        and a lockstep message too large for one (`BATCH_MAX_BYTES`), which goes on its own."""
        self._step = 0
        """The step of the last message sent (a re-send is of that step)."""
        self.seq = 0
        self._layouts: dict[type[Message], tuple[Interface | None, Layout | None]] = {}
        """Message type → the interface its layout was built for, and the layout (None: none)."""
        stream = key.rsplit("/", 1)[-1]
        self._encode_time = node.timings.ring(f"encode:{stream}")
        self._put_time = node.timings.ring(f"put:{stream}")

    def send(self, cls: type[Message], step: int, **body: Any) -> bytes:
        """Builds, encodes and publishes one message; returns the bytes, to re-send if asked.

        A per-step message goes out in its fixed layout (`schemas.layout`), which the
        receivers check in a few C calls; anything else through the general encoder.
        """
        t0 = time.perf_counter_ns()
        stamp, seq = time.time_ns(), self.seq
        layout = self._layouts.get(cls)
        if layout is None or layout[0] is not self._node.iface:
            make = layout_for(cls, self._node.iface)
            built = make(self._node.keys.run, self._node.name) if make is not None else None
            layout = self._layouts[cls] = (self._node.iface, built)
        data = layout[1].pack(step, stamp, seq, body) if layout[1] is not None else None
        if data is None:
            msg = cls(
                run=self._node.keys.run,
                step=step,
                sender=self._node.name,
                stamp_ns=stamp,
                seq=seq,
                **body,
            )
            data = encode(msg)
        self.seq, self._step = seq + 1, step
        t1 = time.perf_counter_ns()
        if self._batch is not None:  # before the put: a reader must not miss what the loop got
            self._batch.add(self.key, data)
        if self._keep is not None and (self._batch is None or len(data) > BATCH_MAX_BYTES):
            self._keep.keep(self.key, data)
        if self._gate is None:
            self._pub.put(data)
        elif not self._readers_only:  # else the batch carries it
            self._gate.send(self._pub.put, data, step)
        self._put_time.add(time.perf_counter_ns() - t1)
        self._encode_time.add(t1 - t0)
        return data

    def matched(self) -> bool:
        """Whether any subscriber on the bus listens to this key now (a recorder, a viewer)."""
        return bool(self._pub.matching_status.matching)

    def put_raw(self, data: bytes) -> None:
        """Publishes already-encoded bytes: the last message sent, sent again.

        The readers had it already: a lockstep one is not batched again.
        """
        if self._gate is None:
            self._pub.put(data)
        else:
            self._gate.send(self._pub.put, data, self._step)


class Node:
    """One process on the bus; use as a context manager."""

    def __init__(self, name: str, cfg: NodeConfig, iface: Interface | None = None) -> None:
        self.name = name
        self.cfg = cfg
        self.keys = RunKeys(cfg.run)
        self.iface = iface
        self.log = logging.getLogger(name)
        self.lock = threading.RLock()
        self.stopping = threading.Event()
        self.rejected: collections.Counter[str] = collections.Counter()
        self._reject_by_key: collections.Counter[tuple[str, str]] = collections.Counter()
        self.failure: str | None = None
        self._last_step = -1
        self._step_counter = StepCounter.from_env()
        self.extra_stats: Callable[[], dict[str, Any]] | None = None
        self.timings = Timings()
        """Hop latency and the time of each message's decode, handler, encode and put."""
        self._at_ready: dict[str, float] = {}
        self._subs: list[Any] = []
        self._token: Any = None
        self._t0 = time.monotonic()
        self._steps_at_last_stats = (self._t0, 0)
        self._next_stats = 0.0
        self.session: zenoh.Session = None  # type: ignore[assignment]
        self.gate: SendGate = None  # type: ignore[assignment]
        self.last_sent: LastSent | None = None
        """Each stream's last message, in the state folder (a process with one)."""
        self.batch: ReaderBatch = None  # type: ignore[assignment]
        """The process's lockstep messages on their way to the readers (`runtime.batch`)."""
        self._stats_out: Publisher | None = None
        self._after: collections.deque[Callable[[], None]] = collections.deque()
        """Work handed over by handlers (`after`), run in order under the lock."""
        self._after_time = self.timings.ring("after")
        self._launcher = _take_launcher_pid()

    @property
    def last_step(self) -> int:
        """The last step this process handled (-1 before the first)."""
        return self._last_step

    @last_step.setter
    def last_step(self, step: int) -> None:
        self._last_step = step
        if self._step_counter is not None:  # the launcher times the run's placement by it
            self._step_counter.write(step)

    def __enter__(self) -> Node:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        # before the session: its threads inherit the main thread's CPUs and priority
        if self.cfg.cpus:
            pin_to(self.cfg.cpus)
            self.log.info("pinned to CPUs %s", ",".join(map(str, self.cfg.cpus)))
        if self.cfg.nice:
            os.nice(self.cfg.nice)
        self.session = zenoh.open(build_config(self.cfg.zenoh))
        self.gate = SendGate(self.session, self.keys, self.name, self.cfg.expect, self.log)
        if self.cfg.readers and self.iface is not None:
            self.gate.lead(window_steps(self.iface))
        journal = self.cfg.state_dir / "batch" if self.cfg.state_dir is not None else None
        self.batch = ReaderBatch(self.session, self.keys.batch(self.name), self.gate, journal)
        if self.cfg.state_dir is not None:
            self._resend_predecessors()
        self._stats_out = self.publisher(self.keys.stats(self.name), gated=False)
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def _on_signal(self, signum: int, _frame: Any) -> None:
        self.log.info("received %s, stopping", signal.Signals(signum).name)
        self.stopping.set()

    def after(self, work: Callable[[], None]) -> None:
        """Runs `work` under the node's lock once the calling handler (its caller) has returned.

        The main thread runs it as soon as it wakes, while Zenoh's thread sends what the handler
        put; the next handler (or anything else that calls `settle` first) runs it if the main
        thread has not yet: so it always runs before whatever comes next.
        """
        self._after.append(work)
        self.gate.wake.set()  # the main thread's one wake-up call

    def settle(self) -> None:
        """Runs the work handed to `after` that has not run yet (call it holding the lock)."""
        while self._after:
            work = self._after.popleft()
            t0 = time.perf_counter_ns()
            try:
                work()
            except Exception:
                self.fail(f"work after a handler raised:\n{traceback.format_exc()}")
            self._after_time.add(time.perf_counter_ns() - t0)

    def publisher(
        self, key: str, *, reliable: bool = True, gated: bool = True, readers_only: bool = False
    ) -> Publisher:
        """A `Publisher` on `key`; a reliable one blocks rather than drops under load.

        Its messages go through the send gate unless `gated` is False (the node's own stats).
        With `readers_only` they reach the readers in the process's batches and nothing else
        (a stream for plots, which no process of the loop takes): a message a step on a key of
        its own woke the recorder every step, and cost a recorded BECCA run 8 % of its rate.
        """
        return Publisher(self, key, reliable=reliable, gated=gated, readers_only=readers_only)

    def _resend_predecessors(self) -> None:
        """Holds what the process this one replaces kept for the readers.

        That is its last message of each stream, and the lockstep messages of the batches it
        never sent (`runtime.batch`). They go to `@last/...` and to this process's batch, where
        only the readers (a recorder, a viewer) listen: the loop recovers a lost message by its
        own re-sends, and an agent's successor must not have its predecessor's action applied
        for it.
        """
        assert self.cfg.state_dir is not None
        self.last_sent = LastSent(self.cfg.state_dir / "last")
        if not self.cfg.restarted:
            return
        kept = self.last_sent.load()
        block = zenoh.CongestionControl.BLOCK
        for key, data in kept.items():
            last = self.keys.last(key)
            self.gate.hold(lambda d, k=last: self.session.put(k, d, congestion_control=block), data)
        if kept:
            self.log.info("handing the readers the last message of %s", ", ".join(sorted(kept)))
        unsent = self.batch.hand_over()
        if unsent:
            self.log.info("handing the readers %d messages never sent in a batch", unsent)

    def subscribe(
        self, key: str, cls: type[M], handler: Callable[..., None], *, with_bytes: bool = False
    ) -> None:
        """Calls `handler` with every valid `cls` message on `key`, under the node's lock.

        With `with_bytes` it is called with the message and the bytes it came in (to keep them
        as they are, e.g. in a journal, rather than encode the message again).
        """
        stream = key.rsplit("/", 1)[-1]
        hop, decode_time, handler_time = (
            self.timings.ring(f"{what}:{stream}") for what in ("hop", "decode", "handler")
        )

        built = [self.iface, build_decoder(cls, self.iface)]
        """The stream's decoder and the interface it was built for (the agent's comes later)."""

        def on_sample(sample: zenoh.Sample) -> None:
            arrived = time.time_ns()
            keep_thread_state()
            t0 = time.perf_counter_ns()
            if built[0] is not self.iface:
                built[:] = [self.iface, build_decoder(cls, self.iface)]
            data = sample.payload.to_bytes()
            try:
                msg = built[1](data)
            except MessageRejected as e:
                self._count_rejection(key, e)
                return
            t1 = time.perf_counter_ns()
            if msg.run != self.keys.run:
                self._count_rejection(
                    key, MessageRejected("wrong_run", f"run {msg.run!r} on {key}")
                )
                return
            with self.lock:
                if self.stopping.is_set():
                    return
                if self._after:
                    self.settle()
                try:
                    if with_bytes:
                        handler(msg, data)
                    else:
                        handler(msg)
                except Exception:
                    self.fail(f"handler for {key} raised:\n{traceback.format_exc()}")
                hop.add(arrived - msg.stamp_ns)
                decode_time.add(t1 - t0)
                handler_time.add(time.perf_counter_ns() - t1)

        # Run in Zenoh's receiving thread: a hop to a Python thread per message doubled the step
        # time.
        callback = zenoh.handlers.Callback(on_sample, indirect=False)
        self._subs.append(self.session.declare_subscriber(self.keys.wire(key), callback))

    def follow_control(self, on_control: Callable[[Control], None] | None = None) -> None:
        """Follows the run's control stream: `stop` stops the node, the rest go to `on_control`."""

        def handle(msg: Control) -> None:
            if msg.kind == "stop":
                self.log.info("stop requested: %s", msg.reason or "end of run")
                self.stopping.set()
            elif on_control is not None:
                on_control(msg)

        self.subscribe(self.keys.control, Control, handle)

    def _count_rejection(self, key: str, err: MessageRejected) -> None:
        with self.lock:
            self.rejected[err.reason] += 1
            self._reject_by_key[key, err.reason] += 1
            n = self._reject_by_key[key, err.reason]
        if n <= REJECT_LOG_FIRST or n % REJECT_LOG_EVERY == 0:
            self.log.warning("rejected message #%d on %s: %s", n, key, err)

    def fail(self, why: str) -> None:
        """Records a fatal error and stops the node; `run_forever` then returns exit code 1."""
        first = self.failure is None
        if first:
            self.failure = why
        self.stopping.set()  # after `failure`: whoever sees the node stopping sees why
        if first:
            self.log.error("%s", why)

    def serve_interface(self) -> None:
        """Answers queries on `becca/<run>/preprocess/interface` with this node's interface.

        The preprocessing process serves it: it knows the task, and a process that knows no
        world (the agent) learns the run's interface there (`await_interface`).
        """
        assert self.iface is not None, "serve_interface needs the node's interface"
        data = encode(
            RunInterface(run=self.keys.run, step=0, sender=self.name, interface=self.iface)
        )

        def reply(query: zenoh.Query) -> None:
            query.reply(self.keys.interface, data)

        self._subs.append(self.session.declare_queryable(self.keys.interface, reply))

    def await_interface(self) -> Interface | None:
        """Asks the run's preprocessing for the interface until it answers; None once stopping.

        Sets `iface`, so every message this node receives afterwards is checked against it.
        """
        key, t0, said = self.keys.interface, time.monotonic(), 0.0
        while not self.stopping.is_set():
            for reply in self.session.get(key, timeout=INTERFACE_QUERY_S):
                if reply.ok is None:
                    continue
                try:
                    msg = decode(reply.ok.payload.to_bytes(), RunInterface)
                except MessageRejected as e:
                    self._count_rejection(key, e)
                    continue
                if msg.run != self.keys.run:
                    continue
                self.iface = msg.interface
                self.log.info(
                    "interface from %s after %.2f s: %d sensors, %d basic, %d actions, family %s",
                    msg.sender,
                    time.monotonic() - t0,
                    self.iface.n_sensors,
                    self.iface.n_basic,
                    self.iface.n_actions,
                    self.iface.family or "-",
                )
                return self.iface
            if time.monotonic() - t0 - said >= INTERFACE_LOG_EVERY_S:
                said = time.monotonic() - t0
                self.log.info("waiting for the run's interface on %s (%.0f s)", key, said)
            self.stopping.wait(0.05)
        return None

    def announce(self) -> None:
        """Declares the liveliness token: call once every subscriber and publisher exists."""
        self._token = self.session.liveliness().declare_token(self.keys.alive(self.name))
        self.gate.ready()
        self._at_ready = cpu_and_wakeups()
        self.log.info("ready on %s (pid %d)", self.keys.alive(self.name), os.getpid())

    def _since_ready(self) -> dict[str, float]:
        """CPU seconds and wake-ups since `announce`: the run's own, without the start-up's."""
        now = cpu_and_wakeups()
        return {k: round(v - self._at_ready.get(k, 0), 4) for k, v in now.items()}

    def stats(self) -> dict[str, Any]:
        """Health numbers shared by every process, plus the process's own."""
        now = time.monotonic()
        t_prev, k_prev = self._steps_at_last_stats
        rate = (self.last_step - k_prev) / (now - t_prev) if now > t_prev else 0.0
        self._steps_at_last_stats = (now, self.last_step)
        values: dict[str, Any] = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "last_step": self.last_step,
            "steps_per_s": round(max(rate, 0.0), 1),
            "rejected": dict(self.rejected),
            "uptime_s": round(now - self._t0, 3),
            "cpus": sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
            "nice": os.nice(0) if hasattr(os, "nice") else None,
            "zenoh_threads": zenoh_threads(),
        }
        if self.extra_stats is not None:
            values.update(self.extra_stats())
        return values

    def publish_stats(self, final: bool = False) -> None:
        """Publishes the stats message (`final` marks the last one, sent at exit)."""
        assert self._stats_out is not None
        with self.lock:
            values = self.stats() | {"final": final}
            if final:  # what `becca bench loop` reads of where the run's time went
                values["timing"] = self.timings.summary() | self._since_ready()
            step = max(self.last_step, 0)
        # outside the lock: a put that waits for the send queue must not hold up the handlers
        self._stats_out.send(Stats, step, values=values)

    def run_forever(self, tick: Callable[[], None] | None = None, period_s: float = 0.05) -> int:
        """Waits for stop, calling `tick` (under the lock) every `period_s`; returns an exit code.

        Meanwhile it sends the messages the send gate held, as soon as they may go (outside
        the lock: such a put may wait for the send queue, and the handlers must not).
        """
        next_tick = time.monotonic() + period_s
        while not self.stopping.is_set():
            self.gate.wake.wait(max(0.0, min(next_tick - time.monotonic(), BATCH_EVERY_S)))
            self.gate.wake.clear()
            if self._after:
                with self.lock:
                    self.settle()
            if self.batch.due():  # the loop paused: what it sent last goes to the readers
                self.batch.flush()
            if self.gate.held:
                self.gate.flush()
            now = time.monotonic()
            if now < next_tick or self.stopping.is_set():
                continue
            next_tick = now + period_s
            if self._launcher is not None and os.getppid() != self._launcher:
                self.log.warning("the launcher (pid %d) is gone, stopping", self._launcher)
                self.stopping.set()
                break
            if tick is not None:
                with self.lock:
                    try:
                        tick()
                    except Exception:
                        self.fail(f"tick raised:\n{traceback.format_exc()}")
            if now >= self._next_stats:
                self._next_stats = now + STATS_PERIOD_S
                self.publish_stats()
        with self.lock:  # what the last handler handed over, before the process saves or exits
            self.settle()
        self.batch.flush()
        self.gate.flush()
        return 1 if self.failure else 0

    def close(self) -> None:
        """Sends the final stats, withdraws the token and closes the session; idempotent."""
        if self.session is None or self.session.is_closed():
            return
        self.stopping.set()
        if self.batch is not None:
            self.batch.flush()
            self.gate.flush()  # what may go still goes (nothing, if the gate is shut)
        held = self.gate.drop_held()
        if held:
            self.log.warning("stopping with %d messages never sent (the gate stayed shut)", held)
        try:
            self.publish_stats(final=True)
        except Exception as e:  # the session may already be going down
            self.log.warning("could not send final stats: %s", e)
        if self._token is not None:
            self._token.undeclare()
        for sub in self._subs:
            sub.undeclare()
        self.gate.close()
        if self.batch is not None:
            self.batch.close()
        if self.last_sent is not None:
            self.last_sent.close()
        self.session.close()
        if self.batch is not None:
            self.batch.forget_sent()  # out: the session sent everything before it closed
        self.log.info(
            "stopped (rejected %d messages: %s)", sum(self.rejected.values()), dict(self.rejected)
        )
