"""Reading logs back, whole or not: info, messages, and repair of a truncated or corrupt file.

The reader walks the file record by record rather than trusting its summary, so a file whose
recorder was killed (no summary, a half-written last chunk) or whose bytes were damaged still
gives every chunk that is intact. What it could not read is reported, never skipped silently:
`LogReader.problem` says where and why the walk stopped, `bad_chunks` lists damaged chunks.
A file that is not MCAP at all raises `LogError`.
"""

from __future__ import annotations

import io
import json
import logging
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    Footer,
    Header,
    Message,
    Metadata,
    Schema,
    Statistics,
)
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from schemas.errors import BeccaError

from .envelope import peek
from .writer import SequenceTracker

__all__ = ["LogError", "LogMessage", "LogReader", "info", "format_info", "repair"]

log = logging.getLogger("recorder")

MAGIC = b"\x89MCAP0\r\n"
"""First and last 8 bytes of every MCAP file."""
_RECORD_HEAD = 9
"""Opcode (1 byte) and length (8 bytes) in front of every record."""
_PARSED = {
    Opcode.HEADER: Header,
    Opcode.FOOTER: Footer,
    Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel,
    Opcode.MESSAGE: Message,
    Opcode.CHUNK: Chunk,
    Opcode.METADATA: Metadata,
    Opcode.ATTACHMENT: Attachment,
    Opcode.STATISTICS: Statistics,
}
"""Records the reader parses; the other known opcodes (indexes, offsets, data end) are skipped."""


class LogError(BeccaError, ValueError):
    """A file is not an MCAP log, or cannot be read at all."""


@dataclass(frozen=True)
class LogMessage:
    """One recorded message with its channel's topic and schema."""

    topic: str
    schema: str
    encoding: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes
    channel_id: int


@dataclass
class LogReader:
    """A sequential, damage-tolerant walk over one MCAP file.

    Iterate `messages()` (or `records()`); afterwards `complete`, `problem`, `bad_chunks`,
    `metadata` and `attachments` describe the file.
    """

    path: Path
    complete: bool = False
    """The walk reached the footer and the closing magic bytes."""
    problem: str | None = None
    """Why the walk stopped before the end, if it did."""
    bad_chunks: list[str] = field(default_factory=list)
    good_chunks: int = 0
    read_bytes: int = 0
    """Bytes of the file up to the end of the last record read."""
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    statistics: Statistics | None = None
    finished: bool = False
    """The walk went as far as it could (it was not stopped early by its consumer)."""

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        if not self.path.is_file():
            raise LogError(f"log file {self.path} does not exist")
        with self.path.open("rb") as f:
            head = f.read(len(MAGIC))
        if head != MAGIC:
            raise LogError(
                f"{self.path} is not an MCAP file: it starts with {head!r}, "
                f"MCAP files start with {MAGIC!r}"
            )
        self.size = self.path.stat().st_size

    def records(self) -> Iterator[Any]:
        """Every schema, channel, message, metadata and attachment record, in file order."""
        yield from self._walk()
        self.finished = True

    def _walk(self) -> Iterator[Any]:
        with self.path.open("rb") as f:
            f.seek(len(MAGIC))
            offset = len(MAGIC)
            while True:
                head = f.read(_RECORD_HEAD)
                if not head:
                    self.problem = f"file ends at byte {offset} without a footer (truncated)"
                    return
                if len(head) < _RECORD_HEAD:
                    self.problem = f"file ends inside a record header at byte {offset} (truncated)"
                    return
                opcode, length = head[0], int.from_bytes(head[1:], "little")
                try:
                    name = Opcode(opcode).name
                except ValueError:
                    self.problem = f"corrupt record at byte {offset}: unknown opcode 0x{opcode:02x}"
                    return
                if offset + _RECORD_HEAD + length > self.size:
                    missing = offset + _RECORD_HEAD + length - self.size
                    self.problem = (
                        f"file ends inside a {name} record at byte {offset} "
                        f"({missing} bytes missing: truncated)"
                    )
                    return
                body = f.read(length)
                cls = _PARSED.get(Opcode(opcode))
                record = None
                if cls is not None:
                    try:
                        stream = ReadDataStream(io.BytesIO(body))
                        record = (
                            cls.read(stream, length) if cls is Message else cls.read(stream)  # type: ignore[attr-defined]
                        )
                    except Exception as e:  # a damaged record can fail in many ways
                        if cls is Chunk:
                            self.bad_chunks.append(f"byte {offset}: {type(e).__name__}: {e}")
                            offset += _RECORD_HEAD + length
                            continue
                        self.problem = f"corrupt {name} record at byte {offset}: {e}"
                        return
                offset += _RECORD_HEAD + length
                self.read_bytes = offset
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception as e:  # decompression or CRC failure
                        self.bad_chunks.append(
                            f"byte {offset - length - _RECORD_HEAD}: {type(e).__name__}: {e}"
                        )
                        continue
                    self.good_chunks += 1
                    for r in inner:
                        yield from self._note(r)
                elif isinstance(record, Footer):
                    tail = f.read(len(MAGIC))
                    if tail != MAGIC:
                        self.problem = f"footer at byte {offset} is not followed by the magic bytes"
                        return
                    self.complete = True
                    self.read_bytes = offset + len(MAGIC)
                    return
                elif record is not None:
                    yield from self._note(record)

    def _note(self, r: Any) -> Iterator[Any]:
        if isinstance(r, Schema):
            self.schemas[r.id] = r
        elif isinstance(r, Channel):
            self.channels[r.id] = r
        elif isinstance(r, Header):
            self.header = r
        elif isinstance(r, Metadata):
            self.metadata.append((r.name, dict(r.metadata)))
        elif isinstance(r, Attachment):
            self.attachments.append(r)
        elif isinstance(r, Statistics):
            self.statistics = r
            return
        yield r

    def messages(self) -> Iterator[LogMessage]:
        """Every readable message, in file order, with its topic and schema name."""
        for r in self.records():
            if not isinstance(r, Message):
                continue
            ch = self.channels.get(r.channel_id)
            if ch is None:  # its channel was in a damaged chunk
                continue
            schema = self.schemas.get(ch.schema_id)
            yield LogMessage(
                ch.topic,
                schema.name if schema else "",
                ch.message_encoding,
                r.log_time,
                r.publish_time,
                r.sequence,
                r.data,
                r.channel_id,
            )

    def metadata_named(self, name: str) -> dict[str, str] | None:
        """The last metadata record called `name` (read so far), or None."""
        for n, data in reversed(self.metadata):
            if n == name:
                return data
        return None

    def warn_if_damaged(self) -> None:
        """Logs a warning saying what could not be read, if anything (after a full walk)."""
        if not self.finished or (self.complete and not self.bad_chunks):
            return
        what = self.problem or "damaged chunks"
        bad = f", {len(self.bad_chunks)} damaged chunks skipped" if self.bad_chunks else ""
        log.warning(
            "%s is incomplete: %s%s; read %d chunks (%d of %d bytes); `becca log repair %s` "
            "writes a complete copy of what is readable",
            self.path,
            what,
            bad,
            self.good_chunks,
            self.read_bytes,
            self.size,
            self.path,
        )


