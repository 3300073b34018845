"""Shared machinery of the image worlds: a procedural image, a window on it, center-surround sensors.

The image worlds (image1d, image2d) are lattice worlds whose position is where a square window
looks on a fixed grayscale image; the world reports what the window sees (`view`, raw pixel
brightness in [0, 1]) and the preprocessing turns it into a small center-surround field of view,
as the paper's visual tasks do:

1. the `VIEW_PIXELS` x `VIEW_PIXELS` window is averaged in `BLOCK` x `BLOCK` blocks into a
   `FOV` x `FOV` field of superpixels;
2. each superpixel's center-surround response is its brightness minus the mean of its
   neighbours in the 3x3 around it (only those inside the field);
3. the response times `CS_GAIN` gives two channels per superpixel, clipped to [0, 1]: `on`
   (brighter than the surround) and `off` (darker than the surround);
4. contrast gain control (`contrast_normalise`): the channels are divided by the strongest one,
   so every view with any contrast has a channel at 1, whatever its overall contrast.

So the agent gets `2 * FOV**2` = 50 sensors of graded values, none of which names a position:
it has to build features from them before its model can tell where it is looking.

The gain control matters: divided by the peak, every view with any contrast has its strongest
channel at 1, the most salient input, so the attended channel is a consistent mark of the view.
Measured on image1d (seed 0, last quarter of 30,000 steps): without it the agent attended
created features on 61% of steps and sensors on the rest and scored 0.63; with it, it attends
sensors on every step and scores 0.75. The gain comes through attention and the model, not
through created features. Over seeds 0-4 the last-quarter reward rose from 0.67 to 0.75.

The image is made procedurally from a fixed seed (a sum of random Gaussian blobs, normalised to
[0, 1]), so every run sees the same picture and nothing is downloaded.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from schemas.specs import ArraySpec

from ..base import Arrays
from .base import LatticePreprocess, LatticeWorld, lattice_specs

__all__ = [
    "VIEW_PIXELS",
    "BLOCK",
    "FOV",
    "CS_GAIN",
    "make_image",
    "blocks",
    "center_surround",
    "gray",
    "retina_sensor_names",
    "retina_sensors",
    "contrast_normalise",
    "RetinaWorld",
    "RetinaPreprocess",
]

VIEW_PIXELS = 10
"""Side of the window, in image pixels."""
BLOCK = 2
"""Side of the block of pixels averaged into one superpixel; also the shift per position."""
FOV = VIEW_PIXELS // BLOCK
"""Side of the field of view in superpixels (5 x 5 = 25 superpixels, 50 sensors)."""
CS_GAIN = 3.0
"""Scale of the center-surround response before clipping: the procedural images' responses
mostly lie within +-0.3, so a gain of 3 uses most of [0, 1] and clips only the strongest edges."""
IMAGE_BLOBS = 40
"""Gaussian blobs summed into the procedural image: enough that every window looks different."""


def make_image(shape: tuple[int, int], seed: int) -> np.ndarray:
    """A smooth grayscale image in [0, 1] made of random Gaussian blobs, the same for a seed.

    Args:
        shape: (rows, columns) in pixels.
        seed: Seed of the blobs' positions, sizes and signs.

    Returns:
        A float64 array of `shape` with minimum 0 and maximum 1.
    """
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    image = np.zeros(shape)
    for _ in range(IMAGE_BLOBS):
        r, c = rng.uniform(-2, shape[0] + 2), rng.uniform(-2, shape[1] + 2)
        width = rng.uniform(1.0, 3.0)
        image += rng.uniform(-1.0, 1.0) * np.exp(
            -((rows - r) ** 2 + (cols - c) ** 2) / (2 * width**2)
        )
    return (image - image.min()) / (image.max() - image.min())


def center_surround(view: np.ndarray) -> np.ndarray:
    """On and off center-surround channels of a window, flattened: 2 * FOV**2 values in [0, 1].

    Args:
        view: The window's pixels, shape (VIEW_PIXELS, VIEW_PIXELS), values in [0, 1].

    Returns:
        [on channels (row-major), off channels (row-major)].
    """
    v = np.asarray(view, dtype=np.float64)
    fov = v.reshape(FOV, BLOCK, FOV, BLOCK).mean(axis=(1, 3))
    padded = np.pad(fov, 1)
    count = np.pad(np.ones_like(fov), 1)
    total = sum(
        padded[1 + dr : 1 + dr + FOV, 1 + dc : 1 + dc + FOV]
        for dr in (-1, 0, 1)
        for dc in (-1, 0, 1)
        if dr or dc
    )
    n = sum(
        count[1 + dr : 1 + dr + FOV, 1 + dc : 1 + dc + FOV]
        for dr in (-1, 0, 1)
        for dc in (-1, 0, 1)
        if dr or dc
    )
    response = CS_GAIN * (fov - total / n)
    return np.concatenate(
        [np.clip(response, 0.0, 1.0).ravel(), np.clip(-response, 0.0, 1.0).ravel()]
    )


def gray(image: np.ndarray) -> np.ndarray:
    """Brightness of each pixel in [0, 1] of a uint8 frame: the mean of its colour channels.

    Args:
        image: (H, W) gray, or (H, W, C) with C = 1 (gray), 3 (RGB) or 4 (RGBA, alpha left out).
    """
    values = np.asarray(image, dtype=np.float64)
    if values.ndim == 3:
        values = values[..., :3].mean(axis=2)
    return values / 255.0


def blocks(values: np.ndarray, n: int) -> np.ndarray:
    """The mean of each of `n` x `n` near-equal blocks of a 2-D array (sides need not divide)."""
    rows = np.linspace(0, values.shape[0], n + 1).astype(int)
    cols = np.linspace(0, values.shape[1], n + 1).astype(int)
    sums = np.add.reduceat(np.add.reduceat(values, rows[:-1], axis=0), cols[:-1], axis=1)
    return sums / np.outer(np.diff(rows), np.diff(cols))


def retina_sensors(image: np.ndarray) -> np.ndarray:
    """The 50 center-surround channels of a whole frame: gray, `VIEW_PIXELS` blocks a side.

    The camera worlds' and the Gymnasium bridge's image sensors: a frame of any size (each side
    at least `VIEW_PIXELS`) becomes the field of view the image worlds move over their picture.
    """
    return center_surround(blocks(gray(image), VIEW_PIXELS))


def contrast_normalise(channels: np.ndarray) -> np.ndarray:
    """The channels divided by the strongest, so it is 1 (a view with no contrast stays 0).

    A retina's gain control: the pattern of a view, not its overall contrast, is what the
    sensors report, so weak and strong views alike give channels the feature creator can group.
    """
    peak = float(channels.max())
    return channels / peak if peak > 0.0 else channels.copy()


def retina_sensor_names() -> tuple[str, ...]:
    """Names of the 50 sensors: on_r_c then off_r_c, row-major over the field of view."""
    cells = [f"{r}_{c}" for r in range(FOV) for c in range(FOV)]
    return tuple(f"on_{x}" for x in cells) + tuple(f"off_{x}" for x in cells)


class RetinaWorld(LatticeWorld):
    """A window on a fixed image; the position (row, column offset in blocks) is the lattice cell.

    Subclasses set `SHAPE` (positions along each axis; a 1-D world has one axis, the column),
    `WRAP` (False: the image has edges), `IMAGE_SEED` and the obs spec.

    Args:
        jump_probability: Chance per step of a jump (default: the class's `JUMP_PROBABILITY`).
    """

    IMAGE_SEED: ClassVar[int]
    """Seed of the procedural image."""
    EXTRA_OBS = True

    def __init__(self, jump_probability: float | None = None) -> None:
        super().__init__(jump_probability)
        shape2 = self.SHAPE if len(self.SHAPE) == 2 else (1, *self.SHAPE)
        self.image = make_image(
            (VIEW_PIXELS + BLOCK * (shape2[0] - 1), VIEW_PIXELS + BLOCK * (shape2[1] - 1)),
            self.IMAGE_SEED,
        )

    def view_at(self, position: np.ndarray) -> np.ndarray:
        """The window's pixels when the world is at `position`."""
        pos = [int(i) for i in position]
        row, col = (pos[0], pos[1]) if len(pos) == 2 else (0, pos[0])
        r0, c0 = BLOCK * row, BLOCK * col
        return self.image[r0 : r0 + VIEW_PIXELS, c0 : c0 + VIEW_PIXELS].copy()

    def _extra_obs(self) -> Arrays:
        return {"view": self.view_at(self._position)}


def retina_specs(ndim: int) -> tuple[dict[str, ArraySpec], dict[str, ArraySpec]]:
    """Obs and command specs of a retina world: the lattice's, plus the window's pixels."""
    obs, command = lattice_specs(ndim)
    obs["view"] = ArraySpec("view", (VIEW_PIXELS, VIEW_PIXELS), "float64")
    return obs, command


class RetinaPreprocess(LatticePreprocess):
    """Contrast-normalised center-surround on/off sensors of the window; subclasses set `STEPS` and action names."""

    sensor_names = retina_sensor_names()

    def sensors(self, obs: Arrays) -> np.ndarray:
        """The 50 center-surround channels of the observation's view, contrast-normalised."""
        return contrast_normalise(center_surround(obs["view"]))
