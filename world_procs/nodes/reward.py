"""Reward calculator process: obs(k) → reward(k) in [-1, 1].

It also keeps the run's reward bookkeeping (sum, last-quarter mean, a digest of the whole
sequence) and reports it in its stats, so the supervisor never has to sit on the per-step path.
With a ledger (`--ledger FILE`, or one in its state folder) every booked reward is journaled before it is sent, so a calculator killed
and restarted by its launcher rebuilds the ledger from the file and the run's summary stays that
of a clean run.
"""

from __future__ import annotations

import collections
import hashlib
import math
import struct
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import tyro

from runtime.journal import Journal, read_journal
from runtime.node import Node, NodeConfig, configure_logging
from schemas.messages import Control, Observation, Reward

from ..base import Arrays, RewardCalc
from ..registry import spec

RECENT = 100
"""Steps in the running mean reward shown while the run goes."""


@dataclass
class RewardConfig(NodeConfig):
    """Reward calculator process of a run."""

    task: str = "grid1d"
    """Registered task whose reward calculator this process runs."""
    ledger: Path | None = None
    """Journal every booked reward here; if the file has records, rebuild the ledger from them
    first (default: `ledger` in the state folder its launcher gives a calculator with a restart
    policy)."""

    def ledger_path(self) -> Path | None:
        """The ledger journal: `--ledger`, else one in the state folder, else none."""
        if self.ledger is not None:
            return self.ledger
        return None if self.state_dir is None else self.state_dir / "ledger"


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


class RewardSource(Protocol):
    """A reward added to (or in place of) the world's own: the trainer's clicks, for one."""

    def observe(self, step: int, obs: Arrays) -> None:
        """Sees obs(step) as soon as it arrives, while its reward may still be held."""

    def reward(self, step: int, obs: Arrays, world: float | None) -> float:
        """The reward of `step`, given the world's own (None when the run leaves it out)."""


class RewardStage:
    """The reward calculator's side of the lockstep protocol: one reward per observation.

    With `period_s` > 0 the reward of a step is held until that long after the previous one
    was sent (and computed only then, so a source sees everything up to the release): a
    person can then watch each step, and the lockstep loop runs at that pace.
    """

    def __init__(
        self,
        node: Node,
        calc: RewardCalc | None,
        source: RewardSource | None = None,
        period_s: float = 0.0,
        journal: Path | None = None,
    ) -> None:
        if calc is None and source is None:
            raise ValueError("RewardStage: needs the world's reward calculator, a source, or both")
        self.node = node
        self.calc = calc
        self.source = source
        self.period_s = period_s
        self.ledger = RewardLedger()
        self.out = node.publisher(node.keys.reward)
        self.sent: dict[int, bytes] = {}
        self.held: Observation | None = None
        self.last_release = -math.inf
        self.booked: tuple[int, float] | None = None
        """The last step booked and its reward: a re-sent obs of it is answered, not booked."""
        self.journal = None if journal is None else self._reopen(journal)
        node.extra_stats = self.ledger.stats
        node.subscribe(node.keys.obs, Observation, self.on_obs)
        node.follow_control(self.on_control)

    def on_obs(self, msg: Observation) -> None:
        """Answers a re-sent step with the same reward; holds or sends a new one."""
        if msg.step in self.sent:
            self.out.put_raw(self.sent[msg.step])
            return
        if self.booked is not None and msg.step <= self.booked[0]:
            if msg.step == self.booked[0]:  # booked by our previous self, maybe never sent
                self.sent[msg.step] = self.out.send(Reward, msg.step, value=self.booked[1])
            return
        if self.held is not None and self.held.step == msg.step:
            return  # already waiting for its release
        self.held = msg
        if self.source is not None:
            self.source.observe(msg.step, msg.arrays)
        self.tick()

    def tick(self) -> None:
        """Sends the held reward once its period has passed."""
        if self.held is None or time.monotonic() < self.last_release + self.period_s:
            return
        msg, self.held = self.held, None
        world = None if self.calc is None else self.calc.reward(msg.arrays)
        if self.source is not None:
            value = self.source.reward(msg.step, msg.arrays, world)
        else:
            assert world is not None  # __init__ refuses a stage with neither
            value = world
        value = min(1.0, max(-1.0, float(value)))
        self.ledger.add(msg.step, value)
        self.booked = (msg.step, value)
        if self.journal is not None:  # before sending: a reward sent is always booked
            self.journal.append({"step": msg.step, "value": value})
        self.sent.clear()
        self.sent[msg.step] = self.out.send(Reward, msg.step, value=value)
        self.last_release = time.monotonic()
        self.node.last_step = msg.step

    def _reopen(self, path: Path) -> Journal:
        """Rebuilds the ledger from the journal of a previous self, then appends to it."""
        for rec in read_journal(path):
            if "steps" in rec:
                self.ledger.steps = int(rec["steps"])
            else:
                self.ledger.add(int(rec["step"]), float(rec["value"]))
                self.booked = (int(rec["step"]), float(rec["value"]))
        if self.booked is not None:
            self.node.last_step = self.booked[0]
            self.node.log.info(
                "rebuilt the ledger from %s: %d rewards up to step %d",
                path,
                self.ledger.count,
                self.booked[0],
            )
        return Journal(path)

    def on_control(self, msg: Control) -> None:
        """The run's length, from its first `start`, sizes the ledger's last quarter."""
        if msg.kind == "start" and not self.ledger.steps:
            self.ledger.steps = msg.steps or 0
            if self.journal is not None:
                self.journal.append({"steps": self.ledger.steps})


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m world_procs.nodes.reward`."""
    cfg = tyro.cli(RewardConfig, args=argv)
    configure_logging("reward", cfg.log_level)
    declared = spec(cfg.task)  # only its reward calculator is made: no world, no preprocessing
    with Node("reward", cfg, declared.observation_interface()) as node:
        RewardStage(node, declared.make_reward(), journal=cfg.ledger_path())
        node.announce()
        return node.run_forever()


if __name__ == "__main__":
    sys.exit(main())
