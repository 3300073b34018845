"""grid2d: a 5x5 torus with two rewarded and two punished cells, one sensor per cell.

Rules (BECCA's two-dimensional grid): a 5x5 grid whose edges wrap around (a torus); 8 actions
move north, south, east or west by 1 or 2 cells, and several active actions add up (north and
east together move diagonally); reward +1 in cells (1, 1) and (3, 3), -1 in cells (1, 3) and
(3, 1), minus an energy cost of 0.05 per unit of step (|rows| + |columns| asked for); a 10%
chance per step of a jump to a random cell. Cells are (row, column); north is row - 1 and east
is column + 1.

| sensor        | meaning                                   | range  |
|---------------|-------------------------------------------|--------|
| cell_r_c      | 1 when at row r, column c (25 sensors)    | {0, 1} |

Sensor index = 5 * row + column.

| action | meaning                 |
|--------|-------------------------|
| N1, N2 | move 1 or 2 rows up     |
| S1, S2 | move 1 or 2 rows down   |
| E1, E2 | move 1 or 2 columns right |
| W1, W2 | move 1 or 2 columns left  |

| reward                                                               | range   |
|----------------------------------------------------------------------|---------|
| +1 at (1,1), (3,3); -1 at (1,3), (3,1); minus 0.05 per unit of step   | [-1, 1] |

Episodes never end. Oracle: one (possibly diagonal) move to the nearest rewarded cell, then stay.
Events (`becca bench suite`): `rewarded_cell` (a step in (1,1) or (3,3)), `punished_cell`
((1,3) or (3,1)).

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

SIZE = 5
"""Rows and columns of the torus."""
REWARD_CELLS = ((1, 1), (3, 3))
"""Cells that pay +1."""
PUNISH_CELLS = ((1, 3), (3, 1))
"""Cells that cost -1."""
ENERGY_COST = 0.05
"""Reward lost per unit of step: a two-cell move costs a tenth of the reward."""
JUMP_PROBABILITY = 0.1
"""Chance per step of a random jump, so a policy must keep correcting."""
STEPS = np.array(
    [[-1, 0], [-2, 0], [1, 0], [2, 0], [0, 1], [0, 2], [0, -1], [0, -2]], dtype=np.int64
)
"""(row, column) step of each action channel: N1, N2, S1, S2, E1, E2, W1, W2."""
ACTION_NAMES = ("N1", "N2", "S1", "S2", "E1", "E2", "W1", "W2")


class Grid2DWorld(LatticeWorld):
    """A point on a 5x5 torus, moved by (row, column) steps, with jumps."""

    family = "grid2d"
    SHAPE = (SIZE, SIZE)
    WRAP = True
    JUMP_PROBABILITY = JUMP_PROBABILITY
    obs_spec, command_spec = lattice_specs(2)


class Grid2DPreprocess(LatticePreprocess):
    """One sensor per cell (one-hot, row-major); 8 move actions."""

    STEPS = STEPS
    sensor_names = tuple(f"cell_{r}_{c}" for r in range(SIZE) for c in range(SIZE))
    action_names = ACTION_NAMES

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot encoding of the cell, index 5 * row + column."""
        row, col = (int(i) % SIZE for i in obs["position"])
        return one_hot(SIZE * row + col, SIZE * SIZE)


def cell_values() -> np.ndarray:
    """+1 at the rewarded cells, -1 at the punished ones, 0 elsewhere."""
    values = np.zeros((SIZE, SIZE))
    for cell in REWARD_CELLS:
        values[cell] = 1.0
    for cell in PUNISH_CELLS:
        values[cell] = -1.0
    return values


def reward() -> LatticeReward:
    """The task's reward calculator."""
    return LatticeReward(cell_values(), ENERGY_COST)


make_task = lattice_task(Grid2DWorld, Grid2DPreprocess, reward)
"""The grid2d task."""
