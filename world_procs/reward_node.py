"""Reward calculator process: obs(k) → reward(k) in [-1, 1].

It also keeps the run's reward bookkeeping (sum, last-quarter mean, a digest of the whole
sequence) and reports it in its stats, so the supervisor never has to sit on the per-step path.
"""

from __future__ import annotations

import collections
import hashlib
import struct
import sys
from dataclasses import dataclass
from typing import Any

import tyro

from launch.node import Node, NodeConfig, configure_logging
from schemas.messages import Control, Observation, Reward

from .registry import make

RECENT = 100
"""Steps in the running mean reward shown while the run goes."""


@dataclass
class RewardConfig(NodeConfig):
    """Reward calculator process of a run."""

    task: str = "grid1d"
    """Registered task whose reward calculator this process runs."""


class RewardLedger:
    """Running totals of the rewards sent, and a sha256 of the sequence, for the run summary."""

    def __init__(self) -> None:
        self.steps = 0
        self.count = 0
        self.total = 0.0
        self.last_quarter = 0.0
        self.recent: collections.deque[float] = collections.deque(maxlen=RECENT)
        self._digest = hashlib.sha256()

    def add(self, step: int, value: float) -> None:
        """Books reward(step); call once per step, in order."""
        self.count += 1
        self.total += value
        if self.steps and step >= self.steps - max(1, self.steps // 4):
            self.last_quarter += value
        self.recent.append(value)
        self._digest.update(struct.pack("<d", value))

    def stats(self) -> dict[str, Any]:
        """What the supervisor reports: score is the mean reward over the last quarter."""
        n_quarter = max(1, self.steps // 4)
        return {
            "rewards": self.count,
            "reward_sum": self.total,
            "recent_mean_reward": sum(self.recent) / len(self.recent) if self.recent else 0.0,
            "score": self.last_quarter / n_quarter
            if self.steps and self.count >= self.steps
            else None,
            "reward_digest": self._digest.hexdigest(),
        }


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.reward_node`."""
    cfg = tyro.cli(RewardConfig, args=argv)
    configure_logging("reward", cfg.log_level)
    task = make(cfg.task)
    calc = task.reward
    ledger = RewardLedger()
    with Node("reward", cfg, task.interface()) as node:
        reward_out = node.stream(node.keys.reward)
        node.extra_stats = ledger.stats
        sent: dict[int, bytes] = {}

        def on_obs(msg: Observation) -> None:
            if msg.step in sent:  # a re-sent observation: answer with the same reward
                reward_out.put_raw(sent[msg.step])
                return
            value = calc.reward(msg.arrays)
            sent.clear()
            sent[msg.step] = reward_out.send(Reward, msg.step, value=value)
            ledger.add(msg.step, value)
            node.last_step = msg.step

        def on_control(msg: Control) -> None:
            if msg.kind == "start" and not ledger.steps:
                ledger.steps = msg.steps or 0

        node.subscribe(node.keys.obs, Observation, on_obs)
        node.follow_control(on_control)
        node.announce()
        return node.run_forever()


if __name__ == "__main__":
    sys.exit(main())
