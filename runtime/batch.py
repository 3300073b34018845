"""A process's lockstep messages for the readers, several in one put.

Each step, the loop's processes hand each other five messages. A reader (a recorder, a viewer)
that took each as a put of its own doubled the loop's sends and woke up once per message: on
this 2-core machine a recorded run lost a fifth of its rate, even with a recorder that dropped
what it got, and kept 99 % of it when the recorder took no lockstep message at all
(`becca bench record`). So a lockstep message travels on its wire key, which only the loop
subscribes to (`RunKeys.wire`), and also joins its process's batch, which goes to the readers
on `RunKeys.batch(process)`:
- once it is `BATCH_EVERY_S` old, when the next message joins it, or else from the main thread;
- at once when it holds `BATCH_MAX_MESSAGES` or `BATCH_MAX_BYTES`;
- and when the process stops, before its final stats.

Where no reader is on the bus (no subscriber matches the batch key; asked as each batch begins,
and then again every `BATCH_EVERY_S`) while the gate is open, nothing is batched: a put of it
would reach no one. The readers a run expects are on the bus before its first message, and
while one is off it the gate is shut and everything is batched for it (`runtime.gate`); a
reader that joins late, unexpected, misses what went before it, as it would on any key.

A batch is one msgpack array: key, message, key, message, ... in the order they were sent, each
key the stream's own (`becca/<run>/<process>/<stream>`, the recorder's topic). A message over
`BATCH_MAX_BYTES` (a camera frame) goes to the readers on that key on its own instead.

A batch goes through the send gate like every message: it keeps its place among what the gate
holds, and waits for a reader that is off the bus. With a state folder, each batch in progress
is journalled there, one file per batch (`runtime.lastsent`'s records). A put only hands the
batch to Zenoh, which writes it to the link a moment later: a file is deleted `JOURNAL_KEEP_S`
after its batch's put (at the process's close, once its session has sent everything). A
process killed meanwhile leaves these batches to the one that replaces it, which hands their
messages to the readers (`hand_over`) before it sends anything of its own; a reader takes
those it had already as re-sends (their senders' sequence numbers).
"""

from __future__ import annotations

import collections
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

import msgpack
import zenoh

from .gate import SendGate
from .lastsent import pack_record, read_records

__all__ = ["BATCH_EVERY_S", "BATCH_MAX_BYTES", "BATCH_MAX_MESSAGES", "ReaderBatch", "unpack"]

BLOCK = zenoh.CongestionControl.BLOCK
"""A batch must reach the readers: its put waits for room rather than drop it."""
BATCH_EVERY_S = 0.02
"""Longest a lockstep message waits for the readers: they see the run at 50 batches a second."""
BATCH_MAX_MESSAGES = 256
"""Messages in one batch at most (about 50 grid1d steps of a preprocessing process)."""
BATCH_MAX_BYTES = 64 * 1024
"""Bytes of messages in one batch at most: a quarter of a link's send queue
(`runtime.zenoh_config.TX_QUEUE_BYTES`), so a handler's put of one never waits."""
JOURNAL_KEEP_S = 0.5
"""How long a batch's journal file outlives its put. Deleted at the put, a batch was lost now
and then to a SIGKILL just after it: `test_restart_state`'s killed agent left one batch of its
actions (18 or 19) unrecorded in 1 of 6 runs, on each of two trees."""


def unpack(blob: bytes, prefix: str) -> list[tuple[str, bytes]] | None:
    """The (key, message) pairs of a batch, in order; None if `blob` is not one.

    Each key must lie under `prefix` (the run's). A reader records what is not a batch raw, as
    undecodable, on the key it came on.
    """
    try:
        items = msgpack.unpackb(blob, raw=False)
    except Exception:  # msgpack raises several kinds for garbage
        return None
    if (
        not isinstance(items, list)
        or len(items) % 2
        or not all(isinstance(k, str) and k.startswith(prefix + "/") for k in items[::2])
        or not all(isinstance(d, bytes) for d in items[1::2])
    ):
        return None
    return list(zip(items[::2], items[1::2], strict=True))


