"""Preprocessing process: obs(k) → sensors(k) for the agent, action(k) → command(k) for the world.

Both maps are pure functions of their input. A re-sent input (the same message again: same
sender, sequence number and step) is answered with the same bytes as the first time, so the
receiver and the recorder see one message per step however often the world or agent re-sends;
a new message for the same step (from a restarted world or agent) is answered afresh.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass

import tyro

from runtime.node import Node, NodeConfig, Publisher, configure_logging
from schemas.messages import Action, Command, Message, Observation, Sensors

from ..registry import make


@dataclass
class PreprocessConfig(NodeConfig):
    """Preprocessing process of a run."""

    task: str = "grid1d"
    """Registered task whose preprocessing this process runs."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.nodes.preprocess`."""
    cfg = tyro.cli(PreprocessConfig, args=argv)
    configure_logging("preprocess", cfg.log_level)
    task = make(cfg.task)  # only its preprocessing is made: never the world
    pre = task.preprocess
    with Node("preprocess", cfg, task.interface()) as node:
        sensors_out = node.publisher(node.keys.sensors)
        command_out = node.publisher(node.keys.command)
        answered: dict[str, tuple[tuple[str, int, int], bytes]] = {}
        """Output key → the input it last answered (sender, seq, step) and the answer's bytes."""

        def answer(out: Publisher, msg: Message, build: Callable[[], bytes]) -> None:
            which = (msg.sender, msg.seq, msg.step)
            last = answered.get(out.key)
            if last is not None and last[0] == which:
                out.put_raw(last[1])
            else:
                answered[out.key] = (which, build())

        def on_obs(msg: Observation) -> None:
            answer(
                sensors_out,
                msg,
                lambda: sensors_out.send(
                    Sensors, msg.step, values=pre.sensors(msg.arrays), basic=pre.basic(msg.arrays)
                ),
            )
            node.last_step = msg.step

        def on_action(msg: Action) -> None:
            answer(
                command_out,
                msg,
                lambda: command_out.send(Command, msg.step, arrays=pre.command(msg.values)),
            )

        node.subscribe(node.keys.obs, Observation, on_obs)
        node.subscribe(node.keys.action, Action, on_action)
        node.follow_control()
        node.serve_interface()  # the agent knows no world: it learns the interface here
        node.announce()
        return node.run_forever()


if __name__ == "__main__":
    sys.exit(main())
