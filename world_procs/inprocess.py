"""Runs a task and a policy in one process, with no transport: the one reference loop.

Step k: obs(k) → sensors(k), basic(k), reward(k) → action(k) → command(k) → obs(k+1), exactly
as the world, preprocessing, reward and agent processes pass them over the bus, so a
distributed run gives the rewards this loop gives for the same seed. What steps a task
in-process goes through `rollout`: `run_inprocess` (an agent), the suite's runs, the benchmarks
(`becca bench restart`'s uninterrupted reference too), `becca render` and the conformance
checks' trajectories (`world_procs.check`, through `on_step`). Two loops step worlds on their
own, and say why: `check.check_snapshot` (a world restored from a snapshot must go on without
a reset) and a world process's comeback (`nodes/comeback.py`, which replays journalled
commands).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np

from .base import Arrays, Oracle, Task, agent_inputs

__all__ = ["Act", "Step", "StepAgent", "oracle_policy", "rollout", "run_inprocess"]


class StepAgent(Protocol):
    """Anything that maps (sensors, reward) to an action vector, as `agent_proc.Agent` does."""

    def step(self, sensors: np.ndarray, reward: float) -> np.ndarray:
        """Returns actions in [0, 1] for the current sensors and the reward just received."""
        ...


Act = Callable[[Arrays, np.ndarray, float], np.ndarray]
"""A policy of the loop: (obs(k), the agent's inputs(k), reward(k)) → action(k) in [0, 1]."""


class Step(NamedTuple):
    """What one step of the loop saw and did, for an `on_step` observer."""

    k: int
    obs: Arrays
    sensors: np.ndarray
    basic: np.ndarray
    reward: float
    action: np.ndarray
    command: Arrays


def rollout(
    task: Task,
    steps: int,
    seed: int | None = None,
    *,
    agent: StepAgent | None = None,
    act: Act | None = None,
    on_step: Callable[[Step], None] | None = None,
) -> np.ndarray:
    """Steps `task` for `steps` steps with an agent or a policy; returns each step's reward.

    Args:
        task: The task (its world is made here if it is not yet).
        steps: Steps to run.
        seed: Seed of the world's reset.
        agent: Acts on the agent's inputs (the sensors, then the basic features) and the reward.
        act: Or a policy that also sees the raw observation (an oracle, a scripted sequence).
        on_step: Called with each `Step` before the world applies its command (so the world's
            state is still that of obs(k)).

    Raises:
        ValueError: Not exactly one of `agent` and `act` is given.
    """
    if (agent is None) == (act is None):
        raise ValueError("rollout: give an agent or a policy (act), not both or neither")
    world = task.world
    pre, calc = task.preprocess, task.reward
    agent_step = None if agent is None else agent.step
    obs = world.reset(seed=seed)
    rewards = np.empty(steps)
    for k in range(steps):
        reward = calc.reward(obs)
        rewards[k] = reward
        sensors, basic = pre.sensors(obs), pre.basic(obs)
        inputs = agent_inputs(sensors, basic)
        action = agent_step(inputs, reward) if agent_step else act(obs, inputs, reward)  # type: ignore[misc]
        command = pre.command(action)
        if on_step is not None:
            on_step(Step(k, obs, sensors, basic, reward, action, command))
        obs = world.step(command)
    return rewards


def run_inprocess(
    task: Task,
    agent: StepAgent,
    steps: int,
    seed: int | None = None,
    on_step: Callable[[Step], None] | None = None,
) -> np.ndarray:
    """Steps `task` with `agent` for `steps` steps and returns the reward of each step."""
    return rollout(task, steps, seed, agent=agent, on_step=on_step)


def oracle_policy(oracle: Oracle) -> Act:
    """The loop's policy for a task's oracle, which reads the raw observation."""
    return lambda obs, inputs, reward: np.asarray(oracle(obs), dtype=np.float64)