class ReaderBatch:
    """One process's batch of lockstep messages for the readers (see the module docstring).

    Args:
        session: The process's Zenoh session.
        key: The process's batch key.
        gate: The process's send gate.
        journal: Folder of the unsent batches' journal files (None: no journal).
    """

    def __init__(
        self, session: zenoh.Session, key: str, gate: SendGate, journal: Path | None
    ) -> None:
        self._session = session
        self._pub = session.declare_publisher(key, congestion_control=BLOCK)
        self._gate = gate
        self._lock = threading.Lock()
        self._items: list[str | bytes] = []
        self._bytes = 0
        self._since = 0.0
        """When the batch's first message joined it (monotonic)."""
        self._unread_until = 0.0
        """Until when no reader was on the bus, as last asked (monotonic)."""
        self._journal = journal
        self._number = 0
        self._fd = -1
        self._out: collections.deque[tuple[float, Path]] = collections.deque()
        """The journal files of the batches put, oldest first, with when each was put."""
        self._out_lock = threading.Lock()
        if journal is not None:
            journal.mkdir(parents=True, exist_ok=True)
            self._number = 1 + max((int(p.stem) for p in journal.glob("*.batch")), default=0)

    def hand_over(self) -> int:
        """Sends the readers what a previous process journalled and never sent; returns how many.

        They go ahead of anything of this process's own.
        """
        if self._journal is None:
            return 0
        old = sorted(self._journal.glob("*.batch"), key=lambda p: int(p.stem))
        unsent = [record for path in old for record in read_records(path.read_bytes())]
        for key, data in unsent:  # journalled again before the old files go
            self.add(key, data)
        self.flush()
        for path in old:
            path.unlink()
        return len(unsent)

    def add(self, key: str, data: bytes) -> None:
        """Adds a message the process just sent on `key`'s wire key (a handler's call)."""
        now = time.monotonic()
        if not self._items and now < self._unread_until and self._gate.open:
            return  # no reader on the bus: a put of it would reach no one
        with self._lock:
            if not self._items and self._gate.open and not self._pub.matching_status.matching:
                self._unread_until = now + BATCH_EVERY_S
                return
            if len(data) > BATCH_MAX_BYTES:  # after the batch, on its own on the stream's key
                if self._items:
                    self._gate.send(self._take(), self._blob(), -1)
                self._gate.send(
                    lambda d: self._session.put(key, d, congestion_control=BLOCK), data, -1
                )
                return
            if not self._items:
                self._since = now
            self._items += (key, data)
            self._bytes += len(data)
            if self._journal is not None:
                if self._fd < 0:
                    flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND
                    self._fd = os.open(self._journal_file(), flags, 0o600)
                os.write(self._fd, pack_record(key, data))
            if (
                len(self._items) >= 2 * BATCH_MAX_MESSAGES
                or self._bytes >= BATCH_MAX_BYTES
                or now - self._since >= BATCH_EVERY_S
            ):
                self._gate.send(self._take(), self._blob(), -1)

    def due(self) -> bool:
        """Whether the batch has waited `BATCH_EVERY_S` (the main thread then calls `flush`)."""
        return bool(self._items) and time.monotonic() - self._since >= BATCH_EVERY_S

    def flush(self) -> None:
        """Queues the batch behind what the gate holds (main thread: it sends it next)."""
        with self._lock:
            if self._items:
                self._gate.hold(self._take(), self._blob())

    def _blob(self) -> bytes:
        blob = msgpack.packb(self._items, use_bin_type=True)
        self._items, self._bytes = [], 0
        return blob

    def _journal_file(self) -> Path:
        """The journal file of the batch in progress."""
        return self._journal / f"{self._number}.batch"  # type: ignore[operator]

    def _take(self) -> Callable[[bytes], None]:
        """The put of the batch being closed: its journal file is deleted `JOURNAL_KEEP_S` later."""
        if self._fd < 0:
            return self._pub.put
        os.close(self._fd)
        self._fd = -1
        path = self._journal_file()
        self._number += 1

        def put(blob: bytes) -> None:
            self._pub.put(blob)
            now = time.monotonic()
            with self._out_lock:
                self._out.append((now, path))
                while now - self._out[0][0] >= JOURNAL_KEEP_S:
                    self._out.popleft()[1].unlink(missing_ok=True)

        return put

    def close(self) -> None:
        """Closes the journal file in progress (idempotent); its messages stay for a successor."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def forget_sent(self) -> None:
        """Deletes the journal files of the batches put: call once the session is closed."""
        with self._out_lock:
            while self._out:
                self._out.popleft()[1].unlink(missing_ok=True)
