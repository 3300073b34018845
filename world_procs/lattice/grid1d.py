"""grid1d: the paper's one-dimensional grid world (9 positions on a ring).

Rules (BECCA's grid_1D): a ring of 9 cells (moving past cell 8 enters cell 0); 8 actions step
+1..+4 and -1..-4 cells, and several active actions add up (the rounded sum); reward +1 at
cell 3 and -1 at cell 8, minus an energy cost of 0.01 per unit of step asked for; a 10% chance
per step of a jump to a random cell, so the agent must keep acting.

| sensor      | meaning                         | range  |
|-------------|---------------------------------|--------|
| position_i  | 1 when at cell i, i = 0..8      | {0, 1} |

| action  | meaning              |
|---------|----------------------|
| step+n  | move n cells up, n = 1..4   |
| step-n  | move n cells down, n = 1..4 |

| reward                                                         | range   |
|----------------------------------------------------------------|---------|
| +1 at cell 3, -1 at cell 8, minus 0.01 per unit of step asked for | [-1, 1] |

Observation: position (the cell), effort (the total step size the last command asked for).
Episodes never end. Oracle: the cheapest move to cell 3 (value iteration over the rules), then
stay.
Events (`becca bench suite`): `rewarded_cell` (a step in cell 3), `punished_cell` (cell 8).

Version history: v1, first version; v2, built on `LatticeWorld` like the other lattice worlds
(the same observations and rewards for the same seed and actions).
"""

from __future__ import annotations

import numpy as np

from .base import (
    LatticePreprocess,
    LatticeReward,
    LatticeWorld,
    lattice_specs,
    lattice_task,
    one_hot,
)

N_POSITIONS = 9
"""Cells on the ring (the paper's nine discrete states)."""
STEP_SIZES = np.array([1, 2, 3, 4, -1, -2, -3, -4], dtype=np.float64)
"""Signed step of each action channel."""
STEPS = STEP_SIZES.astype(np.int64).reshape(-1, 1)
"""The same, as the lattice's step vector of each channel (one axis)."""
REWARD_POSITION = 3
"""The cell that pays +1."""
PUNISH_POSITION = 8
"""The cell that costs -1."""
ENERGY_COST = 0.01
"""Reward lost per unit of total step size: acting is not free."""
JUMP_PROBABILITY = 0.1
"""Chance per step of a random jump, so a policy must keep correcting."""


class Grid1DWorld(LatticeWorld):
    """The ring itself: holds the position, applies steps and random jumps."""

    family = "grid1d"
    SHAPE = (N_POSITIONS,)
    WRAP = True
    JUMP_PROBABILITY = JUMP_PROBABILITY
    obs_spec, command_spec = lattice_specs(1)


class Grid1DPreprocess(LatticePreprocess):
    """One-hot position sensors; actions summed into one signed integer step."""

    STEPS = STEPS
    sensor_names = tuple(f"position_{i}" for i in range(N_POSITIONS))
    action_names = tuple(f"step{int(s):+d}" for s in STEP_SIZES)

    def sensors(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """One-hot encoding of the position."""
        return one_hot(int(obs["position"][0]) % N_POSITIONS, N_POSITIONS)


def cell_values() -> np.ndarray:
    """+1 at the rewarded cell, -1 at the punished one, 0 elsewhere."""
    values = np.zeros(N_POSITIONS)
    values[REWARD_POSITION] = 1.0
    values[PUNISH_POSITION] = -1.0
    return values


class Grid1DReward(LatticeReward):
    """+1 at the rewarded cell, -1 at the punished cell, minus the energy cost."""

    def __init__(self, energy_cost: float = ENERGY_COST) -> None:
        super().__init__(cell_values(), energy_cost)


make_task = lattice_task(Grid1DWorld, Grid1DPreprocess, Grid1DReward)
"""The grid1d task with its default rules and its rule-knowing oracle."""
