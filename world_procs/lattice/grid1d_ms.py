"""grid1d_ms: the multi-step grid1d: the same ring, but only single-cell steps.

Rules (BECCA's multi-step one-dimensional grid): grid1d's ring of 9 cells, its rewards (+1 at
cell 3, -1 at cell 8), its energy cost (0.01 per unit of step) and its random jumps (10% per
step), but only two actions, one cell up and one cell down. From most cells the reward is
several steps away, so the agent must chain actions whose value shows only at the end of the
chain. Both channels on cancel out (no move, effort 2).

| sensor      | meaning                         | range  |
|-------------|---------------------------------|--------|
| position_i  | 1 when at cell i, i = 0..8      | {0, 1} |

| action  | meaning              |
|---------|----------------------|
| step+1  | move one cell up     |
| step-1  | move one cell down   |

| reward                                                    | range   |
|-----------------------------------------------------------|---------|
| +1 at cell 3, -1 at cell 8, minus 0.01 per unit of step    | [-1, 1] |

Episodes never end. Oracle: the shortest way to cell 3, which never crosses cell 8.
Events (`becca bench suite`): `rewarded_cell` (a step in cell 3), `punished_cell` (cell 8).

Version history: v1, first version.
"""

from __future__ import annotations

import numpy as np

from ..base import Arrays
from .base import LatticePreprocess, lattice_task, one_hot
from .grid1d import N_POSITIONS, Grid1DReward, Grid1DWorld

MS_STEPS = np.array([[1], [-1]], dtype=np.int64)
"""Only single-cell steps: reaching the reward takes a plan of up to four steps."""


class Grid1DMSPreprocess(LatticePreprocess):
    """One-hot cell sensors; two single-step actions."""

    STEPS = MS_STEPS
    sensor_names = tuple(f"position_{i}" for i in range(N_POSITIONS))
    action_names = ("step+1", "step-1")

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot encoding of the cell."""
        return one_hot(int(obs["position"][0]) % N_POSITIONS, N_POSITIONS)


make_task = lattice_task(Grid1DWorld, Grid1DMSPreprocess, Grid1DReward, name="grid1d_ms")
"""The grid1d_ms task: grid1d's world and reward with single-step actions."""
