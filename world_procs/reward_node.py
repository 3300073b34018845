"""Reward calculator process: obs(k) → reward(k) in [-1, 1]."""

from __future__ import annotations

import sys
from dataclasses import dataclass

import tyro

from launch.node import Node, NodeConfig, configure_logging
from schemas.messages import Control, Observation, Reward

from .registry import make


@dataclass
class RewardConfig(NodeConfig):
    """Reward calculator process of a run."""

    task: str = "grid1d"
    """Registered task whose reward calculator this process runs."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.reward_node`."""
    cfg = tyro.cli(RewardConfig, args=argv)
    configure_logging("reward", cfg.log_level)
    task = make(cfg.task)
    calc = task.reward
    with Node("reward", cfg, task.interface()) as node:
        reward_out = node.stream(node.keys.reward)

        def on_obs(msg: Observation) -> None:
            reward_out.send(Reward, msg.step, value=calc.reward(msg.arrays))
            node.last_step = msg.step

        def on_control(msg: Control) -> None:
            if msg.kind == "stop":
                node.stopping.set()

        node.subscribe(node.keys.obs, Observation, on_obs)
        node.subscribe(node.keys.control, Control, on_control)
        node.announce()
        return node.run_forever()


if __name__ == "__main__":
    sys.exit(main())
