"""image1d: visual servoing in one dimension: saccade along an image and fixate the target.

Rules (BECCA's one-dimensional visual servoing): a 10x10-pixel window looks at a fixed
procedural image 10 pixels high and 32 wide; its position is one of 12 column offsets, 2 pixels
apart, and the image's edges stop it. 6 actions saccade the window left or right by 1, 2 or 4
positions, and several active actions add up. Reward +1 while fixating position 8, minus an
energy cost of 0.01 per unit of saccade; a 10% chance per step of a jump to a random position.
The agent sees only a 5x5 center-surround field of view (see `world_procs.lattice.retina`), never the
position, so it has to create features before its model can tell where it is.

| sensor    | meaning                                                   | range  |
|-----------|-----------------------------------------------------------|--------|
| on_r_c    | superpixel (r, c) brighter than its surround, r, c = 0..4 | [0, 1] |
| off_r_c   | superpixel (r, c) darker than its surround                | [0, 1] |

Sensors 0..24 are the on channels, 25..49 the off channels, row-major; all 50 are divided by the
strongest, so it is 1 (contrast gain control, see `world_procs.lattice.retina`).

| action  | meaning                                |
|---------|----------------------------------------|
| right+n | saccade n positions right, n = 1, 2, 4 |
| left-n  | saccade n positions left               |

| reward                                                  | range   |
|---------------------------------------------------------|---------|
| +1 at position 8, minus 0.01 per position of saccade    | [-1, 1] |

Observation: position (column offset), effort, view (the window's 10x10 pixels in [0, 1]).
Episodes never end. Oracle: one saccade (several channels at once if needed) to position 8.
Events (`becca bench suite`): `rewarded_cell` (a step fixating position 8).

Version history: v1, first version; v2, contrast-normalised sensors.
"""

from __future__ import annotations

import numpy as np

from .base import LatticeReward, lattice_task
from .retina import RetinaPreprocess, RetinaWorld, retina_specs

N_POSITIONS = 12
"""Column offsets of the window: 12 positions, 2 pixels apart, on a 32-pixel-wide image."""
TARGET_POSITION = 8
"""The fixation that pays +1: off-center, so neither edge nor symmetry gives it away."""
ENERGY_COST = 0.01
"""Reward lost per position of saccade, as grid1d's energy cost."""
JUMP_PROBABILITY = 0.1
"""Chance per step that the gaze jumps to a random position."""
IMAGE_SEED = 2011
"""Seed of the procedural image (the year of BECCA's visual servoing task)."""
STEPS = np.array([[1], [2], [4], [-1], [-2], [-4]], dtype=np.int64)
"""Saccade of each action channel, in positions."""


class Image1DWorld(RetinaWorld):
    """A window saccading along a one-dimensional strip of image."""

    family = "image1d"
    SHAPE = (N_POSITIONS,)
    WRAP = False
    JUMP_PROBABILITY = JUMP_PROBABILITY
    IMAGE_SEED = IMAGE_SEED
    obs_spec, command_spec = retina_specs(1)


class Image1DPreprocess(RetinaPreprocess):
    """Center-surround sensors; six saccade actions."""

    STEPS = STEPS
    action_names = ("right+1", "right+2", "right+4", "left-1", "left-2", "left-4")


def cell_values() -> np.ndarray:
    """+1 at the target position, 0 elsewhere."""
    values = np.zeros(N_POSITIONS)
    values[TARGET_POSITION] = 1.0
    return values


def reward() -> LatticeReward:
    """The task's reward calculator."""
    return LatticeReward(cell_values(), ENERGY_COST)


make_task = lattice_task(Image1DWorld, Image1DPreprocess, reward)
"""The image1d task."""
