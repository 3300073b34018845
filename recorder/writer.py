"""Writing a run to MCAP: channels per key, schemas per message type, crash-safe chunks, splits.

Every record reaches the operating system as soon as the MCAP writer emits it (the file is
unbuffered), and the chunk in progress is closed at least every `flush_interval_s`, so a
recorder killed with SIGKILL leaves a file whose every closed chunk is readable: the loss is
at most the chunk being built, under one flush interval of data.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from .envelope import LIVELINESS_SCHEMA, Envelope, json_schema

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_FLUSH_INTERVAL_S",
    "PROFILE",
    "Gap",
    "LogWriter",
    "SequenceTracker",
    "split_path",
]

DEFAULT_CHUNK_SIZE = 256 * 1024
"""Uncompressed bytes per chunk: well under a second of a grid1d run at full loop rate."""
DEFAULT_FLUSH_INTERVAL_S = 0.5
"""Longest time a received message waits in memory before its chunk is closed and written."""
PROFILE = "becca"
"""MCAP profile of our logs: msgpack messages described by JSON Schemas."""
MESSAGE_ENCODING = "msgpack"
UNDECODABLE_ENCODING = "application/octet-stream"
"""Encoding of the channel that holds a key's undecodable messages (no schema)."""
MAX_GAPS_LISTED = 1000
"""Gaps listed one by one in the gaps metadata; beyond that only the totals grow."""


def split_path(path: Path, index: int) -> Path:
    """The file of split `index`: FILE itself for 0, then FILE_001.mcap, FILE_002.mcap, ..."""
    if index == 0:
        return path
    return path.with_name(f"{path.stem}_{index:03d}{path.suffix or '.mcap'}")


