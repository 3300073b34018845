"""Exploration: act at random instead of deliberating, now and then or when dissatisfied.

Two kinds:

- The 2012 kind: a chance per step of one random action, or of only observing. Both chances
  are 0 by default: the planner's optimism about causes not yet tried explores where it can
  pay (`planner.py`), and a random action costs reward in the steps the suite scores. They
  stay for ablations and for worlds where a user wants the 2012 behaviour.
- Restlessness: an agent whose running average reward sits near the worst reward it has seen
  has found no way out with its model, so it now and then holds one random action for a while
  (a geometric number of steps, mean `restless_steps`). The chance per step of starting is
  `restless_probability * dissatisfaction**2`, with dissatisfaction = average / worst in [0, 1]
  (0 while the average is not negative). Why held: MountainCar's flag needs a swing built over
  many steps in one direction; single random steps never leave the valley. Holding random
  actions for 20 steps (no agent) reaches the flag 12-16 times in 30,000 steps, one step at a
  time 0 times. With this rule the planner then learns to swing: 8-40 flags in the last quarter
  over seeds 0-4 (`becca bench suite`), none without it (a learning test checks both). Why the
  square: an agent halfway out of its worst (MountainCar once it swings) explores a quarter as
  often. Where the average is positive or far from the worst (every other task of the suite)
  it does not fire after the first steps, and their scores did not move.
  This is the temporally extended epsilon-greedy idea, gated by dissatisfaction.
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
        """Uses the probabilities in `params`; nothing seen yet, no action held."""
        self.n_actions = n_actions
        self.observe = params.observe_probability
        self.explore = params.explore_probability
        self.restless = params.restless_probability
        self.hold_end = 1.0 / params.restless_steps
        """Chance per step that a held action ends (geometric holds of mean `restless_steps`)."""
        self.horizon = params.dissatisfaction_horizon
        self.average = 0.0
        """Running average reward (time constant `dissatisfaction_horizon` steps)."""
        self.worst = 0.0
        """Worst reward seen so far (at most 0)."""
        self.held = -1
        """Channel held by restlessness (-1: none)."""
        self.left = 0
        """Steps the held channel still has to run."""

    @property
    def dissatisfaction(self) -> float:
        """How close the running average is to the worst reward seen: 0 (not negative) to 1."""
        if self.worst >= 0.0 or self.average >= 0.0:
            return 0.0
        return min(1.0, self.average / self.worst)

    def draw(self, rng: np.random.Generator, reward: float) -> tuple[Mode, int]:
        """Returns the mode and, when exploring, the random channel (else -1).

        Args:
            rng: The agent's generator.
            reward: The reward of this step, for the running average.
        """
        self.watch(reward)
        if self.left > 0:
            self.left -= 1
            return Mode.EXPLORE, self.held
        u = rng.random()
        if u < self.observe:
            return Mode.OBSERVE, -1
        u -= self.observe
        if u < self.explore and self.n_actions:
            return Mode.EXPLORE, int(rng.integers(self.n_actions))
        u -= self.explore
        if u < self.restless * self.dissatisfaction**2 and self.n_actions:
            self.held = int(rng.integers(self.n_actions))
            self.left = int(rng.geometric(self.hold_end)) - 1
            return Mode.EXPLORE, self.held
        return Mode.DELIBERATE, -1

    def watch(self, reward: float) -> None:
        """Follows the running average and the worst reward (on every step, whoever acts)."""
        self.average += (reward - self.average) / self.horizon
        self.worst = min(self.worst, reward)

    def state(self) -> dict[str, float | int]:
        """What restores this exploration exactly."""
        return {"average": self.average, "worst": self.worst, "held": self.held, "left": self.left}

    def load_state(self, state: dict[str, float | int]) -> None:
        """Restores what `state()` returned."""
        self.average = float(state["average"])
        self.worst = float(state["worst"])
        self.held = int(state["held"])
        self.left = int(state["left"])
