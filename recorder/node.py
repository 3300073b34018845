"""Recorder process: everything under `becca/<run>/` to MCAP, losslessly and crash-safely.

It subscribes to `becca/<run>/**`, to the loop's batches of lockstep messages (`runtime.batch`)
and to the run's liveliness tokens. Zenoh's receiving thread only stamps each sample with its
receive time and appends the raw bytes to a queue (a batch as one item, which the writer
unpacks); a writer thread drains the queue into the MCAP file every WRITER_POLL_S (one wake-up
per period, not per message), so a slow disk never makes the recorder miss a sample (reliable
publishers block instead of dropping). After each round it reports the newest observation it has
written (`runtime.gate.ProgressReport`): the world keeps the loop within a window of steps of
it, so neither a send queue nor this queue grows without bound when the recorder falls behind,
and the recorder finishes its file promptly at the end.

What is written: one channel per key (and message type), `message_encoding` msgpack, a JSON
Schema per message type, `log_time` = receive time (a batched message's is its send stamp: the
file then holds the loop's messages in time order only to within a batch), `publish_time` = the
sender's `stamp_ns`, `sequence` = the sender's `seq`. The recorder decodes only the envelope,
never the body (a batched message's envelope is read from its fixed-width head:
`envelope.HeadReader`): a sample that is not a message of a known schema is still recorded, on
its key's undecodable channel (no schema, encoding application/octet-stream), and counted. A
message whose (sender, key, seq) was already recorded is a lockstep re-send of the same bytes
and is counted but not written again (`--keep-repeats` writes it). A skipped sequence number is
a gap: logged as a warning and listed in the `becca.gaps` metadata record of the file.

The world's scene (`becca.scene`, what a viewer draws) is said once: the recorder asks for it
when it starts (a recorder started after the world published it), and writes it again at the
start of every split file, so each file describes itself.

On `stop` (control) it lingers until the other processes are gone (their final stats are the
last messages of a run), queries the agent's checkpoint when the world announced `done`,
attaches it, and finishes the file with its summary; SIGINT/SIGTERM finish the file too.

A recorder restarted mid-run (`--restarted`, from its launcher) keeps what its previous self wrote
and writes FILE_r1.mcap (the first free FILE_rN.mcap) beside it. When another process comes back
on the bus after it left (a restart), its sequence numbers start again from 0: its streams are
then checked afresh, so the new process's messages are recorded, not dropped as re-sends; the
last messages of the process it replaced, which it hands over first (`runtime.lastsent`), are
recorded on their own keys, and only if they were missed.
"""

from __future__ import annotations

import json
import os
import platform
import queue
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import tyro
import zenoh

from runtime.batch import unpack
from runtime.gate import ProgressReport
from runtime.latched import fetch_latched
from runtime.node import Node, NodeConfig, configure_logging
from runtime.threadstate import keep_thread_state
from schemas.messages import WorldScene

from .envelope import Envelope, HeadReader, peek
from .writer import DEFAULT_CHUNK_SIZE, DEFAULT_FLUSH_INTERVAL_S, LogWriter, SequenceTracker

CHECKPOINT_TIMEOUT_S = 5.0
"""Longest wait for the agent's checkpoint reply at the end of the run."""
WRITER_POLL_S = 0.05
"""How often the writer thread wakes to write what arrived since (and to flush and split)."""
RECORDER_NICE = 10
"""How much lower than the loop the recorder runs by default (see `becca bench record`)."""
_STOP = object()
"""Queue sentinel: the writer thread drains everything before it and returns."""
VERSIONED = ("becca", "eclipse-zenoh", "mcap", "msgpack", "numpy", "zstandard")
"""Packages whose versions go into the recording metadata."""


