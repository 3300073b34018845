"""Preprocessing process: obs(k) → sensors(k) for the agent, action(k) → command(k) for the world.

Both maps are pure functions of their input, so a repeated input is simply answered again.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import tyro

from launch.node import Node, NodeConfig, configure_logging
from schemas.messages import Action, Command, Observation, Sensors

from .registry import make


@dataclass
class PreprocessConfig(NodeConfig):
    """Preprocessing process of a run."""

    task: str = "grid1d"
    """Registered task whose preprocessing this process runs."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.preprocess_node`."""
    cfg = tyro.cli(PreprocessConfig, args=argv)
    configure_logging("preprocess", cfg.log_level)
    task = make(cfg.task)
    pre = task.preprocess
    with Node("preprocess", cfg, task.interface()) as node:
        sensors_out = node.stream(node.keys.sensors)
        command_out = node.stream(node.keys.command)

        def on_obs(msg: Observation) -> None:
            sensors_out.send(
                Sensors, msg.step, values=pre.sensors(msg.arrays), basic=pre.basic(msg.arrays)
            )
            node.last_step = msg.step

        def on_action(msg: Action) -> None:
            command_out.send(Command, msg.step, arrays=pre.command(msg.values))

        node.subscribe(node.keys.obs, Observation, on_obs)
        node.subscribe(node.keys.action, Action, on_action)
        node.follow_control()
        node.announce()
        return node.run_forever()


if __name__ == "__main__":
    sys.exit(main())
