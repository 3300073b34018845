"""grid1d_cont: grid1d's ring, sensed as one continuous number: the point's place on the ring.

Rules: grid1d's, unchanged (a ring of 9 cells; 8 actions stepping +1..+4 and -1..-4 cells,
several active ones adding up; +1 in cell 3, -1 in cell 8, minus 0.01 per unit of step asked
for; a 10% chance per step of a jump to a random cell). What differs is what the agent senses:
not which cell the point is in, but where it is. The point lies somewhere inside its cell, at
a place drawn afresh and uniformly every step (the cell spans [c, c + 1) of the ring's 9
units), and the one sensor is that place divided by 9. The task does no binning: an agent has
to find for itself which stretches of the number behave alike.

| sensor    | meaning                                               | range  |
|-----------|-------------------------------------------------------|--------|
| position  | the point's place on the ring / 9: cell c is [c/9, (c+1)/9) | [0, 1) |

| action  | meaning                     |
|---------|-----------------------------|
| step+n  | move n cells up, n = 1..4   |
| step-n  | move n cells down, n = 1..4 |

| reward                                                            | range   |
|-------------------------------------------------------------------|---------|
| +1 at cell 3, -1 at cell 8, minus 0.01 per unit of step asked for | [-1, 1] |

The rewarded cell 3 reads [0.333, 0.444), the punished cell 8 [0.889, 1). The ring wraps and
the number does not: cell 8 (readings near 1) is next to cell 0 (readings near 0), one step
apart, as a real angle sensor's reading jumps from 359 to 0 degrees.

Why a fresh place every step: a point that kept its place while it stayed would repeat its
reading exactly, and a learner keyed on exact sensor values would find the 9 cells as 9 exact
numbers, binning the task for the agent after all. Drawing the place anew every step (from a
generator spawned from the world's seeded one) gives readings that never repeat while the cells,
and so the rewards, follow grid1d's rules exactly: for the same seed and actions, the cells and
rewards are grid1d's.

Observation: position (the cell), point (the place, in cells: position + [0, 1)), effort (the
total step size the last command asked for). Episodes never end. Oracle: grid1d's, planned on
the cells (value iteration over the rules), which the observation's cell gives.
Events (`becca bench suite`): `rewarded_cell` (a step in cell 3), `punished_cell` (cell 8).

Version history: v1, first version.
"""

from __future__ import annotations

import numpy as np

from ..base import Arrays
from .base import lattice_specs, lattice_task
from .grid1d import N_POSITIONS, Grid1DPreprocess, Grid1DReward, Grid1DWorld


class Grid1DContWorld(Grid1DWorld):
    """grid1d's ring, with the point's place inside its cell in every observation."""

    family = "grid1d_cont"
    POINT = True
    obs_spec, command_spec = lattice_specs(1, point=True)


class Grid1DContPreprocess(Grid1DPreprocess):
    """One continuous sensor, the point's place on the ring scaled into [0, 1); grid1d's actions."""

    sensor_names = ("position",)

    def sensors(self, obs: Arrays) -> np.ndarray:
        """The point's place divided by the ring's length."""
        return obs["point"] / N_POSITIONS


make_task = lattice_task(Grid1DContWorld, Grid1DContPreprocess, Grid1DReward)
"""The grid1d_cont task, with grid1d's oracle."""
