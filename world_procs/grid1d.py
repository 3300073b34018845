"""grid1d: the paper's one-dimensional grid world (9 positions on a ring).

Rules (BECCA's grid_1D): 8 actions step +1..+4 and -1..-4, several active actions add up; reward
+1 at position 3 and -1 at position 8, minus an energy cost per unit of step size; with a small
probability each step the world jumps to a random position, so the agent must keep acting.

| sensor      | meaning                         | range  |
|-------------|---------------------------------|--------|
| position_i  | 1 when at position i, i = 0..8  | {0, 1} |

| action  | meaning             |
|---------|---------------------|
| step+n  | move n cells up     |
| step-n  | move n cells down   |
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from schemas.specs import ArraySpec

from .base import Arrays, Preprocess, RewardCalc, Task, World

N_POSITIONS = 9
"""Cells on the ring (the paper's nine discrete states)."""
STEP_SIZES = np.array([1, 2, 3, 4, -1, -2, -3, -4], dtype=np.float64)
"""Signed step of each action channel."""
STEP_MAGNITUDES = np.abs(STEP_SIZES)
"""Step size of each action channel, for the energy cost."""
REWARD_POSITION = 3
"""The cell that pays +1."""
PUNISH_POSITION = 8
"""The cell that costs -1."""
ENERGY_COST = 0.01
"""Reward lost per unit of total step size: acting is not free."""
JUMP_PROBABILITY = 0.1
"""Chance per step of a random jump, so a policy must keep correcting."""


class Grid1DWorld(World):
    """The ring itself: holds the position, applies steps and random jumps."""

    family = "grid1d"
    obs_spec: ClassVar[dict[str, ArraySpec]] = {
        "position": ArraySpec("position", (1,), "int64"),
        "effort": ArraySpec("effort", (1,), "float64"),
    }
    command_spec: ClassVar[dict[str, ArraySpec]] = {
        "step": ArraySpec("step", (1,), "int64"),
        "effort": ArraySpec("effort", (1,), "float64"),
    }

    def __init__(self, jump_probability: float = JUMP_PROBABILITY) -> None:
        if not 0.0 <= jump_probability <= 1.0:
            raise ValueError(f"jump_probability must lie in [0, 1], got {jump_probability}")
        self.jump_probability = jump_probability
        self._rng = np.random.default_rng()
        self._position = 0

    def _obs(self, effort: float) -> Arrays:
        return {
            "position": np.array([self._position], dtype=np.int64),
            "effort": np.array([effort], dtype=np.float64),
        }

    def reset(self, *, seed: int | None = None) -> Arrays:
        """Places the agent at a random cell drawn from the seed."""
        self._rng = np.random.default_rng(seed)
        self._position = int(self._rng.integers(N_POSITIONS))
        return self._obs(0.0)

    def step(self, command: Arrays) -> Arrays:
        """Moves by the commanded step, then maybe jumps."""
        self._position = (self._position + int(command["step"][0])) % N_POSITIONS
        if self._rng.random() < self.jump_probability:
            self._position = int(self._rng.integers(N_POSITIONS))
        return self._obs(float(command["effort"][0]))


class Grid1DPreprocess(Preprocess):
    """One-hot position sensors; actions summed into one signed integer step."""

    sensor_names = tuple(f"position_{i}" for i in range(N_POSITIONS))
    action_names = tuple(f"step{int(s):+d}" for s in STEP_SIZES)

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot encoding of the position."""
        out = np.zeros(N_POSITIONS)
        out[int(obs["position"][0]) % N_POSITIONS] = 1.0
        return out

    def command(self, action: np.ndarray) -> Arrays:
        """Net step is the rounded weighted sum; effort is the total step size asked for."""
        return {
            "step": np.array([round(float(action @ STEP_SIZES))], dtype=np.int64),
            "effort": np.array([float(action @ STEP_MAGNITUDES)]),
        }


class Grid1DReward(RewardCalc):
    """+1 at the rewarded cell, -1 at the punished cell, minus the energy cost."""

    def __init__(self, energy_cost: float = ENERGY_COST) -> None:
        self.energy_cost = energy_cost

    def reward(self, obs: Arrays) -> float:
        """Reward for being where the observation says, after the effort it reports."""
        position = int(obs["position"][0])
        value = float(position == REWARD_POSITION) - float(position == PUNISH_POSITION)
        value -= self.energy_cost * float(obs["effort"][0])
        return min(1.0, max(-1.0, value))  # np.clip on a scalar costs more than the rest


def make_task() -> Task:
    """The grid1d task with its default rules and its rule-knowing oracle."""
    from .lattice import grid1d_oracle

    return Task("grid1d", Grid1DWorld(), Grid1DPreprocess(), Grid1DReward(), grid1d_oracle())