@dataclass
class RecorderConfig(NodeConfig):
    """Recorder process of a run: writes every message of `becca/<run>/` to an MCAP file."""

    out: Path = Path("becca.mcap")
    """The MCAP file to write (splits go beside it: FILE_001.mcap, ...)."""
    chunk_size: int = DEFAULT_CHUNK_SIZE
    """Uncompressed bytes per zstd chunk; a SIGKILL loses at most the chunk being built."""
    flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S
    """Longest time a message waits in memory before its chunk is written."""
    split_size: int = 0
    """Start a new file after this many bytes (0: never)."""
    split_duration: float = 0.0
    """Start a new file after this many seconds (0: never)."""
    launch_file: Path | None = None
    """The run's launch file: attached to the log and named in its metadata."""
    keep_repeats: bool = False
    """Also write re-sent messages (a sequence number already recorded)."""
    checkpoint: bool = True
    """Query the agent's checkpoint at the end of the run and attach it."""
    linger_s: float = 2.0
    """After `stop`, longest wait for the other processes' last messages."""
    nice: int = RECORDER_NICE
    """Scheduling priority below the loop's (Unix nice): the recorder is off the step's path and
    keeps up in the loop's idle time; its queue holds what arrives meanwhile."""

    def __post_init__(self) -> None:
        if self.chunk_size < 1024:
            raise ValueError(f"--chunk-size must be ≥ 1024 bytes, got {self.chunk_size}")
        if self.split_size < 0 or self.split_duration < 0:
            raise ValueError("--split-size and --split-duration must be ≥ 0 (0: no splitting)")
        if self.flush_interval_s <= 0:
            raise ValueError(f"--flush-interval-s must be > 0, got {self.flush_interval_s}")


def restart_path(path: Path) -> Path:
    """Where a restarted recorder writes: `path` if it is free, else the first free FILE_rN."""
    n = 0
    out = path
    while out.exists():
        n += 1
        out = path.with_name(f"{path.stem}_r{n}{path.suffix or '.mcap'}")
    return out


