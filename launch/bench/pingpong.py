"""A raw Zenoh relay: the transport floor that `becca bench loop` compares the run against.

No codec, no validation, no handlers: each relay republishes raw bytes from one key to the
next. Arranged like the lockstep loop's critical path (world → preprocess → agent →
preprocess → world), a round trip costs what four hops of bare Zenoh cost on this machine.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from dataclasses import dataclass

import tyro
import zenoh

from runtime.zenoh_config import ZenohSettings, build_config


@dataclass
class RelayConfig:
    """Republish every sample of each `--sub` key on the matching `--pub` key."""

    sub: tuple[str, ...]
    """Keys to relay from."""
    pub: tuple[str, ...]
    """Keys to relay to, one per `--sub`."""
    alive: str
    """Liveliness token to declare once relaying."""
    zenoh: ZenohSettings
    """How to join the bus."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m launch.bench.pingpong`."""
    cfg = tyro.cli(RelayConfig, args=argv)
    if len(cfg.sub) != len(cfg.pub):
        raise SystemExit(f"--sub has {len(cfg.sub)} keys but --pub has {len(cfg.pub)}")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with zenoh.open(build_config(cfg.zenoh)) as session:
        subs = []
        for src, dst in zip(cfg.sub, cfg.pub, strict=True):
            pub = session.declare_publisher(dst, congestion_control=zenoh.CongestionControl.BLOCK)
            subs.append(session.declare_subscriber(src, lambda s, p=pub: p.put(s.payload)))
        token = session.liveliness().declare_token(cfg.alive)
        bench = os.getppid()
        while not stop.wait(0.5) and os.getppid() == bench:  # a killed bench leaves no relay
            pass
        token.undeclare()
        for sub in subs:  # before the session closes: a late sample must not put on a closed one
            sub.undeclare()
    return 0


if __name__ == "__main__":
    sys.exit(main())