def info(path: Path) -> dict[str, Any]:
    """Channels, counts, times, gaps, metadata and attachments of a log (damaged ones too)."""
    reader = LogReader(path)
    counts: Counter[int] = Counter()
    first: dict[int, int] = {}
    last: dict[int, int] = {}
    tracker = SequenceTracker()
    undecodable = 0
    for m in reader.messages():
        counts[m.channel_id] += 1
        first.setdefault(m.channel_id, m.log_time)
        last[m.channel_id] = m.log_time
        if m.encoding == "msgpack":
            env = peek(m.data)
            if env is not None:
                tracker.check(m.topic, env.sender, env.seq, m.log_time, env.stamp_ns)
        elif m.schema == "":
            undecodable += 1
    start = min(first.values(), default=0)
    end = max(last.values(), default=0)
    channels = []
    for cid, ch in sorted(reader.channels.items()):
        schema = reader.schemas.get(ch.schema_id)
        channels.append(
            {
                "id": cid,
                "topic": ch.topic,
                "schema": schema.name if schema else "",
                "encoding": ch.message_encoding,
                "messages": counts.get(cid, 0),
            }
        )
    recorded = reader.metadata_named("becca.gaps")
    gaps = tracker.summary()
    return {
        "file": str(reader.path),
        "size": reader.size,
        "complete": reader.complete,
        "problem": reader.problem,
        "good_chunks": reader.good_chunks,
        "bad_chunks": reader.bad_chunks,
        "library": reader.header.library if reader.header else "",
        "profile": reader.header.profile if reader.header else "",
        "messages": sum(counts.values()),
        "undecodable": undecodable,
        "start_ns": start,
        "end_ns": end,
        "duration_s": (end - start) / 1e9,
        "channels": channels,
        "gaps": {
            "recorded": None
            if recorded is None
            else {k: v for k, v in recorded.items() if k != "streams"},
            "in_file": {
                "gap_count": int(gaps["gap_count"]),
                "missing_messages": int(gaps["missing_messages"]),
                "gaps": json.loads(gaps["gaps"])[:20],
            },
        },
        "metadata": {name: data for name, data in reader.metadata if name != "becca.gaps"},
        "attachments": [
            {"name": a.name, "media_type": a.media_type, "bytes": len(a.data)}
            for a in reader.attachments
        ],
    }


