"""grid2d_cont: grid2d's torus, sensed as two continuous numbers: the point's row and column.

Rules: grid2d's, unchanged (a 5x5 torus; 8 actions moving north, south, east or west by 1 or 2
cells, several active ones adding up; +1 in cells (1, 1) and (3, 3), -1 in (1, 3) and (3, 1),
minus 0.05 per unit of step; a 10% chance per step of a jump to a random cell). What differs is
what the agent senses: not which cell the point is in, but where it is. The point lies
somewhere inside its cell, at a place drawn afresh and uniformly every step (cell (r, c) spans
[r, r + 1) x [c, c + 1) of the torus's 5 x 5 units), and the two sensors are that place's row
and column, each divided by 5. The task does no binning: an agent has to find for itself which
regions of the plane behave alike.

| sensor | meaning                                                       | range  |
|--------|---------------------------------------------------------------|--------|
| row    | the point's row / 5: cell row r is [r/5, (r+1)/5)            | [0, 1) |
| column | the point's column / 5: cell column c is [c/5, (c+1)/5)      | [0, 1) |

| action | meaning                   |
|--------|---------------------------|
| N1, N2 | move 1 or 2 rows up       |
| S1, S2 | move 1 or 2 rows down     |
| E1, E2 | move 1 or 2 columns right |
| W1, W2 | move 1 or 2 columns left  |

| reward                                                              | range   |
|---------------------------------------------------------------------|---------|
| +1 at (1,1), (3,3); -1 at (1,3), (3,1); minus 0.05 per unit of step | [-1, 1] |

The rewarded cells read (row, column) in [0.2, 0.4) x [0.2, 0.4) and [0.6, 0.8) x [0.6, 0.8),
the punished ones [0.2, 0.4) x [0.6, 0.8) and [0.6, 0.8) x [0.2, 0.4): the reward is a
checkerboard the agent must carve out of the plane, not a band along one sensor. Each axis
wraps and its number does not: row 4 (readings near 1) is next to row 0 (near 0).

Why a fresh place every step: as in grid1d_cont, a point that kept its place would repeat its
readings exactly and hand a learner keyed on exact values the 25 cells; drawn anew each step
(from a generator spawned from the world's seeded one), the readings never repeat while the
cells and rewards follow grid2d's rules exactly: for the same seed and actions, they are
grid2d's.

Observation: position (the cell), point (the place, in cells: position + [0, 1) per axis),
effort. Episodes never end. Oracle: grid2d's, planned on the cells, which the observation's
cell gives: one (possibly diagonal) move to the nearest rewarded cell, then stay.
Events (`becca bench suite`): `rewarded_cell`, `punished_cell`.

Version history: v1, first version.
"""

from __future__ import annotations

import numpy as np

from ..base import Arrays
from .base import lattice_specs, lattice_task
from .grid2d import SIZE, Grid2DPreprocess, Grid2DWorld, reward


class Grid2DContWorld(Grid2DWorld):
    """grid2d's torus, with the point's place inside its cell in every observation."""

    family = "grid2d_cont"
    POINT = True
    obs_spec, command_spec = lattice_specs(2, point=True)


class Grid2DContPreprocess(Grid2DPreprocess):
    """Two continuous sensors, the point's row and column scaled into [0, 1); grid2d's actions."""

    sensor_names = ("row", "column")

    def sensors(self, obs: Arrays) -> np.ndarray:
        """The point's row and column divided by the torus's size."""
        return obs["point"] / SIZE


make_task = lattice_task(Grid2DContWorld, Grid2DContPreprocess, reward)
"""The grid2d_cont task, with grid2d's oracle."""