def _git_revision() -> str:
    try:
        here = Path(__file__).resolve().parent.parent
        out = subprocess.run(
            ["git", "-C", str(here), "describe", "--always", "--dirty", "--abbrev=40"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


class Recorder:
    """The recorder's bus side (callbacks) and file side (the writer thread)."""

    def __init__(self, node: Node, cfg: RecorderConfig) -> None:
        self.node = node
        self.cfg = cfg
        self.keys = node.keys
        self._obs_key, self._control_key = node.keys.obs, node.keys.control
        """Built once: a key's property checks its names each time (a tenth of the writer)."""
        self.queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        """(key, message, receive time), or a whole batch (key, batch, None): the writer's."""
        self.heads = HeadReader()
        """Envelopes of the batched messages, read from their heads."""
        self.tracker = SequenceTracker()
        self.undecodable: dict[str, int] = {}
        self.received = 0
        self.received_bytes = 0
        self.alive: set[str] = set()
        self.stop_seen: float | None = None
        self.started = False
        self.checkpoint: bytes | None = None
        self._gaps_written = 0
        self._ckpt_thread: threading.Thread | None = None
        self._subs: list[Any] = []
        self.progress = ProgressReport(node.session, node.keys, node.name)
        """How far the writer has got, for the loop's window (`runtime.gate`)."""
        meta = {
            "run": self.keys.run,
            "task": cfg.task,
            "git_revision": _git_revision(),
            "versions": json.dumps(_versions()),
            "host": platform.node(),
            "pid": str(os.getpid()),
            "started_ns": str(time.time_ns()),
            "argv": json.dumps(sys.argv),
            "launch_file": str(cfg.launch_file or ""),
            "chunk_size": str(cfg.chunk_size),
            "flush_interval_s": str(cfg.flush_interval_s),
        }
        self.writer = LogWriter(
            restart_path(cfg.out) if cfg.restarted else cfg.out,
            meta,
            chunk_size=cfg.chunk_size,
            flush_interval_s=cfg.flush_interval_s,
            split_size=cfg.split_size,
            split_duration_s=cfg.split_duration,
            closing_metadata=self._closing_metadata,
        )
        if cfg.launch_file is not None:
            try:
                self.writer.add_attachment(
                    cfg.launch_file.name, "application/toml", cfg.launch_file.read_bytes()
                )
            except OSError as e:
                node.log.warning("cannot attach launch file %s: %s", cfg.launch_file, e)
        self._thread = threading.Thread(target=self._drain, name="mcap-writer", daemon=True)
        self._thread.start()

    # --- bus side: Zenoh's threads; keep these short ------------------------------------------

    def subscribe(self) -> None:
        """Declares the subscribers: every key of the run, and its liveliness tokens.

        Also the last messages restarted processes hand over from their predecessors, which
        are recorded on the keys they were first sent on. Then it asks for the world's scene,
        in case it went out before this recorder listened.
        """
        session = self.node.session
        on_sample = self.queue.put

        def on_put(sample: zenoh.Sample) -> None:
            keep_thread_state()
            on_sample((str(sample.key_expr), sample.payload.to_bytes(), time.time_ns()))

        def on_alive(sample: zenoh.Sample) -> None:
            keep_thread_state()
            alive = sample.kind == zenoh.SampleKind.PUT
            on_sample((str(sample.key_expr), alive, time.time_ns()))

        def on_batch(sample: zenoh.Sample) -> None:  # a process's lockstep messages
            keep_thread_state()
            on_sample((str(sample.key_expr), sample.payload.to_bytes(), None))  # the writer's

        def on_last(sample: zenoh.Sample) -> None:  # a predecessor's last message, handed over
            keep_thread_state()
            key = self.keys.of_last(str(sample.key_expr))
            on_sample((key, sample.payload.to_bytes(), time.time_ns()))

        cb = zenoh.handlers.Callback(on_put, indirect=False)
        self._subs.append(session.declare_subscriber(f"{self.keys.prefix}/**", cb))
        last = zenoh.handlers.Callback(on_last, indirect=False)
        self._subs.append(session.declare_subscriber(self.keys.all_last, last))
        batch = zenoh.handlers.Callback(on_batch, indirect=False)
        self._subs.append(session.declare_subscriber(self.keys.all_batch, batch))
        # Every callback on Zenoh's thread, so liveliness changes join the queue in the order
        # they came in among the samples (a default callback has a Python thread of its own).
        alive = zenoh.handlers.Callback(on_alive, indirect=False)
        self._subs.append(
            session.liveliness().declare_subscriber(self.keys.all_alive, alive, history=True)
        )
        fetch_latched(
            session, self.keys.scene, lambda key, data: on_sample((key, data, time.time_ns()))
        )

    def unsubscribe(self) -> None:
        """Undeclares the subscribers: nothing more enters the queue."""
        for sub in self._subs:
            sub.undeclare()
        self._subs.clear()

    # --- file side: the writer thread ---------------------------------------------------------

    def _drain(self) -> None:
        """Writes what the queue holds, then sleeps a poll period.

        One wake-up per period, not per message: waking on every sample cost the loop a thread
        switch per message.
        """
        q, writer = self.queue, self.writer
        while True:
            while True:
                try:
                    item = q.get_nowait()
                except queue.Empty:
                    break
                if item is _STOP:
                    return
                try:
                    if item[2] is None:
                        self._handle_batch(item[0], item[1])
                    else:
                        self._handle(*item)
                except Exception as e:  # a bad sample must not stop the recording
                    self.node.fail(f"recorder could not write a sample on {item[0]}: {e!r}")
            self.progress.flush()
            n_files = len(writer.files)
            writer.tick()
            if len(writer.files) != n_files:
                self.node.log.info("split: now writing %s", writer.current)
            time.sleep(WRITER_POLL_S)

    def _handle_batch(self, key: str, blob: bytes) -> None:
        """Writes a batch's messages (`runtime.batch`), each logged at its own send stamp."""
        items = unpack(blob, self.keys.prefix)
        if items is None:  # recorded raw on the batch's key, and counted
            self._handle(key, blob, time.time_ns())
            return
        for item_key, data in items:
            self._handle(item_key, data, 0)

    def _handle(self, key: str, data: bytes | bool, log_time: int) -> None:
        """Writes one message; `log_time` 0: from a batch, logged at the message's send stamp."""
        if isinstance(data, bool):  # a liveliness change
            name = self.keys.process_of_alive(key)
            if data:
                self.alive.add(name)
                self.tracker.forget(name)  # back after a restart: its seq starts again at 0
            else:
                self.alive.discard(name)
            self.writer.write_liveliness(key, name, data, log_time)
            return
        self.received += 1
        self.received_bytes += len(data)
        if log_time:
            env = peek(data)
        else:  # from a batch: its head read, and logged at its send stamp, not at the arrival
            env = self.heads.read(key, data)
            log_time = env.stamp_ns if env is not None else time.time_ns()
        if env is None:
            n = self.undecodable[key] = self.undecodable.get(key, 0) + 1
            if n <= 5:
                self.node.log.warning("undecodable message #%d on %s: recorded raw", n, key)
            self.writer.write(key, data, log_time, None)
            return
        verdict = self.tracker.check(key, env.sender, env.seq, log_time, env.stamp_ns)
        if verdict == "gap":
            g = self.tracker.gaps[-1]
            self.node.log.warning(
                "gap: %d messages of %s on %s missing from seq %d",
                g.count,
                g.sender,
                key,
                g.first_missing,
            )
        if verdict == "repeat" and not self.cfg.keep_repeats:
            return
        self.writer.write(key, data, log_time, env, carry=env.schema == WorldScene.SCHEMA)
        if key == self._obs_key:
            self.progress.took(env.step)
        if key == self._control_key:
            self._on_control(env)
        self.node.last_step = max(self.node.last_step, env.step)

    def _on_control(self, env: Envelope) -> None:
        body = env.body if isinstance(env.body, dict) else {}
        kind = body.get("kind")
        if kind == "start" and not self.started:
            self.started = True
            self.writer.add_metadata(
                "becca.start",
                {"seed": str(body.get("seed")), "steps": str(body.get("steps")), "step": env.step},
            )
        elif kind == "done" and env.sender == "world":
            self.fetch_checkpoint()
        elif kind == "stop" and self.stop_seen is None:
            self.node.log.info("stop received: finishing once the others are gone")
            self.stop_seen = time.monotonic()
            self.fetch_checkpoint()

    def fetch_checkpoint(self) -> None:
        """Asks the agent for its checkpoint in the background (once)."""
        if not self.cfg.checkpoint or self._ckpt_thread is not None:
            return

        def ask() -> None:
            try:
                replies = self.node.session.get(self.keys.checkpoint, timeout=CHECKPOINT_TIMEOUT_S)
                for reply in replies:
                    if reply.ok is not None:
                        self.checkpoint = reply.ok.payload.to_bytes()
                        break
            except Exception as e:  # the agent or the session may be going down
                self.node.log.warning("checkpoint query failed: %s", e)

        self._ckpt_thread = threading.Thread(target=ask, name="checkpoint", daemon=True)
        self._ckpt_thread.start()

    def _closing_metadata(self) -> dict[str, dict[str, str]]:
        gaps = self.tracker.summary(self._gaps_written)
        self._gaps_written = len(self.tracker.gaps)
        return {
            "becca.gaps": gaps,
            "becca.recorder": {
                "received": str(self.received),
                "received_bytes": str(self.received_bytes),
                "written": str(self.writer.messages),
                "undecodable": json.dumps(self.undecodable),
                "ended_ns": str(time.time_ns()),
            },
        }

    def done_lingering(self) -> bool:
        """True once `stop` was seen and the other processes are gone (or linger_s passed)."""
        if self.stop_seen is None:
            return False
        others = self.alive - {self.node.name}
        return not others or time.monotonic() - self.stop_seen > self.cfg.linger_s

    def finish(self) -> None:
        """Drains the queue, attaches the checkpoint and finishes the file."""
        self.fetch_checkpoint()  # no-op if asked already; else the agent may still answer
        self.unsubscribe()
        self.queue.put(_STOP)
        self._thread.join()
        if self._ckpt_thread is not None:
            self._ckpt_thread.join(CHECKPOINT_TIMEOUT_S)
        if self.checkpoint is not None:
            self.writer.add_attachment(
                "agent.ckpt", "application/x-becca-checkpoint", self.checkpoint
            )
        self.writer.close()
        missing = self.tracker.missing
        self.node.log.info(
            "wrote %d messages (%.1f MB received) to %s; %s",
            self.writer.messages,
            self.received_bytes / 1e6,
            ", ".join(map(str, self.writer.files)),
            f"{missing} MESSAGES MISSING in {len(self.tracker.gaps)} gaps"
            if missing
            else "no gaps",
        )

    def stats(self) -> dict[str, Any]:
        """The recorder's numbers in its stats message."""
        return {
            "recorded": self.writer.messages,
            "recorded_bytes": self.writer.bytes,
            "queued": self.queue.qsize(),
            "gaps": len(self.tracker.gaps),
            "missing": self.tracker.missing,
            "undecodable": sum(self.undecodable.values()),
            "file": str(self.writer.current),
        }


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m recorder.node`."""
    cfg = tyro.cli(RecorderConfig, args=argv)
    configure_logging("recorder", cfg.log_level)
    with Node("recorder", cfg) as node:
        rec = Recorder(node, cfg)
        node.extra_stats = rec.stats
        try:
            rec.subscribe()
            node.announce()

            def tick() -> None:
                if rec.done_lingering():
                    node.stopping.set()

            code = node.run_forever(tick)
        finally:
            rec.finish()
    return code


if __name__ == "__main__":
    sys.exit(main())
