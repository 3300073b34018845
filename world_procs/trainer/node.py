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

import tyro

from runtime.hosts import is_loopback
from runtime.node import Node, configure_logging

from ..nodes.reward import RewardStage
from ..registry import spec
from .clicks import ClickQueue
from .config import TrainerConfig
from .script import ScriptError, load_script
from .server import WebServer
from .source import TrainerSource, TrainerView
from .web import LOOPBACK_HOSTS, make_app

__all__ = ["main"]

TICK_S = 0.01
"""How often a held reward is checked for release: the pace's resolution."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.trainer.node`."""
    cfg = tyro.cli(TrainerConfig, args=argv)
    log = configure_logging("reward", cfg.log_level)
    declared = spec(cfg.task)  # only its reward calculator is made: no world, no preprocessing
    iface = declared.observation_interface()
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
        stage = RewardStage(node, declared.make_reward(), source, cfg.period_s, cfg.ledger_path())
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
