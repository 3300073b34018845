"""What the camera worlds' preprocessing and reward make of a frame: gray levels, blocks, retina.

A camera world publishes its frame as an `image` observation (uint8, `FRAME` x `FRAME` x 3).
Preprocessing turns it into the same center-surround field of view the image worlds use
(`world_procs.lattice.retina.retina_sensors`): the frame is averaged to gray, then into
`retina.VIEW_PIXELS` x `retina.VIEW_PIXELS` blocks, then into 50 on/off channels. Nothing here
renders, so the preprocessing and reward processes never need OpenGL.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from schemas.specs import ArraySpec

from ..base import Arrays, RewardCalc
from ..lattice.base import LatticeReward
from ..lattice.retina import blocks, gray, retina_sensor_names, retina_sensors

__all__ = [
    "FRAME",
    "RenderedCellReward",
    "blocks",
    "gray",
    "image_spec",
    "retina_sensor_names",
    "retina_sensors",
]

FRAME = 64
"""Side of a camera world's frame, pixels: small enough to render in a few ms on a CPU, and
still about six pixels per block of the 10 x 10 field of view."""


def image_spec() -> ArraySpec:
    """The `image` observation of a camera world: one RGB frame, row 0 at the top."""
    return ArraySpec("image", (FRAME, FRAME, 3), "uint8")


class RenderedCellReward(RewardCalc):
    """An oracle's model of a camera world's reward: a value per cell, rendered on first use.

    A camera world's reward comes from its frame, so its oracle needs each cell's value before
    it can plan; rendering them only when the oracle first plans keeps making the task free of
    OpenGL (the preprocessing and reward processes make the task too).

    Args:
        cell_values: Renders every cell at rest and returns its reward, an array of the
            lattice's shape with values in [-1, 1].
        energy_cost: Reward lost per unit of effort, as the task's own reward calculator.
    """

    def __init__(self, cell_values: Callable[[], np.ndarray], energy_cost: float) -> None:
        self._cell_values = cell_values
        self.energy_cost = energy_cost
        self._table: LatticeReward | None = None

    def reward(self, obs: Arrays) -> float:
        """The landing cell's rendered value minus the effort's cost."""
        if self._table is None:
            self._table = LatticeReward(self._cell_values(), self.energy_cost)
        return self._table.reward(obs)
