"""image2d: visual servoing in two dimensions: saccade over an image and fixate the target.

Rules (BECCA's two-dimensional visual servoing): image1d's window and sensors on a fixed
procedural image of 20x20 pixels; the window's position is one of 6x6 (row, column) offsets, 2
pixels apart, and the image's edges stop it. 8 actions saccade up, down, left or right by 1 or 2
positions, and several active actions add up (up and right together move diagonally). Reward +1
while fixating position (4, 1), minus an energy cost of 0.01 per unit of saccade
(|rows| + |columns|); a 10% chance per step of a jump to a random position. The agent sees only
the 5x5 center-surround field of view (see `world_procs.lattice.retina`), never the position.

| sensor    | meaning                                                   | range  |
|-----------|-----------------------------------------------------------|--------|
| on_r_c    | superpixel (r, c) brighter than its surround, r, c = 0..4 | [0, 1] |
| off_r_c   | superpixel (r, c) darker than its surround                | [0, 1] |

Sensors 0..24 are the on channels, 25..49 the off channels, row-major; all 50 are divided by the
strongest, so it is 1 (contrast gain control, see `world_procs.lattice.retina`).

| action     | meaning                           |
|------------|-----------------------------------|
| up1, up2   | saccade 1 or 2 positions up       |
| down1, down2 | saccade 1 or 2 positions down   |
| right1, right2 | saccade 1 or 2 positions right |
| left1, left2 | saccade 1 or 2 positions left   |

| reward                                                   | range   |
|----------------------------------------------------------|---------|
| +1 at position (4, 1), minus 0.01 per unit of saccade     | [-1, 1] |

Observation: position (row, column offset), effort, view (the window's 10x10 pixels).
Episodes never end. Oracle: the cheapest saccades to (4, 1), at most two steps away.
Events (`becca bench suite`): `rewarded_cell` (a step fixating position (4, 1)).

Version history: v1, first version; v2, contrast-normalised sensors.
"""

from __future__ import annotations

import numpy as np

from .base import LatticeReward, lattice_task
from .retina import RetinaPreprocess, RetinaWorld, retina_specs

SIZE = 6
"""Positions along each axis: 6x6 = 36 fixations, 2 pixels apart, on a 20x20 image."""
TARGET_POSITION = (4, 1)
"""The fixation that pays +1: off-center and off the diagonal."""
ENERGY_COST = 0.01
"""Reward lost per position of saccade."""
JUMP_PROBABILITY = 0.1
"""Chance per step that the gaze jumps to a random position."""
IMAGE_SEED = 2012
"""Seed of the procedural image."""
STEPS = np.array(
    [[-1, 0], [-2, 0], [1, 0], [2, 0], [0, 1], [0, 2], [0, -1], [0, -2]], dtype=np.int64
)
"""(row, column) saccade of each action channel: up1, up2, down1, down2, right1, right2, left1, left2."""


class Image2DWorld(RetinaWorld):
    """A window saccading over a two-dimensional image."""

    family = "image2d"
    SHAPE = (SIZE, SIZE)
    WRAP = False
    JUMP_PROBABILITY = JUMP_PROBABILITY
    IMAGE_SEED = IMAGE_SEED
    obs_spec, command_spec = retina_specs(2)


class Image2DPreprocess(RetinaPreprocess):
    """Center-surround sensors; eight saccade actions."""

    STEPS = STEPS
    action_names = ("up1", "up2", "down1", "down2", "right1", "right2", "left1", "left2")


def cell_values() -> np.ndarray:
    """+1 at the target position, 0 elsewhere."""
    values = np.zeros((SIZE, SIZE))
    values[TARGET_POSITION] = 1.0
    return values


def reward() -> LatticeReward:
    """The task's reward calculator."""
    return LatticeReward(cell_values(), ENERGY_COST)


make_task = lattice_task(Image2DWorld, Image2DPreprocess, reward)
"""The image2d task."""
