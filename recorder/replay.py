"""Replay of a log onto the bus, like `ros2 bag play`.

Messages are republished in file order on their recorded keys (after remapping), with the
original gaps between their receive times divided by `rate`. At rate 0 they go out as fast as
the publishers allow: publishers block under congestion instead of dropping, so every message
reaches every matched subscriber. Liveliness records are not replayed (they are not messages).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import msgpack
import zenoh

from schemas.keys import ROOT, RunKeys

from .reader import LogError, LogMessage, LogReader

__all__ = ["ReplayOptions", "replay", "parse_remaps", "selected"]

log = logging.getLogger("replay")


@dataclass
class ReplayOptions:
    """What to replay and how fast."""

    rate: float = 1.0
    """Speed factor; 0: as fast as possible."""
    loop: bool = False
    """Start again at the end, until interrupted."""
    start_s: float = 0.0
    """Skip this many seconds from the first message."""
    duration_s: float = 0.0
    """Replay only this many seconds (0: to the end)."""
    keys: str = "**"
    """Key expression of the channels to replay."""
    remap: tuple[tuple[str, str], ...] = ()
    """Key prefix rewrites (from, to), applied in order, first match wins."""
    run: str | None = None
    """New run id: rewrites `becca/<old>/` and each message's `run` field."""
    wait_subscribers_s: float = 0.0
    """Wait up to this long until every publisher has a matching subscriber."""

    def __post_init__(self) -> None:
        if self.rate < 0:
            raise ValueError(f"--rate must be ≥ 0 (0: as fast as possible), got {self.rate}")
        if self.start_s < 0 or self.duration_s < 0:
            raise ValueError("--start and --duration must be ≥ 0 seconds")
        if self.run is not None:
            RunKeys(self.run)  # validates the name


def parse_remaps(items: Sequence[str]) -> tuple[tuple[str, str], ...]:
    """`FROM=TO` strings as pairs; raises `ValueError` naming a malformed one."""
    out = []
    for item in items:
        src, sep, dst = item.partition("=")
        if not sep or not src or not dst:
            raise ValueError(f"--remap expects FROM=TO key prefixes, got {item!r}")
        out.append((src.rstrip("/"), dst.rstrip("/")))
    return tuple(out)


def _remap(key: str, remaps: Sequence[tuple[str, str]]) -> str:
    for src, dst in remaps:
        if key == src or key.startswith(src + "/"):
            return dst + key[len(src) :]
    return key


def _rewrite_run(data: bytes, run: str) -> bytes:
    obj = msgpack.unpackb(data, raw=False, strict_map_key=False)
    if isinstance(obj, dict) and "run" in obj:
        obj["run"] = run
        return msgpack.packb(obj, use_bin_type=True)
    return data


def selected(path: Path, opts: ReplayOptions) -> Iterator[LogMessage]:
    """The log's messages that `opts` selects (keys, time window), in file order.

    The window is measured from the file's first message.
    """
    pattern = zenoh.KeyExpr(opts.keys)
    matches: dict[str, bool] = {}
    reader = LogReader(path)
    t0: int | None = None
    for m in reader.messages():
        if m.encoding == "json":  # liveliness records
            continue
        if t0 is None:
            t0 = m.log_time
        # Not in time order: the loop's messages are logged at their send stamps, and written
        # as their batches arrive (`runtime.batch`), so a window is chosen message by message.
        rel = (m.log_time - t0) / 1e9
        if opts.start_s and rel < opts.start_s:
            continue
        if opts.duration_s and rel > opts.start_s + opts.duration_s:
            continue
        ok = matches.get(m.topic)
        if ok is None:
            ok = matches[m.topic] = pattern.intersects(zenoh.KeyExpr(m.topic))
        if ok:
            yield m
    reader.warn_if_damaged()


def replay(
    session: zenoh.Session,
    path: Path,
    opts: ReplayOptions,
    should_stop: Callable[[], bool] = lambda: False,
) -> dict[str, float | int]:
    """Publishes the selected messages of `path` on `session`; returns counts and timing.

    Raises:
        LogError: the file is not a log, or holds no message that `opts` selects.
    """
    remaps = list(opts.remap)
    old_run = None
    if opts.run is not None:
        old_run = _log_run(path)
        if old_run is not None:
            remaps.append((f"{ROOT}/{old_run}", f"{ROOT}/{opts.run}"))
    pubs: dict[str, zenoh.Publisher] = {}
    sent = sent_bytes = 0
    t_start = time.monotonic()
    passes = 0
    while True:
        passes += 1
        base_log: int | None = None
        base_wall = time.monotonic()
        n_this_pass = 0
        for m in selected(path, opts):
            if should_stop():
                break
            key = _remap(m.topic, remaps)
            pub = pubs.get(key)
            if pub is None:
                pub = pubs[key] = session.declare_publisher(
                    key, congestion_control=zenoh.CongestionControl.BLOCK
                )
                _wait_matching(pub, opts.wait_subscribers_s)
            if opts.rate > 0:
                if base_log is None:
                    base_log, base_wall = m.log_time, time.monotonic()
                due = base_wall + (m.log_time - base_log) / 1e9 / opts.rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            data = m.data
            if opts.run is not None and m.encoding == "msgpack":
                data = _rewrite_run(data, opts.run)
            pub.put(data)
            sent += 1
            n_this_pass += 1
            sent_bytes += len(data)
        if n_this_pass == 0 and passes == 1:
            raise LogError(f"{path}: no message matches --keys {opts.keys!r} in the time window")
        if not opts.loop or should_stop():
            break
    wall = time.monotonic() - t_start
    for pub in pubs.values():
        pub.undeclare()
    return {
        "messages": sent,
        "bytes": sent_bytes,
        "passes": passes,
        "wall_s": round(wall, 3),
        "messages_per_s": round(sent / wall, 1) if wall > 0 else 0.0,
    }


def _wait_matching(pub: zenoh.Publisher, timeout_s: float) -> None:
    if timeout_s <= 0:
        return
    deadline = time.monotonic() + timeout_s
    while not pub.matching_status.matching:
        if time.monotonic() > deadline:
            log.warning(
                "no subscriber for %s after %.1f s; replaying anyway", pub.key_expr, timeout_s
            )
            return
        time.sleep(0.01)


def _log_run(path: Path) -> str | None:
    """The run id the log was recorded from (its metadata, else its first message's key)."""
    reader = LogReader(path)
    for r in reader.messages():
        meta = reader.metadata_named("becca.recording")
        if meta and meta.get("run"):
            return meta["run"]
        parts = r.topic.split("/")
        return parts[1] if len(parts) > 2 and parts[0] == ROOT else None
    return None
