"""Monitor process: logs the run's progress from every process's stats, every few seconds.

A light process for a machine without the supervisor (a headless robot computer): one log line
per period with each process's last step and step rate. It touches nothing on the step path, so
it can be restarted mid-run (`restart = "always"`) and simply picks up the next stats.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import tyro

from runtime.node import Node, NodeConfig, configure_logging
from schemas.messages import Stats

__all__ = ["MonitorConfig", "main"]


@dataclass
class MonitorConfig(NodeConfig):
    """Monitor process of a run."""

    every_s: float = 5.0
    """Seconds between two progress lines."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m launch.monitor`."""
    cfg = tyro.cli(MonitorConfig, args=argv)
    log = configure_logging("monitor", cfg.log_level)
    latest: dict[str, dict] = {}
    next_line = time.monotonic() + cfg.every_s

    def on_stats(msg: Stats) -> None:
        latest[msg.sender] = msg.values

    def tick() -> None:
        nonlocal next_line
        if time.monotonic() < next_line or not latest:
            return
        next_line += cfg.every_s
        log.info(
            "progress: %s",
            ", ".join(
                f"{name} step {v.get('last_step')} at {v.get('steps_per_s')}/s"
                for name, v in sorted(latest.items())
                if name != "monitor"
            ),
        )

    with Node("monitor", cfg) as node:
        node.subscribe(node.keys.all_stats, Stats, on_stats)
        node.follow_control()
        node.announce()
        return node.run_forever(tick, period_s=0.1)


if __name__ == "__main__":
    sys.exit(main())
