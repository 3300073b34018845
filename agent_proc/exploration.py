"""Exploration: now and then act at random, or only observe, instead of deliberating (2012).

Both chances are 0 by default: the planner's optimism about causes not yet tried explores
where it can pay (`planner.py`), and a random action costs reward in the steps the suite
scores. They stay for ablations and for worlds where a user wants the 2012 behaviour.
"""

from __future__ import annotations

import enum

import numpy as np

from .params import AgentParams

__all__ = ["Exploration", "Mode"]


class Mode(enum.IntEnum):
    """What the agent does with this step's action."""

    DELIBERATE = 0
    """Deliberative and reactive selection from the model."""
    EXPLORE = 1
    """One random action channel at full strength (reaction still adds)."""
    OBSERVE = 2
    """No action at all: watch what the world does by itself."""


class Exploration:
    """Draws the step's mode: observe, explore (with a random channel), or deliberate."""

    def __init__(self, n_actions: int, params: AgentParams) -> None:
        """Uses the probabilities in `params`."""
        self.n_actions = n_actions
        self.observe = params.observe_probability
        self.explore = params.explore_probability

    def draw(self, rng: np.random.Generator) -> tuple[Mode, int]:
        """Returns the mode and, when exploring, the random channel (else -1)."""
        u = rng.random()
        if u < self.observe:
            return Mode.OBSERVE, -1
        if u < self.observe + self.explore and self.n_actions:
            return Mode.EXPLORE, int(rng.integers(self.n_actions))
        return Mode.DELIBERATE, -1
