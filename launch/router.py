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
from typing import Any

import zenoh

from runtime.zenoh_config import ZenohSettings, build_config
from schemas.keys import ROOT

__all__ = ["run_router"]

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
