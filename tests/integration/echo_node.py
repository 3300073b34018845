"""A process that answers every message on `--sub` with the same bytes on `--pub`, from the handler.

It runs as the loop's processes do, with every Zenoh pool on one thread (the test sets
ZENOH_RUNTIME), so a put from its handler is one the thread that drains the send queue makes
itself: `test_beside_the_fast_loop.py` sends it 200 KB messages.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import tyro
import zenoh

from runtime.node import Node, NodeConfig, configure_logging
from runtime.threadstate import keep_thread_state


@dataclass
class EchoConfig(NodeConfig):
    """An echo of one key onto another."""

    sub: str = "becca/echo/in"
    """The key it answers."""
    pub: str = "becca/echo/out"
    """The key it answers on."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m echo_node`."""
    cfg = tyro.cli(EchoConfig, args=argv)
    configure_logging("echo", cfg.log_level)
    with Node("echo", cfg) as node:
        out = node.publisher(cfg.pub)

        def on_sample(sample: zenoh.Sample) -> None:
            keep_thread_state()
            out.put_raw(sample.payload.to_bytes())

        sub = node.session.declare_subscriber(
            cfg.sub, zenoh.handlers.Callback(on_sample, indirect=False)
        )
        node.announce()
        code = node.run_forever()
        sub.undeclare()
    return code


if __name__ == "__main__":
    sys.exit(main())
