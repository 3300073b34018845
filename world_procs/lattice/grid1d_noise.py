"""grid1d_noise: three cells on a line, and ten sensors of pure noise.

Rules (BECCA's noisy one-dimensional grid): a line of 3 cells (the edges stop a move); two
actions, one cell up and one cell down (both on cancel out); reward +1 in the middle cell and
-1 at either end, minus an energy cost of 0.1 per unit of step; a 10% chance per step of a jump
to a random cell. Each observation also carries 10 random bits, drawn fresh every step from the
world's generator, which the preprocessing passes on as sensors: they carry no information,
and the agent must learn to ignore them.

| sensor      | meaning                               | range  |
|-------------|---------------------------------------|--------|
| position_i  | 1 when at cell i, i = 0..2            | {0, 1} |
| noise_j     | a fair coin, fresh each step, j = 0..9 | {0, 1} |

| action  | meaning              |
|---------|----------------------|
| step+1  | move one cell up     |
| step-1  | move one cell down   |

| reward                                                       | range   |
|--------------------------------------------------------------|---------|
| +1 in cell 1, -1 in cells 0 and 2, minus 0.1 per unit of step | [-1, 1] |

Episodes never end. Oracle: step toward the middle, then stay.
Events (`becca bench suite`): `rewarded_cell` (a step in the middle cell), `punished_cell`
(either end).

Version history: v1, first version.
"""

from __future__ import annotations

import numpy as np

from ..base import Arrays
from .base import (
    LatticePreprocess,
    LatticeReward,
    LatticeWorld,
    lattice_specs,
    lattice_task,
    one_hot,
)

N_POSITIONS = 3
"""Cells on the line: the smallest world with a middle."""
N_NOISE = 10
"""Distractor bits: more noise sensors than informative ones."""
REWARD_POSITION = 1
"""The middle cell pays +1; both ends cost -1."""
ENERGY_COST = 0.1
"""Reward lost per unit of step: a tenth of the reward, so wandering is clearly worse."""
JUMP_PROBABILITY = 0.1
"""Chance per step of a random jump, as in the other grid worlds."""
STEPS = np.array([[1], [-1]], dtype=np.int64)
"""Step of each action channel."""


class Grid1DNoiseWorld(LatticeWorld):
    """A line of 3 cells with jumps; each observation has 10 fresh random bits."""

    family = "grid1d_noise"
    SHAPE = (N_POSITIONS,)
    WRAP = False
    JUMP_PROBABILITY = JUMP_PROBABILITY
    N_NOISE = N_NOISE
    obs_spec, command_spec = lattice_specs(1, N_NOISE)


class Grid1DNoisePreprocess(LatticePreprocess):
    """One-hot cell sensors followed by the noise bits."""

    STEPS = STEPS
    sensor_names = tuple(f"position_{i}" for i in range(N_POSITIONS)) + tuple(
        f"noise_{j}" for j in range(N_NOISE)
    )
    action_names = ("step+1", "step-1")

    def sensors(self, obs: Arrays) -> np.ndarray:
        """The cell, one-hot, then the distractor bits."""
        cell = one_hot(int(obs["position"][0]), N_POSITIONS)
        return np.concatenate([cell, np.clip(obs["noise"], 0.0, 1.0)])


def cell_values() -> np.ndarray:
    """+1 in the middle, -1 at the ends."""
    values = -np.ones(N_POSITIONS)
    values[REWARD_POSITION] = 1.0
    return values


def reward() -> LatticeReward:
    """The task's reward calculator."""
    return LatticeReward(cell_values(), ENERGY_COST)


make_task = lattice_task(Grid1DNoiseWorld, Grid1DNoisePreprocess, reward)
"""The grid1d_noise task."""
