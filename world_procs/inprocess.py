"""Runs a task and an agent in one process, with no transport: the reference loop.

The distributed run must produce exactly the rewards this loop produces for the same seed, so
it doubles as the oracle for the lockstep tests and as bench loop's no-transport baseline.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .base import Task, agent_inputs

__all__ = ["StepAgent", "run_inprocess"]


class StepAgent(Protocol):
    """Anything that maps (sensors, reward) to an action vector, as `agent_proc.Agent` does."""

    def step(self, sensors: np.ndarray, reward: float) -> np.ndarray:
        """Returns actions in [0, 1] for the current sensors and the reward just received."""
        ...


def run_inprocess(task: Task, agent: StepAgent, steps: int, seed: int | None = None) -> np.ndarray:
    """Steps `task` with `agent` for `steps` steps and returns the reward of each step.

    Step k: obs(k) → sensors(k), reward(k) → action(k) → command(k) → obs(k+1).
    """
    obs = task.world.reset(seed=seed)
    rewards = np.empty(steps)
    for k in range(steps):
        reward = task.reward.reward(obs)
        rewards[k] = reward
        pre = task.preprocess
        action = agent.step(agent_inputs(pre.sensors(obs), pre.basic(obs)), reward)
        obs = task.world.step(task.preprocess.command(action))
    return rewards
