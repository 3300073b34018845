"""The recorder's commands: `becca log info|echo|repair FILE` and `becca replay FILE`.

Each is a dataclass whose field docstrings are its `--help`, and whose `main()` runs it;
`launch/cli.py` only wires them into `becca`. Nothing heavy is imported until a command runs.
"""

from __future__ import annotations

import json
import logging
import signal
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tyro

__all__ = ["LogEcho", "LogInfo", "LogRepair", "Replay", "format_message"]

log = logging.getLogger("becca")

ARRAY_PREVIEW = 8
"""Values of an array shown by `log echo` without --arrays."""


def _show(value: Any, full: bool) -> Any:
    import numpy as np

    if isinstance(value, np.ndarray):
        if full or value.size <= ARRAY_PREVIEW:
            return value.tolist()
        flat = value.ravel()
        shown = ", ".join(f"{x:.4g}" for x in flat[:ARRAY_PREVIEW])
        return f"{value.dtype}{list(value.shape)} [{shown}, …]"
    if isinstance(value, dict):
        return {k: _show(v, full) for k, v in value.items()}
    return value


def format_message(topic: str, log_time: int, data: bytes, encoding: str, full: bool) -> str:
    """One line of `becca log echo`: time, key, then the decoded message or why it is not."""
    from schemas.errors import MessageRejected
    from schemas.messages import decode

    head = f"{log_time / 1e9:.6f} {topic}"
    if encoding == "json":
        return f"{head} {data.decode(errors='replace')}"
    try:
        msg = decode(data)
    except MessageRejected as e:
        return f"{head} <undecodable, {len(data)} bytes: {e}>"
    fields = {
        k: _show(v, full)
        for k, v in vars(msg).items()
        if k not in ("run", "stamp_ns") and not k.startswith("_")
    }
    return f"{head} {msg.SCHEMA} {json.dumps(fields, default=str)}"


@dataclass
class LogInfo:
    """Print an MCAP log's channels, message counts, duration, gaps, metadata and attachments."""

    file: tyro.conf.Positional[Path]
    """The MCAP log (a truncated or damaged one is read as far as it goes)."""
    json: bool = False
    """Print the information as one JSON object."""

    def main(self) -> int:
        """Prints the log's summary; returns the exit code."""
        from .reader import format_info, info

        i = info(self.file)
        print(json.dumps(i) if self.json else format_info(i))
        if not i["complete"]:
            log.warning(
                "%s is incomplete; `becca log repair %s` writes a complete copy",
                self.file,
                self.file,
            )
        return 0


@dataclass
class LogEcho:
    """Print the decoded messages of an MCAP log, one per line."""

    file: tyro.conf.Positional[Path]
    """The MCAP log."""
    key: str = "**"
    """Key expression of the channels to print, e.g. becca/demo/reward/reward or **/reward."""
    limit: int = 0
    """Print at most this many messages (0: all)."""
    arrays: bool = False
    """Print array values in full (default: dtype, shape and the first values)."""

    def main(self) -> int:
        """Prints the messages; returns the exit code."""
        import zenoh

        from .reader import LogReader

        pattern = zenoh.KeyExpr(self.key)
        reader = LogReader(self.file)
        n = 0
        for m in reader.messages():
            if not pattern.intersects(zenoh.KeyExpr(m.topic)):
                continue
            print(format_message(m.topic, m.log_time, m.data, m.encoding, self.arrays))
            n += 1
            if self.limit and n >= self.limit:
                break
        reader.warn_if_damaged()
        return 0


@dataclass
class LogRepair:
    """Write a complete copy of a truncated or damaged MCAP log: every readable chunk."""

    file: tyro.conf.Positional[Path]
    """The damaged log."""
    out: Path | None = None
    """Where to write the copy (default: FILE.repaired.mcap beside FILE)."""

    def main(self) -> int:
        """Writes the copy and prints what it recovered; returns the exit code."""
        from .reader import repair

        report = repair(self.file, self.out)
        print(json.dumps(report))
        log.info(
            "recovered %d messages from %d chunks (%d damaged, %d bytes lost) into %s",
            report["messages"],
            report["chunks"],
            report["bad_chunks"],
            report["bytes_lost"],
            report["out"],
        )
        return 0


