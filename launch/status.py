"""`becca status`: the live processes of runs on the bus and their latest stats, like `dora top`.

A process is live while its liveliness token `becca/<run>/@alive/<process>` exists; its stats
(`becca/<run>/<process>/stats`, twice a second) give host, pid, step rate, last step and the
messages it rejected. Machine launchers (`becca/<run>/@machine/<name>`) are listed too.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import zenoh

from runtime.zenoh_config import ZenohSettings, build_config
from schemas.errors import MessageRejected
from schemas.keys import ROOT
from schemas.messages import Stats, decode

__all__ = ["Status", "gather", "format_table"]

COLUMNS = (
    ("run", "RUN"),
    ("process", "PROCESS"),
    ("host", "HOST"),
    ("pid", "PID"),
    ("steps_per_s", "STEPS/S"),
    ("last_step", "LAST STEP"),
    ("rejected", "REJECTED"),
    ("uptime_s", "UPTIME S"),
)
"""Table columns: row key and heading."""


@dataclass
class Status:
    """List the live processes of runs on the bus, with their latest stats (like `dora top`).

    Reads the liveliness tokens `becca/<run>/@alive/<process>` and each process's stats stream
    for --wait seconds, then prints one row per process.
    """

    run: str | None = None
    """Only this run (default: every run seen)."""
    connect: tuple[str, ...] = ()
    """Endpoints to connect to: a machine's `listen` endpoint of the launch file, or the router."""
    mode: Literal["peer", "client"] = "peer"
    """Zenoh mode of the status session (client: through a router)."""
    wait: float = 1.5
    """Seconds to listen for tokens and stats (processes send stats twice a second)."""
    json: bool = False
    """Print the processes as one JSON object instead of a table."""
    launch: Path | None = None
    """Join as a process of this launch file's --machine would (its endpoints, its TLS
    certificates) instead of --connect; --run defaults to the file's run."""
    machine: str | None = None
    """With --launch: the machine to join as (default: the supervisor's)."""
    cfg: tuple[str, ...] = ()
    """Zenoh config overrides KEY:VALUE (JSON5 value), e.g. TLS certificate paths."""

    def main(self) -> int:
        """Prints the live processes; returns the exit code."""
        run = self.run
        if self.launch is not None:
            from .auth import STATUS_USER, as_user
            from .launchfile import load
            from .machines import machine_settings

            spec = load(self.launch)
            machine = self.machine or spec.supervisor
            _, settings = machine_settings(spec, machine)
            settings = as_user(spec, settings, STATUS_USER, machine)
            settings.cfg += self.cfg
            run = run or spec.run
        else:
            settings = ZenohSettings(
                self.mode,
                self.connect,
                multicast=None if not self.connect else False,
                cfg=self.cfg,
            )
        rows = gather(settings, run, self.wait)
        print(json.dumps({"processes": rows}) if self.json else format_table(rows))
        return 0


def gather(settings: ZenohSettings, run: str | None = None, wait_s: float = 1.5) -> list[dict]:
    """One row per live process (and machine launcher) of `run` (default: every run) on the bus."""
    runs = run or "*"
    lock = threading.Lock()
    alive: dict[tuple[str, str], str] = {}  # (run, name) -> "process" | "machine"
    stats: dict[tuple[str, str], tuple[float, dict[str, Any]]] = {}

    def on_token(sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")  # becca/<run>/@alive|@machine/<name>
        kind = "process" if parts[2] == "@alive" else "machine"
        with lock:
            if sample.kind == zenoh.SampleKind.PUT:
                alive[parts[1], parts[3]] = kind
            else:
                alive.pop((parts[1], parts[3]), None)

    def on_stats(sample: zenoh.Sample) -> None:
        try:
            msg = decode(sample.payload.to_bytes(), Stats)
        except MessageRejected:
            return
        with lock:
            stats[msg.run, msg.sender] = (time.monotonic(), msg.values)

    with zenoh.open(build_config(settings)) as session:
        for what in ("@alive", "@machine"):
            session.liveliness().declare_subscriber(
                f"{ROOT}/{runs}/{what}/*", on_token, history=True
            )
        session.declare_subscriber(f"{ROOT}/{runs}/*/stats", on_stats)
        time.sleep(wait_s)
        now = time.monotonic()
        with lock:
            found = dict(alive)
            latest = dict(stats)
    rows = []
    for (r, name), kind in sorted(found.items(), key=lambda kv: (kv[0][0], kv[1], kv[0][1])):
        t, values = latest.get((r, name), (None, {}))
        rejected = values.get("rejected", {})
        rows.append(
            {
                "run": r,
                "process": name if kind == "process" else f"[machine {name}]",
                "kind": kind,
                "host": values.get("host"),
                "pid": values.get("pid"),
                "last_step": values.get("last_step"),
                "steps_per_s": values.get("steps_per_s"),
                "rejected": sum(rejected.values()) if kind == "process" and values else None,
                "rejected_by_reason": rejected,
                "uptime_s": values.get("uptime_s"),
                "stats_age_s": None if t is None else round(now - t, 2),
            }
        )
    return rows


def format_table(rows: list[dict]) -> str:
    """The rows as a fixed-width table."""
    if not rows:
        return "no live becca processes found (is --connect a machine's or the router's endpoint?)"
    cells = [[h for _, h in COLUMNS]]
    for row in rows:
        cells.append(["-" if row[k] is None else str(row[k]) for k, _ in COLUMNS])
    widths = [max(len(r[i]) for r in cells) for i in range(len(COLUMNS))]
    return "\n".join(
        "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in cells
    )
