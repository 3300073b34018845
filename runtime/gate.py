"""The send gate: a process's messages go out only when everyone the run expects can take them.

Zenoh routes a put to the subscribers its session knows at that moment; one it has not matched
yet never gets the message. Two things hold a message back here:

- **The bus.** A process that comes back after a crash, or a new one, has a fresh session, and
  its first put reaches only the peers it has already heard from. Every process declares its
  subscribers before its liveliness token (`Node.announce`), and a peer's declarations reach us
  in the order it made them (a new link carries its subscribers before its tokens), so once
  the token of every process the run expects is on the bus, every subscriber of theirs has
  matched ours. A token that goes away (the process died, a link was cut) closes the gate
  until it is back: the run then waits for a restarted recorder instead of going on without it.
  The gate also stays shut until this process has announced itself, so a reader learns of a
  restart (the new token) before the new process's first message.
- **The readers' window.** On the fast path one Zenoh thread per process reads, handles and
  answers each message (`launch.placement`), so a put from a handler must never wait for a send
  queue to drain: the thread that drains it is the one waiting. Between the loop's processes a
  lockstep step bounds what is in flight. A reader that takes everything at its own pace (the
  recorder, a viewer) reports how far it has got (`ProgressReport`), and the process that leads
  the loop (the world) keeps within `window` steps of the slowest, a window sized from the
  run's interface so that what it lets through fits in a link's send queue (`window_steps`).

A held message waits in order in the outbox; the process's main thread sends it once the gate
opens (a put there may wait for the queue: Zenoh's thread drains it). A message sent while
others wait joins the queue behind them, so each stream keeps its order.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable

import zenoh

from schemas.errors import MessageRejected
from schemas.interface import Interface
from schemas.keys import RunKeys
from schemas.messages import Stats, decode, encode

from .threadstate import keep_thread_state
from .zenoh_config import TX_QUEUE_BYTES

__all__ = ["ProgressReport", "SendGate", "window_steps", "MAX_WINDOW", "MESSAGE_OVERHEAD"]

MAX_WINDOW = 1000
"""Most steps the loop runs ahead of its slowest reader: enough that readers reporting every
50 ms never hold a loop of 10,000 steps/s, small enough that a reader's backlog stays short."""
MESSAGE_OVERHEAD = 256
"""Bytes of a message beyond its arrays (envelope, keys, dtypes, shapes), rounded up."""
INTERNALS_BYTES = 512
"""What an agent's internals message (a map of counts) takes per step, rounded up (BECCA's: 300
bytes on grid1d, arm1d and handeye)."""
ARRAY_OVERHEAD = 64
"""Bytes of each array's name, dtype and shape in a message."""
PROGRESS_EVERY_S = 0.02
"""A reader reports how far it has got at least this often while messages come."""