@dataclass
class Replay:
    """Replay an MCAP log onto the bus (--bus), or show it in Rerun (--rrd, --serve, --spawn).

    --rrd writes a Rerun recording, --serve serves the log in the web viewer from this machine,
    --spawn shows it in a native viewer (it needs a display).
    """

    file: tyro.conf.Positional[Path]
    """The MCAP log."""
    bus: bool = False
    """Republish the messages onto Zenoh with their original timing scaled by --rate."""
    rrd: Path | None = None
    """Convert the log into this Rerun .rrd file."""
    spawn: bool = False
    """Show the log in a spawned Rerun viewer (needs a display)."""
    serve: bool = False
    """Serve the log in the Rerun web viewer on --web-port until interrupted (prints its URL)."""
    web_port: int = 9090
    """Port of the web viewer's page for --serve."""
    grpc_port: int = 9876
    """Port of the gRPC server that holds the served recording."""
    web_host: str = "127.0.0.1"
    """Interface the served viewer binds; any other than loopback lets other machines watch."""
    rate: float = 1.0
    """Playback speed factor (2: twice as fast); 0: as fast as possible, nothing dropped."""
    loop: bool = False
    """Start again from the beginning at the end (until interrupted)."""
    start: float = 0.0
    """Skip the first S seconds of the log."""
    duration: float = 0.0
    """Replay only D seconds from --start (0: to the end)."""
    keys: str = "**"
    """Key expression of the channels to replay."""
    remap: tuple[str, ...] = ()
    """Key prefix rewrites FROM=TO, e.g. becca/old/world=becca/new/world."""
    run: str | None = None
    """Replay as run ID: rewrites becca/<old>/ keys and the messages' run field."""
    wait_subscribers_s: float = 0.0
    """Before replaying, wait up to this long until every key has a subscriber."""
    zenoh_config: Path | None = None
    """Zenoh JSON5 config file for the replay session (default: peer on loopback)."""
    connect: tuple[str, ...] = ()
    """Zenoh endpoints to connect to, e.g. tcp/127.0.0.1:7447."""

    def main(self) -> int:
        """Replays or converts the log; returns the exit code."""
        return _replay(self)


def _replay(cmd: Replay) -> int:
    if not (cmd.bus or cmd.spawn or cmd.serve) and cmd.rrd is None:
        log.error(
            "replay needs --bus (onto Zenoh), --rrd OUT.rrd (a Rerun recording), "
            "--spawn (a Rerun viewer) or --serve (the Rerun web viewer)"
        )
        return 2
    if cmd.rrd is not None:
        from .rerun_export import to_rrd

        result = to_rrd(cmd.file, cmd.rrd)
        print(json.dumps(result))
    if cmd.spawn or cmd.serve:
        from .rerun_export import to_viewer
        from .rerun_serve import ServedViewer

        stop = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
        served = ServedViewer(cmd.web_host, cmd.web_port, cmd.grpc_port) if cmd.serve else None
        with to_viewer(cmd.file, served) as shown:
            print(json.dumps(shown.info), flush=True)
            if served is not None:
                log.info("serving the log at %s; Ctrl-C to stop", served.web_url)
                stop.wait()
    if not cmd.bus:
        return 0
    import zenoh

    from runtime.zenoh_config import ZenohSettings, build_config

    from .replay import ReplayOptions, parse_remaps, replay

    opts = ReplayOptions(
        rate=cmd.rate,
        loop=cmd.loop,
        start_s=cmd.start,
        duration_s=cmd.duration,
        keys=cmd.keys,
        remap=parse_remaps(cmd.remap),
        run=cmd.run,
        wait_subscribers_s=cmd.wait_subscribers_s,
    )
    settings = ZenohSettings(config_file=cmd.zenoh_config, connect=tuple(cmd.connect))
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with zenoh.open(build_config(settings)) as session:
        result = replay(session, cmd.file, opts, stop.is_set)
    print(json.dumps(result))
    return 0
