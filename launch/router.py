"""`becca router`: a Zenoh session in router mode, the meeting point of machines.

Machines that cannot reach each other directly (NAT, different subnets, no multicast) connect
to the router instead: in client mode every message goes through it; in peer mode it also
gossips the peers' locators. It logs each session that connects or leaves and each process of a
run that comes or goes, and stays up until SIGINT or SIGTERM.
"""

from __future__ import annotations

import logging
import signal
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from runtime.zenoh_config import ZenohSettings, build_config
from schemas.keys import ROOT

__all__ = ["Router", "run_router"]

log = logging.getLogger("router")


def _on_transport(event: Any) -> None:
    t = event.transport
    what = "connected" if event.kind == zenoh.SampleKind.PUT else "left"
    log.info("%s %s %s", str(t.whatami).lower().rsplit(".", 1)[-1], t.zid, what)


def _on_alive(sample: zenoh.Sample) -> None:
    key = str(sample.key_expr)  # becca/<run>/@alive/<process>
    parts = key.split("/")
    what = "alive" if sample.kind == zenoh.SampleKind.PUT else "gone"
    log.info("run %s: process %s %s", parts[1], parts[-1], what)


@dataclass
class Router:
    """Run a Zenoh router: the meeting point of machines that cannot reach each other directly.

    Stays up until SIGINT or SIGTERM and logs every session that connects or leaves, and every
    process of a run that comes and goes. Name it in a launch file as `[run] router = [...]`.
    """

    listen: tuple[str, ...] = ()
    """Endpoints to listen on (default: the --launch file's `[run] router`, else tcp/0.0.0.0:7447)."""
    connect: tuple[str, ...] = ()
    """Other routers to connect to."""
    zenoh_config: Path | None = None
    """Zenoh JSON5 config file applied first (e.g. TLS); the flags above replace its endpoints."""
    launch: Path | None = None
    """A launch file with [auth] and/or [tls]: accept only its users, and let each publish only
    under its own process's keys (the access policy generated from the file); with [tls], listen
    with the run's router certificate and require one of the run's CA from every session."""

    def main(self) -> int:
        """Serves until SIGINT or SIGTERM; returns the exit code."""
        from .launchfile import load

        spec = load(self.launch) if self.launch is not None else None
        listen = self.listen or (spec.router if spec else ()) or ("tcp/0.0.0.0:7447",)
        settings = ZenohSettings("router", self.connect, listen, False, self.zenoh_config)
        if spec is not None:
            from .router_config import router_settings

            settings = router_settings(spec, settings)
        return run_router(settings)


def run_router(settings: ZenohSettings) -> int:
    """Serves as a router on `settings` until SIGINT or SIGTERM; returns the exit code."""
    stop = threading.Event()

    def on_signal(signum: int, _frame: Any) -> None:
        log.info("received %s, stopping", signal.Signals(signum).name)
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    with zenoh.open(build_config(settings)) as session:
        session.info.declare_transport_events_listener(_on_transport, history=True)
        session.liveliness().declare_subscriber(f"{ROOT}/*/@alive/*", _on_alive, history=True)
        log.info(
            "router %s listening on %s%s",
            session.info.zid(),
            ", ".join(settings.listen) or "(config file)",
            f", connected to {', '.join(settings.connect)}" if settings.connect else "",
        )
        while not stop.wait(0.2):
            pass
    log.info("router stopped")
    return 0