def window_steps(iface: Interface) -> int:
    """Steps the loop may run ahead of a reader: half a send queue of the busiest link's steps.

    Each process sends a reader its own messages of every step (the world its observation,
    preprocessing the sensors and command, the agent its action and internals); the window
    lets through at most half a send queue of the largest of these, so a put never waits.
    """
    obs = sum(s.nbytes() + ARRAY_OVERHEAD for s in iface.obs_spec.values())
    command = sum(s.nbytes() + ARRAY_OVERHEAD for s in iface.command_spec.values())
    per_step = {
        "world": obs + MESSAGE_OVERHEAD,
        "preprocess": 8 * (iface.n_sensors + iface.n_basic) + command + 2 * MESSAGE_OVERHEAD,
        "agent": 8 * iface.n_actions + MESSAGE_OVERHEAD + INTERNALS_BYTES,
    }
    return max(1, min(MAX_WINDOW, TX_QUEUE_BYTES // 2 // max(per_step.values())))


class SendGate:
    """Holds a process's messages until every expected process is on the bus and readers keep up.

    Args:
        session: The process's Zenoh session.
        keys: The run's keys.
        name: This process's name (never waited for).
        expect: The run's processes: a message waits until each is on the bus.
        log: The process's logger.
    """

    def __init__(
        self,
        session: zenoh.Session,
        keys: RunKeys,
        name: str,
        expect: tuple[str, ...],
        log: logging.Logger,
    ) -> None:
        self.keys = keys
        self.log = log
        self.expected = frozenset(expect) - {name}
        self.alive: set[str] = set()
        self.announced = not self.expected
        """This process's own token is out (a process of no launched run needs none)."""
        self.open = not self.expected
        """Announced, and every expected process is on the bus (a bool read on every send)."""
        self.window = 0
        """Steps this process may lead the slowest reader by (0: it leads no readers)."""
        self.progress: dict[str, int] = {}
        """Reader → the newest step it has taken in (from its reports)."""
        self.behind = -1
        """The slowest reader's step; -1 while no reader has reported."""
        self.wake = threading.Event()
        """Set when held messages may go: the main thread then calls `flush`."""
        self.held = False
        """Messages wait in the outbox (every send joins them while they do)."""
        self._outbox: collections.deque[tuple[Callable[[bytes], object], bytes, int]] = (
            collections.deque()
        )
        self._lock = threading.Lock()
        """Guards the outbox."""
        self._state = threading.Lock()
        """Guards `open`: Zenoh's thread and the main thread both update it."""
        self._said = False
        """The log says messages are held (once per stretch of holding)."""
        self._subs: list[zenoh.Subscriber] = []
        if self.expected:
            self._subs.append(
                session.liveliness().declare_subscriber(
                    keys.all_alive,
                    zenoh.handlers.Callback(self._on_alive, indirect=False),
                    history=True,
                )
            )
        self._session = session

    # --- what opens and closes it: Zenoh's thread -----------------------------------------------

    def _on_alive(self, sample: zenoh.Sample) -> None:
        keep_thread_state()
        name = self.keys.process_of_alive(str(sample.key_expr))
        if sample.kind == zenoh.SampleKind.PUT:
            self.alive.add(name)
        else:
            self.alive.discard(name)
            if self.progress.pop(name, None) is not None:
                self._recompute_behind()
        self._update()

    def ready(self) -> None:
        """This process has announced itself: its messages may go once the others are there."""
        self.announced = True
        self._update()

    def _update(self) -> None:
        with self._state:
            was, self.open = self.open, self.announced and self.expected <= self.alive
        if self.open and not was and self.held:
            self.log.info("the run's processes are all on the bus: sending what was held")
            self.wake.set()

    def lead(self, window: int) -> None:
        """Keeps this process's messages within `window` steps of the slowest reader's report."""
        self.window = window

        def on_progress(sample: zenoh.Sample) -> None:
            keep_thread_state()
            try:
                msg = decode(sample.payload.to_bytes(), Stats)
            except MessageRejected as e:
                self.log.warning("progress report on %s rejected: %s", sample.key_expr, e)
                return
            if msg.run != self.keys.run:
                return
            self.progress[msg.sender] = msg.step
            self._recompute_behind()
            if self.held:
                self.wake.set()

        self._subs.append(
            self._session.declare_subscriber(
                self.keys.all_progress, zenoh.handlers.Callback(on_progress, indirect=False)
            )
        )
        self.log.info("leading the loop at most %d steps ahead of its readers", window)

    def _recompute_behind(self) -> None:
        self.behind = min(self.progress.values(), default=-1)

    # --- sending ---------------------------------------------------------------------------------

    def clear(self, step: int) -> bool:
        """Whether a message of `step` may go now."""
        if not self.open:
            return False
        return not self.window or not self.progress or step - self.behind <= self.window

    def send(self, put: Callable[[bytes], object], data: bytes, step: int) -> None:
        """Puts `data` now if the gate is clear and nothing waits, else holds it (see `hold`)."""
        if not self.held and self.clear(step):
            put(data)
        else:
            self.hold(put, data, step)

    def hold(self, put: Callable[[bytes], object], data: bytes, step: int = -1) -> None:
        """Queues `data` behind the held messages, for the main thread's `flush` to put."""
        with self._lock:
            self.held = True
            self._outbox.append((put, data, step))
        if not self._said and not self.open and self.announced:
            self._said = True
            self.log.info(
                "holding messages until %s is on the bus",
                ", ".join(sorted(self.expected - self.alive)),
            )
        self.wake.set()

    def flush(self) -> int:
        """Sends the held messages that may go now, in order (main thread); returns how many."""
        sent = 0
        while True:
            with self._lock:
                if not self._outbox:
                    self.held = self._said = False
                    return sent
                put, data, step = self._outbox[0]
            if not self.clear(step):
                return sent
            put(data)  # may wait for the send queue: Zenoh's thread is free to drain it
            sent += 1
            with self._lock:
                self._outbox.popleft()

    def drop_held(self) -> int:
        """Forgets every held message (the process is stopping); returns how many there were."""
        with self._lock:
            n = len(self._outbox)
            self._outbox.clear()
            self.held = False
        return n

    def close(self) -> None:
        """Undeclares the gate's subscribers."""
        for sub in self._subs:
            sub.undeclare()
        self._subs.clear()


class ProgressReport:
    """A reader's reports of how far it has got, for the process that leads the loop.

    The reader calls `took` with the step of each observation it has handled (written, shown):
    the window then bounds its own backlog as well as what is in flight, so it keeps up and
    finishes promptly at the end. A report goes out at most every PROGRESS_EVERY_S while steps
    advance, and `flush` sends the last one: call it when the reader is idle, since the loop
    may be waiting for exactly that report.
    """

    def __init__(self, session: zenoh.Session, keys: RunKeys, name: str) -> None:
        self.keys = keys
        self.name = name
        self._pub = session.declare_publisher(
            keys.progress(name), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self.step = -1
        self._sent = -1
        self._seq = 0
        self._at = 0.0

    def took(self, step: int) -> None:
        """Notes an observation of `step`; reports if the last report is old enough."""
        if step > self.step:
            self.step = step
            now = time.monotonic()
            if now - self._at >= PROGRESS_EVERY_S:
                self._report(now)

    def flush(self) -> None:
        """Reports the newest step if it has not been reported yet."""
        if self.step > self._sent:
            self._report(time.monotonic())

    def _report(self, now: float) -> None:
        msg = Stats(run=self.keys.run, step=self.step, sender=self.name, seq=self._seq, values={})
        self._pub.put(encode(msg))
        self._seq += 1
        self._sent, self._at = self.step, now