def format_info(i: dict[str, Any]) -> str:
    """`becca log info` text, like `mcap info`."""
    lines = [
        f"file:       {i['file']} ({i['size']:,} bytes)",
        f"library:    {i['library']}   profile: {i['profile'] or '-'}",
        f"state:      {'complete' if i['complete'] else 'INCOMPLETE: ' + str(i['problem'])}",
        f"chunks:     {i['good_chunks']} readable, {len(i['bad_chunks'])} damaged",
        f"messages:   {i['messages']:,} ({i['undecodable']} undecodable)",
        f"duration:   {i['duration_s']:.3f} s",
    ]
    gaps = i["gaps"]["recorded"] or i["gaps"]["in_file"]
    src = "recorder" if i["gaps"]["recorded"] else "sequence numbers in the file"
    n = int(gaps["gap_count"])
    summary = "none" if not n else f"{n} ({gaps['missing_messages']} messages missing)"
    lines.append(f"gaps:       {summary} (from {src})")
    if n:
        listed = gaps["gaps"] if isinstance(gaps["gaps"], list) else json.loads(gaps["gaps"])
        for g in listed[:10]:
            lines.append(
                f"            {g['sender']} on {g['key']}: "
                f"{g['count']} missing from seq {g['first_missing']}"
            )
    width = max((len(c["topic"]) for c in i["channels"]), default=5)
    lines.append("channels:")
    for c in i["channels"]:
        lines.append(
            f"  ({c['id']:>2}) {c['topic']:<{width}}  {c['messages']:>8,} msgs  "
            f"{c['schema'] or '(no schema)'} [{c['encoding']}]"
        )
    lines.append("metadata:")
    for name, data in i["metadata"].items():
        lines.append(f"  {name}:")
        for k, v in data.items():
            lines.append(f"    {k}: {v if len(v) < 200 else v[:200] + '…'}")
    lines.append("attachments:" + ("" if i["attachments"] else " none"))
    for a in i["attachments"]:
        lines.append(f"  {a['name']} ({a['media_type']}, {a['bytes']:,} bytes)")
    return "\n".join(lines)


def repaired_path(path: Path) -> Path:
    """Default output of `repair`: FILE.repaired.mcap beside FILE."""
    return path.with_name(f"{path.stem}.repaired.mcap")


def repair(path: Path, out: Path | None = None) -> dict[str, Any]:
    """Writes a complete MCAP file holding every readable record of `path`.

    Returns a report: messages and chunks recovered, damaged chunks, and what stopped the walk.
    A `becca.repair` metadata record in the new file says where it came from; gaps are
    re-checked from the messages' sequence numbers and written as `becca.gaps` when the
    original has none.
    """
    path = Path(path)
    out = Path(out) if out is not None else repaired_path(path)
    if out.resolve() == path.resolve():
        raise LogError(f"repair would overwrite its input {path}; give another --out")
    reader = LogReader(path)
    tracker = SequenceTracker()
    with out.open("wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        started = False
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        n = 0
        for r in reader.records():
            if not started:
                header = reader.header
                w.start(
                    profile=header.profile if header else "",
                    library=header.library if header else "becca-repair",
                )
                started = True
            if isinstance(r, Header):
                continue
            if isinstance(r, Schema) and r.id not in schema_ids:
                schema_ids[r.id] = w.register_schema(r.name, r.encoding, r.data)
            elif isinstance(r, Channel) and r.id not in channel_ids:
                channel_ids[r.id] = w.register_channel(
                    r.topic, r.message_encoding, schema_ids.get(r.schema_id, 0), dict(r.metadata)
                )
            elif isinstance(r, Message) and r.channel_id in channel_ids:
                w.add_message(
                    channel_ids[r.channel_id], r.log_time, r.data, r.publish_time, r.sequence
                )
                n += 1
                ch = reader.channels[r.channel_id]
                if ch.message_encoding == "msgpack":
                    env = peek(r.data)
                    if env is not None:
                        tracker.check(ch.topic, env.sender, env.seq, r.log_time, env.stamp_ns)
            elif isinstance(r, Metadata):
                w.add_metadata(r.name, dict(r.metadata))
            elif isinstance(r, Attachment):
                w.add_attachment(r.create_time, r.log_time, r.name, r.media_type, r.data)
        if not started:
            w.start(profile="", library="becca-repair")
        report = {
            "source": str(path),
            "out": str(out),
            "was_complete": reader.complete,
            "problem": reader.problem,
            "messages": n,
            "chunks": reader.good_chunks,
            "bad_chunks": len(reader.bad_chunks),
            "bytes_read": reader.read_bytes,
            "bytes_lost": reader.size - reader.read_bytes,
        }
        if reader.metadata_named("becca.gaps") is None:
            w.add_metadata("becca.gaps", tracker.summary())
        w.add_metadata("becca.repair", {k: str(v) for k, v in report.items()})
        w.finish()
    return report
