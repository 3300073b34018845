"""Trainer process: the run's reward stage with a person's (or a script's) clicks added.

It is the reward calculator of `world_procs.nodes.reward` (same keys, ledger and digest) with a
`TrainerSource`: reward(k) = clip(world reward + clicks landing on step k, fading over the
next steps). It serves the trainer's page on --host:--port (loopback unless told otherwise,
with a token off loopback), and with --period-s holds each reward that long after the
previous one, so the lockstep loop runs at a pace a person can follow.
"""

from __future__ import annotations

import contextlib
import sys
from dataclasses import dataclass
from pathlib import Path

import tyro

from runtime.node import Node, configure_logging

from ..nodes.reward import RewardConfig, RewardStage
from ..registry import make
from .clicks import ClickQueue
from .script import ScriptError, load_script
from .server import WebServer, is_loopback
from .source import TrainerSource, TrainerView
from .web import LOOPBACK_HOSTS, make_app

__all__ = ["TrainerConfig", "main"]

DEFAULT_PORT = 8765
"""The page's default port."""
DEFAULT_PERIOD_S = 0.5
"""Default pace of a run with the page: 2 steps/s, slow enough to watch and click, well
below the world's 1 s re-send of an unanswered observation."""
MAX_PERIOD_S = 5.0
"""Longest pace allowed: the world times out a step after 10 s."""
TICK_S = 0.01
"""How often a held reward is checked for release: the pace's resolution."""


@dataclass
class TrainerConfig(RewardConfig):
    """Trainer process: the reward stage, with reward and punish clicks from a page or a script."""

    script: Path | None = None
    """A trainer script (TOML: clicks by step, an optional rule) replayed step by step."""
    web: bool = True
    """Serve the trainer's page."""
    host: str = "127.0.0.1"
    """Interface the page is served on; anything but loopback needs --token."""
    port: int = DEFAULT_PORT
    """Port of the page (0: any free one, logged at startup)."""
    token: str | None = None
    """Secret every page request must carry as ?token=...; required off loopback."""
    period_s: float = DEFAULT_PERIOD_S
    """Hold each reward this long after the previous one (0: lockstep speed)."""
    world_reward: bool = True
    """Add the world's own reward to the clicks; --no-world-reward: the clicks are the reward."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.period_s <= MAX_PERIOD_S:
            raise ValueError(
                f"--period-s must be between 0 and {MAX_PERIOD_S:g} s (the world times out a"
                f" step after 10 s), got {self.period_s:g}"
            )
        if self.web and not is_loopback(self.host) and not self.token:
            raise ValueError(
                f"serving the trainer page on {self.host} lets anyone who reaches it train the"
                " robot: give --token SECRET (open the page as /?token=SECRET)"
            )
        if not self.web and self.script is None:
            raise ValueError("a trainer with --no-web needs --script FILE: nothing would click")


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.trainer.node`."""
    cfg = tyro.cli(TrainerConfig, args=argv)
    log = configure_logging("reward", cfg.log_level)
    task = make(cfg.task)  # only its reward calculator is made: never the world
    iface = task.interface()
    script = None
    if cfg.script is not None:
        try:
            script = load_script(cfg.script)
            script.check(dict(iface.obs_spec), str(cfg.script))
        except ScriptError as e:
            log.error("%s", e)
            return 2
    queue = ClickQueue()
    view = TrainerView(cfg.task, cfg.period_s, cfg.world_reward)
    with Node("reward", cfg, iface) as node:
        source = TrainerSource(
            queue, view, script, cfg.world_reward, run_steps=lambda: stage.ledger.steps
        )
        stage = RewardStage(node, task.reward, source, cfg.period_s, cfg.ledger_path())
        node.extra_stats = lambda: stage.ledger.stats() | source.stats()
        log.info(
            "trainer: %s%s, %s, one reward per %g s",
            "page" if cfg.web else "no page",
            f" and script {cfg.script}" if script else "",
            "plus the world's reward" if cfg.world_reward else "without the world's reward",
            cfg.period_s,
        )
        with contextlib.ExitStack() as page:
            if cfg.web:
                try:
                    hosts = (*LOOPBACK_HOSTS, cfg.host) if is_loopback(cfg.host) else ("*",)
                    app = make_app(view, queue, cfg.token, hosts)
                    page.enter_context(WebServer(app, cfg.host, cfg.port))
                except OSError as e:
                    log.error("%s", e)
                    return 1
            node.announce()
            return node.run_forever(stage.tick, TICK_S)


if __name__ == "__main__":
    sys.exit(main())
