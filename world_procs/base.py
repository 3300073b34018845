"""The three parts of a task, each of which runs as its own process: world, preprocessing, reward.

The split follows the paper's figure 1: the world (embodiment and environment) emits raw
observations and applies commands; preprocessing turns observations into sensors in [0, 1] and
the agent's actions in [0, 1] into world commands; the reward calculator turns observations into
a reward in [-1, 1]. Observations and commands are dicts of named numpy arrays described by
`ArraySpec`s, so the transport can validate them without knowing the world.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from schemas.interface import Interface
from schemas.specs import ArraySpec

__all__ = ["agent_inputs", "Arrays", "Oracle", "World", "Preprocess", "RewardCalc", "Task"]

Arrays = dict[str, np.ndarray]
"""Named arrays: the payload of an observation or a command."""
_NO_BASIC = np.zeros(0)

Oracle = Callable[[Arrays], np.ndarray]
"""A policy that knows the task's rules: maps an observation (not sensors) to actions in [0, 1].

It sees the world's raw observation, so it runs only in-process; the suite uses its score as the
best achievable one when it normalises an agent's score."""


def agent_inputs(sensors: np.ndarray, basic: np.ndarray) -> np.ndarray:
    """What the agent reads (the paper's figure 1): the sensors, then the basic features."""
    return np.concatenate((sensors, basic)) if basic.size else sensors


class World(abc.ABC):
    """A seedable world stepped in lockstep: `reset` gives obs(0), `step(command(k))` gives obs(k+1).

    Worlds here are continuing tasks (the paper's worlds never end an episode); a reset starts the
    world afresh from a seed. `close()` is idempotent and worlds work as context managers.
    """

    family: ClassVar[str]
    """The task family the world belongs to (recorded in checkpoints)."""
    obs_spec: ClassVar[dict[str, ArraySpec]]
    command_spec: ClassVar[dict[str, ArraySpec]]
    on_restart: ClassVar[Literal["resume", "reset"]] = "resume"
    """What a world process restarted mid-run does. resume: it replays the run's commands from
    the seed, which rebuilds its state exactly (a deterministic simulation); reset: it starts
    afresh from the seed at the run's current step (a world whose state cannot be rebuilt)."""

    @abc.abstractmethod
    def reset(self, *, seed: int | None = None) -> Arrays:
        """Starts afresh; the same seed gives the same trajectory for the same commands."""

    @abc.abstractmethod
    def step(self, command: Arrays) -> Arrays:
        """Applies one command and returns the next observation."""

    def close(self) -> None:  # noqa: B027 - most worlds hold nothing to release
        """Releases resources; safe to call more than once."""

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class Preprocess(abc.ABC):
    """Maps observations to sensors in [0, 1] and actions in [0, 1] to world commands."""

    sensor_names: ClassVar[tuple[str, ...]]
    action_names: ClassVar[tuple[str, ...]]
    basic_names: ClassVar[tuple[str, ...]] = ()
    """Names of the engineered basic features `basic()` returns (none by default)."""

    @property
    def n_sensors(self) -> int:
        """Number of sensor channels the agent sees."""
        return len(self.sensor_names)

    @property
    def n_actions(self) -> int:
        """Number of action channels the agent drives."""
        return len(self.action_names)

    @abc.abstractmethod
    def sensors(self, obs: Arrays) -> np.ndarray:
        """Returns a float64 vector of `n_sensors` values in [0, 1]."""

    def basic(self, obs: Arrays) -> np.ndarray:
        """Basic features in [0, 1] engineered from the observation, one per `basic_names`."""
        return _NO_BASIC

    @abc.abstractmethod
    def command(self, action: np.ndarray) -> Arrays:
        """Turns an action vector of `n_actions` values in [0, 1] into a world command."""


class RewardCalc(abc.ABC):
    """Computes the task's reward in [-1, 1] from an observation."""

    @abc.abstractmethod
    def reward(self, obs: Arrays) -> float:
        """Returns the reward for the observation."""


@dataclass
class Task:
    """One world with the preprocessing and reward calculator that define a task on it."""

    name: str
    world: World
    preprocess: Preprocess
    reward: RewardCalc
    oracle: Oracle | None = None
    """Optional rule-knowing policy for this task (used only to normalise benchmark scores)."""

    def interface(self) -> Interface:
        """The sizes and specs every message of a run on this task must match."""
        return Interface(
            n_sensors=self.preprocess.n_sensors,
            n_actions=self.preprocess.n_actions,
            n_basic=len(self.preprocess.basic_names),
            obs_spec=dict(self.world.obs_spec),
            command_spec=dict(self.world.command_spec),
            sensor_names=self.preprocess.sensor_names,
            action_names=self.preprocess.action_names,
            family=self.world.family,
        )