class _DirectFile:
    """An unbuffered output for `mcap.Writer`: each write goes straight to the OS.

    The writer emits a whole chunk (and its message indexes) in a few writes, so with no Python
    buffer in between, a chunk is either in the file or still in the writer's memory.
    """

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here; the OS holds every write already."""

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass
class Gap:
    """Messages of one sender on one key that never reached the recorder."""

    key: str
    sender: str
    first_missing: int
    count: int
    log_time_ns: int

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        return {
            "key": self.key,
            "sender": self.sender,
            "first_missing": self.first_missing,
            "count": self.count,
            "log_time_ns": self.log_time_ns,
        }


@dataclass
class SequenceTracker:
    """Checks each (sender, key) stream's sequence numbers: new, re-sent, or after a gap.

    A stream's first message may have any sequence number (a recorder started late joins an
    ongoing run); it is noted as the stream's start, not as a gap. A re-send is the same bytes,
    so it carries its original stamp: a lower sequence number with a later stamp is a restarted
    sender numbering from 0 again, even before its liveliness token reaches `forget`. After
    `forget`, a message no newer than the last one recorded from the sender's previous process
    (a restarted process first sends its predecessor's last messages again) is a re-send too.
    """

    last: dict[tuple[str, str], int] = field(default_factory=dict)
    first: dict[tuple[str, str], int] = field(default_factory=dict)
    stamps: dict[tuple[str, str], int] = field(default_factory=dict)
    """The sender's stamp (ns) on each stream's latest new message."""
    gaps: list[Gap] = field(default_factory=list)
    missing: int = 0
    repeats: int = 0
    before: dict[tuple[str, str], tuple[int, int]] = field(default_factory=dict)
    """Each forgotten stream's last recorded (seq, stamp): its sender's previous process's."""

    def check(self, key: str, sender: str, seq: int, log_time_ns: int, stamp_ns: int = 0) -> str:
        """Returns "new", "repeat" (seq already seen) or "gap" (new, after missing ones).

        Args:
            key: The message's key.
            sender: The envelope's sender.
            seq: The envelope's sequence number on this stream.
            log_time_ns: When the recorder received it (for the gap's record).
            stamp_ns: The envelope's send stamp (0 where unknown: no restart detection).
        """
        stream = (sender, key)
        prev = self.last.get(stream)
        old = self.before.get(stream) if prev is None else None
        if old is not None and seq <= old[0] and 0 < stamp_ns <= old[1]:
            self.repeats += 1
            return "repeat"
        restarted = prev is not None and seq < prev and stamp_ns > self.stamps.get(stream, 0) > 0
        if prev is None or restarted:
            self.first[stream] = seq
            self.last[stream] = seq
            self.stamps[stream] = stamp_ns
            return "new"
        if seq <= prev:
            self.repeats += 1
            return "repeat"
        self.last[stream] = seq
        self.stamps[stream] = stamp_ns
        if seq == prev + 1:
            return "new"
        n = seq - prev - 1
        self.missing += n
        self.gaps.append(Gap(key, sender, prev + 1, n, log_time_ns))
        return "gap"

    def forget(self, sender: str) -> None:
        """Checks `sender`'s streams afresh: a restarted process numbers its messages from 0."""
        for stream in [s for s in self.last if s[0] == sender]:
            self.before[stream] = (self.last[stream], self.stamps.get(stream, 0))
            del self.last[stream], self.first[stream]
            self.stamps.pop(stream, None)

    def summary(self, since: int = 0) -> dict[str, str]:
        """The gaps metadata record: totals, and gaps from index `since` on (capped)."""
        listed = [g.to_dict() for g in self.gaps[since : since + MAX_GAPS_LISTED]]
        return {
            "complete": "true" if not self.gaps else "false",
            "gap_count": str(len(self.gaps)),
            "missing_messages": str(self.missing),
            "repeats_dropped": str(self.repeats),
            "gaps": json.dumps(listed),
            "streams": json.dumps(
                {
                    f"{sender} {key}": [self.first[(sender, key)], last]
                    for (sender, key), last in sorted(self.last.items())
                }
            ),
        }


class LogWriter:
    """One recording, possibly split over several files; every method is for one thread.

    Args:
        path: The first file; later splits are named by `split_path`.
        metadata: The `becca.recording` metadata record written at the start of every file.
        chunk_size: Uncompressed bytes per chunk.
        flush_interval_s: Longest time a message stays in memory before its chunk is written.
        split_size: Start a new file once this many bytes are written (0: never).
        split_duration_s: Start a new file after this many seconds (0: never).
        closing_metadata: Called as each file is finished; its records (name → map) are
            written just before the file's summary (the gaps found so far, for example).

    A message written with `carry` (the world's scene) is written again at the start of every
    later file, so each file of a split recording describes itself.
    """

    def __init__(
        self,
        path: Path,
        metadata: Mapping[str, str],
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
        split_size: int = 0,
        split_duration_s: float = 0.0,
        closing_metadata: Callable[[], Mapping[str, Mapping[str, str]]] | None = None,
    ) -> None:
        if chunk_size < 1:
            raise ValueError(f"chunk_size must be ≥ 1 byte, got {chunk_size}")
        self.path = Path(path)
        self.metadata = dict(metadata)
        self.chunk_size = chunk_size
        self.flush_interval_s = flush_interval_s
        self.split_size = split_size
        self.split_duration_s = split_duration_s
        self.closing_metadata = closing_metadata
        self.files: list[Path] = []
        self.messages = 0
        self.bytes = 0
        self._file: _DirectFile | None = None
        self._writer: Writer | None = None
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str], int] = {}
        self._pending_since: float | None = None
        self._opened_at = 0.0
        self._in_file = 0
        self._split_due = False
        self._carried: dict[str, tuple[bytes, int, Envelope]] = {}
        """Key → the newest message written with `carry`, for the next files."""
        self._open(0)

    @property
    def current(self) -> Path:
        """The file being written."""
        return self.files[-1]

    def _open(self, index: int) -> None:
        path = split_path(self.path, index)
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = _DirectFile(path)
        self._writer = Writer(
            self._file,  # type: ignore[arg-type]
            chunk_size=self.chunk_size,
            compression=CompressionType.ZSTD,
        )
        self._writer.start(profile=PROFILE, library="becca-recorder")
        self._schemas.clear()
        self._channels.clear()
        self.files.append(path)
        self._opened_at = time.monotonic()
        self._in_file = 0
        self._writer.add_metadata(
            "becca.recording", self.metadata | {"split_index": str(index), "file": path.name}
        )
        for key, (data, log_time_ns, env) in self._carried.items():
            self._add(key, data, log_time_ns, env)

    def _channel(self, key: str, schema: str, encoding: str) -> int:
        cid = self._channels.get((key, schema))
        if cid is not None:
            return cid
        assert self._writer is not None
        sid = 0
        if schema:
            sid = self._schemas.get(schema, 0)
            if not sid:
                sid = self._writer.register_schema(schema, "jsonschema", json_schema(schema))
                self._schemas[schema] = sid
        cid = self._writer.register_channel(key, encoding, sid)
        self._channels[(key, schema)] = cid
        return cid

    def _maybe_split(self) -> None:
        if self._split_due:
            self._split_due = False
            self._finish_file()
            self._open(len(self.files))

    def write(
        self, key: str, data: bytes, log_time_ns: int, env: Envelope | None, carry: bool = False
    ) -> None:
        """Adds one message; `env` None files it on the key's undecodable channel.

        With `carry` the message is also written at the start of every later split file.
        """
        self._maybe_split()
        if carry and env is not None:
            self._carried[key] = (data, log_time_ns, env)
        self._add(key, data, log_time_ns, env)
        self._in_file += 1
        self.messages += 1
        self.bytes += len(data)

    def _add(self, key: str, data: bytes, log_time_ns: int, env: Envelope | None) -> None:
        """Adds one message to the file being written (a carried copy is not counted)."""
        assert self._writer is not None
        if env is None:
            cid = self._channel(key, "", UNDECODABLE_ENCODING)
            publish, seq = log_time_ns, 0
        else:
            cid = self._channel(key, env.schema, MESSAGE_ENCODING)
            publish, seq = env.stamp_ns, env.seq & 0xFFFFFFFF  # MCAP's sequence is 32 bits
        self._writer.add_message(cid, log_time_ns, data, publish, seq)
        if self._pending_since is None:
            self._pending_since = time.monotonic()

    def write_liveliness(self, key: str, process: str, alive: bool, log_time_ns: int) -> None:
        """Records a liveliness token appearing or going away (JSON on the token's key)."""
        self._maybe_split()
        assert self._writer is not None
        cid = self._channel(key, LIVELINESS_SCHEMA, "json")
        data = json.dumps({"process": process, "alive": alive}).encode()
        self._writer.add_message(cid, log_time_ns, data, log_time_ns, 0)
        self._in_file += 1
        if self._pending_since is None:
            self._pending_since = time.monotonic()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Writes a metadata record now (between chunks)."""
        assert self._writer is not None
        self._writer.add_metadata(name, {k: str(v) for k, v in data.items()})

    def add_attachment(self, name: str, media_type: str, data: bytes) -> None:
        """Writes an attachment now (between chunks)."""
        assert self._writer is not None
        now = time.time_ns()
        self._writer.add_attachment(now, now, name, media_type, data)

    def flush(self) -> None:
        """Closes the chunk in progress and hands it to the OS."""
        assert self._writer is not None
        self._writer.flush()
        self._pending_since = None

    def tick(self) -> None:
        """Flushes if a message has waited `flush_interval_s`; marks a split as due."""
        now = time.monotonic()
        if self._pending_since is not None and now - self._pending_since >= self.flush_interval_s:
            self.flush()
        assert self._file is not None
        due = (self.split_size and self._file.tell() >= self.split_size) or (
            self.split_duration_s and now - self._opened_at >= self.split_duration_s
        )
        if due and self._in_file:
            self._split_due = True  # split on the next message: no empty file at the end

    def _finish_file(self) -> None:
        assert self._writer is not None and self._file is not None
        if self.closing_metadata is not None:
            for name, data in self.closing_metadata().items():
                self.add_metadata(name, data)
        self._writer.finish()
        self._file.close()
        self._writer = None

    def close(self) -> None:
        """Finishes the file with its summary and index; idempotent."""
        if self._writer is not None:
            self._finish_file()
