"""The quadcopter's grid task, shared by the MuJoCo twin (`quad3d`) and the MAVLink world.

Both worlds fly a vehicle between the centres of the cells of one small 3D grid; they differ
only in what flies (MuJoCo physics with a world-side PID, or a vehicle through `mavlink/`). They
share this module's grid, cell conversion, preprocessing and reward calculator, so an agent
trained on the twin sees the same sensors and actions on hardware. Nothing here imports
MuJoCo or pymavlink.

Frames. Positions here are metres in a z-up ENU frame (x east, y north, z up), MuJoCo's frame.
MAVLink local positions are NED (x north, y east, z down); convert at the world boundary with
`enu_to_ned`/`ned_to_enu`: x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu (the map is its own
inverse). The grid's origin is the centre of cell (0, 0, 0), `ORIGIN` metres from the frame's
origin (for a vehicle: from its EKF home), so the lowest layer flies `ORIGIN[2]` above it.

Rules: cells (i, j, k) of a `SHAPE` grid; six actions move the commanded cell by one along
+-x, +-y, +-z; several active actions add up (the rounded sum per axis, so +x and -x cancel),
and the target stops at the grid's edges. The agent sees the cell the vehicle is in (binned
from its true position), one-hot per axis; reward +1 in `TARGET_CELL`, minus `ENERGY_COST` per
unit of move asked for.

| sensor   | meaning                               | range  |
|----------|---------------------------------------|--------|
| x_i      | 1 when in column i along x, i = 0..2  | {0, 1} |
| y_j      | 1 when in row j along y, j = 0..2     | {0, 1} |
| z_k      | 1 when in layer k along z, k = 0..1   | {0, 1} |

| action   | meaning                  |
|----------|--------------------------|
| +x, -x   | one cell east / west     |
| +y, -y   | one cell north / south   |
| +z, -z   | one cell up / down       |

| reward                                                      | range   |
|-------------------------------------------------------------|---------|
| +1 in cell (2, 2, 1), minus 0.01 per unit of move asked for | [-1, 1] |
"""

from __future__ import annotations

import numpy as np

from ..base import Arrays
from ..lattice.base import (
    LatticePreprocess,
    LatticeReward,
    LatticeWorld,
    TabularOracle,
    lattice_oracle,
    lattice_specs,
    one_hot,
)

__all__ = [
    "ACTION_NAMES",
    "CELL_SIZE",
    "ENERGY_COST",
    "FAMILY",
    "ORIGIN",
    "SHAPE",
    "STEPS",
    "TARGET_CELL",
    "QuadGridPreprocess",
    "QuadGridReward",
    "QuadGridRules",
    "cell_to_position",
    "enu_to_ned",
    "grid_oracle",
    "ned_to_enu",
    "position_to_cell",
]

FAMILY = "quad_grid"
"""World family of every world flying this grid: the same family, sensors and actions let a
checkpoint trained on `quad3d` load into an agent facing the MAVLink world."""
SHAPE = (3, 3, 2)
"""Cells along x, y and z: 18 cells, small enough to learn in tens of thousands of steps."""
CELL_SIZE = 1.0
"""Distance between neighbouring cell centres, m: room for a small quad's error indoors."""
ORIGIN = np.array([0.0, 0.0, 1.0])
"""ENU position of the centre of cell (0, 0, 0), m: the lowest layer flies 1 m up."""
STEPS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.int64
)
"""Cell step of each action channel along (x, y, z)."""
ACTION_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")
TARGET_CELL = (2, 2, 1)
"""The cell that pays +1: a far upper corner, up to four moves from a start cell."""
ENERGY_COST = 0.01
"""Reward lost per unit of move asked for (grid1d's cost: acting is not free)."""
_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu (symmetric and its own inverse)."""


def cell_to_position(cell: np.ndarray | tuple[int, ...]) -> np.ndarray:
    """The ENU position (m) of a cell's centre."""
    return ORIGIN + CELL_SIZE * np.asarray(cell, dtype=np.float64)


def position_to_cell(position: np.ndarray) -> np.ndarray:
    """The cell (int64, shape (3,)) whose centre is nearest to an ENU position, clipped to the grid.

    A vehicle outside the grid counts as in the nearest edge cell.
    """
    index = np.rint((np.asarray(position, dtype=np.float64) - ORIGIN) / CELL_SIZE)
    return np.clip(index, 0, np.array(SHAPE) - 1).astype(np.int64)


def enu_to_ned(v: np.ndarray) -> np.ndarray:
    """A vector (position, velocity) from ENU (z up, MuJoCo) to NED (z down, MAVLink)."""
    return _ENU_NED @ np.asarray(v, dtype=np.float64)


def ned_to_enu(v: np.ndarray) -> np.ndarray:
    """A vector from NED (MAVLink local frame) to ENU (z up): the same swap and sign."""
    return _ENU_NED @ np.asarray(v, dtype=np.float64)


class QuadGridRules(LatticeWorld):
    """The discrete rules the flying worlds realise: the grid, its moves, no jumps.

    The oracle plans on it and the flying worlds use its `move` for their commanded cell; it
    can also run by itself as a lattice world (a vehicle that arrives instantly).
    """

    family = FAMILY
    obs_spec, command_spec = lattice_specs(len(SHAPE))
    SHAPE = SHAPE
    WRAP = False
    JUMP_PROBABILITY = 0.0


class QuadGridPreprocess(LatticePreprocess):
    """The cell one-hot per axis (3 + 3 + 2 sensors); six move actions summed per axis.

    Reads only the observation's `position` (the cell, int64 (3,)); its commands are `step`
    (int64 (3,), cells per axis) and `effort` (float64 (1,)).
    """

    STEPS = STEPS
    sensor_names = tuple(
        f"{axis}_{i}" for axis, n in zip("xyz", SHAPE, strict=True) for i in range(n)
    )
    action_names = ACTION_NAMES

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot of the cell index along each axis, concatenated x, y, z."""
        cell = obs["position"]
        return np.concatenate([one_hot(int(cell[a]), n) for a, n in enumerate(SHAPE)])


class QuadGridReward(LatticeReward):
    """+1 in `TARGET_CELL`, minus the energy cost; reads `position` and `effort`."""

    def __init__(self, energy_cost: float = ENERGY_COST) -> None:
        values = np.zeros(SHAPE)
        values[TARGET_CELL] = 1.0
        super().__init__(values, energy_cost)


def grid_oracle(relocate_probability: float = 0.0) -> TabularOracle:
    """Value iteration over the grid's rules: the best move from every cell.

    Args:
        relocate_probability: The world's chance per step of putting the vehicle in a cell
            drawn uniformly (quad3d's relocations; 0 for a real vehicle), planned as a jump.
    """
    rules = QuadGridRules(jump_probability=relocate_probability)
    return lattice_oracle(rules, QuadGridPreprocess(), QuadGridReward())
