"""grid2d_dc: grid2d seen through one sensor per row and one per column (decoupled sensors).

Rules: exactly grid2d's (5x5 torus, 8 actions N/S/E/W by 1 or 2, +1 at (1,1) and (3,3), -1 at
(1,3) and (3,1), energy cost 0.05 per unit of step, 10% random jumps); only the sensors differ.
No single sensor tells a rewarded cell from a punished one: row 1 holds both (1,1) and (1,3).
The agent must combine a row and a column, which is what its feature creator is for.

| sensor  | meaning                        | range  |
|---------|--------------------------------|--------|
| row_r   | 1 when in row r, r = 0..4      | {0, 1} |
| col_c   | 1 when in column c, c = 0..4   | {0, 1} |

Sensors 0..4 are the rows, 5..9 the columns.

| action | meaning                   |
|--------|---------------------------|
| N1, N2 | move 1 or 2 rows up       |
| S1, S2 | move 1 or 2 rows down     |
| E1, E2 | move 1 or 2 columns right |
| W1, W2 | move 1 or 2 columns left  |

| reward                                                               | range   |
|----------------------------------------------------------------------|---------|
| +1 at (1,1), (3,3); -1 at (1,3), (3,1); minus 0.05 per unit of step   | [-1, 1] |

Episodes never end. Oracle: grid2d's.
Events (`becca bench suite`): grid2d's.

Version history: v1, first version.
"""

from __future__ import annotations

import numpy as np

from ..base import Arrays
from .base import LatticePreprocess, LatticeReward, lattice_task, one_hot
from .grid2d import ACTION_NAMES, ENERGY_COST, SIZE, STEPS, Grid2DWorld, cell_values


class Grid2DDCWorld(Grid2DWorld):
    """grid2d's torus, under its own family name (its agents see other sensors)."""

    family = "grid2d_dc"


class Grid2DDCPreprocess(LatticePreprocess):
    """One-hot row, then one-hot column; grid2d's 8 move actions."""

    STEPS = STEPS
    sensor_names = tuple(f"row_{r}" for r in range(SIZE)) + tuple(f"col_{c}" for c in range(SIZE))
    action_names = ACTION_NAMES

    def sensors(self, obs: Arrays) -> np.ndarray:
        """The row and the column, each one-hot."""
        row, col = (int(i) % SIZE for i in obs["position"])
        return np.concatenate([one_hot(row, SIZE), one_hot(col, SIZE)])


def reward() -> LatticeReward:
    """The task's reward calculator."""
    return LatticeReward(cell_values(), ENERGY_COST)


make_task = lattice_task(Grid2DDCWorld, Grid2DDCPreprocess, reward)
"""The grid2d_dc task."""
