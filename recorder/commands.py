"""The `becca log ...` and `becca replay` commands (parsed in launch/cli.py, run here)."""

from __future__ import annotations

import json
import logging
import signal
import threading
from typing import Any

import numpy as np
import zenoh

from schemas.errors import MessageRejected
from schemas.messages import decode

from .reader import LogReader, format_info, info, repair

__all__ = ["run_command", "format_message"]

log = logging.getLogger("becca")

ARRAY_PREVIEW = 8
"""Values of an array shown by `log echo` without --arrays."""


def _show(value: Any, full: bool) -> Any:
    if isinstance(value, np.ndarray):
        if full or value.size <= ARRAY_PREVIEW:
            return value.tolist()
        flat = value.ravel()
        return f"{value.dtype}{list(value.shape)} [{', '.join(f'{x:.4g}' for x in flat[:ARRAY_PREVIEW])}, …]"
    if isinstance(value, dict):
        return {k: _show(v, full) for k, v in value.items()}
    return value


def format_message(topic: str, log_time: int, data: bytes, encoding: str, full: bool) -> str:
    """One line of `becca log echo`: time, key, then the decoded message or why it is not."""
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


def run_command(cmd: Any) -> int:
    """Runs LogInfo, LogEcho, LogRepair or Replay from launch/cli.py; returns the exit code."""
    name = type(cmd).__name__
    if name == "LogInfo":
        i = info(cmd.file)
        print(json.dumps(i) if cmd.json else format_info(i))
        if not i["complete"]:
            log.warning(
                "%s is incomplete; `becca log repair %s` writes a complete copy", cmd.file, cmd.file
            )
        return 0
    if name == "LogEcho":
        pattern = zenoh.KeyExpr(cmd.key)
        reader = LogReader(cmd.file)
        n = 0
        for m in reader.messages():
            if not pattern.intersects(zenoh.KeyExpr(m.topic)):
                continue
            print(format_message(m.topic, m.log_time, m.data, m.encoding, cmd.arrays))
            n += 1
            if cmd.limit and n >= cmd.limit:
                break
        reader.warn_if_damaged()
        return 0
    if name == "LogRepair":
        report = repair(cmd.file, cmd.out)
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
    if name == "Replay":
        return _replay(cmd)
    raise AssertionError(f"unhandled command {cmd!r}")


def _replay(cmd: Any) -> int:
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

        stop = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
        print(json.dumps(to_viewer(cmd.file, serve=cmd.serve, web_port=cmd.web_port)), flush=True)
        if cmd.serve:
            log.info("serving the web viewer on port %d; Ctrl-C to stop", cmd.web_port)
            stop.wait()
    if not cmd.bus:
        return 0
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
