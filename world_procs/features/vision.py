"""vision_features: center-surround patches of natural photographs, for the feature creator.

Not a reward task: there is no action and no reward. A window wanders over real photographs
that scikit-image ships inside its wheel (`skimage.data`: camera, astronaut, coffee, chelsea;
read from the installed package, never downloaded), and each step's view becomes the same
5x5 center-surround field of view, with on and off channels, that the image worlds use
(`world_procs.lattice.retina.center_surround`). `launch.bench.features` feeds the stream to the BECCA
agent's feature creator and draws the features it builds, per level, back in pixel space.

Stream (one step):

1. with probability `JUMP_PROBABILITY` the window jumps to a random photo and place; else it
   moves by a random step of up to `MAX_SHIFT` pixels each way (stopping at the edges), so
   consecutive patches overlap, as the views of a saccading eye do, and features of later
   steps can group with those of earlier ones into higher levels;
2. the window's `VIEW_PIXELS` x `VIEW_PIXELS` pixels of the photo, shrunk by `DOWNSAMPLE`,
   are averaged into the 5x5 superpixels of the image worlds' field of view (see
   `world_procs.lattice.retina`), and each superpixel's center-surround response (its brightness
   minus the mean of its 8 neighbours, the field's edge repeated) gives an on and an off
   channel;
3. the sensors are binned to the strongest responses: the `N_ACTIVE` channels with the largest
   response (above `MIN_CONTRAST`) are 1, the others 0. Natural patches' graded responses are
   weak and vary in contrast from patch to patch, so pairs of graded channels are never
   co-active enough to group; their strongest channels are (an edge's on and off sides).

| sensor    | meaning                                                   | range  |
|-----------|-----------------------------------------------------------|--------|
| on_r_c    | superpixel (r, c) among the most brighter than its surround, r, c = 0..4 | {0, 1} |
| off_r_c   | superpixel (r, c) among the most darker than its surround                | {0, 1} |

Projection to pixel space (`to_pixels`): a vector over the 50 sensors is drawn as the 5x5
field of on minus off weights, each superpixel `BLOCK` x `BLOCK` pixels: bright where the
feature wants light, dark where it wants shade.

Version history: v1, first version.
"""

from __future__ import annotations

import numpy as np

from schemas.errors import BeccaError

from ..lattice.retina import BLOCK, FOV, VIEW_PIXELS, retina_sensor_names

__all__ = [
    "PHOTOS",
    "DOWNSAMPLE",
    "MAX_SHIFT",
    "JUMP_PROBABILITY",
    "PhotosMissing",
    "load_photos",
    "N_ACTIVE",
    "PatchStream",
    "patch_sensors",
    "to_pixels",
]

PHOTOS = ("camera", "astronaut", "coffee", "chelsea")
"""`skimage.data` photographs bundled in the scikit-image wheel (no download at run time)."""
DOWNSAMPLE = 4
"""Photos are shrunk by this factor (block means), so a 10-pixel window spans 40 original
pixels: edges and textures at the scale of objects' parts, not of JPEG noise."""
MAX_SHIFT = 2
"""Largest move of the window per step along each axis, in (shrunk) pixels."""
JUMP_PROBABILITY = 0.05
"""Chance per step of a jump to a random photo and place (a saccade to somewhere new)."""
N_ACTIVE = 8
"""Channels on per patch: about one in six, sparse like a retina's strongest responders."""
MIN_CONTRAST = 0.02
"""Smallest center-surround response (brightness in [0, 1]) that can turn a channel on, so a
flat patch (sky, a wall) has few or no channels on."""


def patch_sensors(view: np.ndarray) -> np.ndarray:
    """The 50 binned center-surround sensors of a `VIEW_PIXELS` square view."""
    fov = np.asarray(view, dtype=np.float64).reshape(FOV, BLOCK, FOV, BLOCK).mean(axis=(1, 3))
    padded = np.pad(fov, 1, mode="edge")
    surround = sum(
        padded[1 + dr : 1 + dr + FOV, 1 + dc : 1 + dc + FOV]
        for dr in (-1, 0, 1)
        for dc in (-1, 0, 1)
        if dr or dc
    )
    response = (fov - surround / 8.0).ravel()
    channels = np.concatenate([response, -response])
    out = np.zeros(channels.size)
    top = np.argpartition(channels, -N_ACTIVE)[-N_ACTIVE:]
    out[top[channels[top] > MIN_CONTRAST]] = 1.0
    return out


class PhotosMissing(BeccaError, ImportError):
    """scikit-image, whose bundled photographs this task uses, is not installed."""


def load_photos(names: tuple[str, ...] = PHOTOS) -> list[np.ndarray]:
    """The photographs as grayscale float arrays in [0, 1], shrunk by `DOWNSAMPLE`.

    Raises:
        PhotosMissing: When scikit-image is not installed.
    """
    try:
        import skimage.data
    except ImportError as e:
        raise PhotosMissing(
            f"vision_features needs scikit-image's bundled photos: `uv add scikit-image` ({e})"
        ) from None
    out = []
    for name in names:
        img = np.asarray(getattr(skimage.data, name)(), dtype=np.float64)
        if img.ndim == 3:  # RGB (drop alpha) to luminance, ITU-R 601 weights
            img = img[..., :3] @ np.array([0.299, 0.587, 0.114])
        img /= 255.0
        h, w = (s // DOWNSAMPLE * DOWNSAMPLE for s in img.shape)
        small = img[:h, :w].reshape(h // DOWNSAMPLE, DOWNSAMPLE, w // DOWNSAMPLE, DOWNSAMPLE)
        out.append(small.mean(axis=(1, 3)))
    return out


class PatchStream:
    """An endless, seeded stream of center-surround sensor vectors from wandering windows."""

    sensor_names = retina_sensor_names()
    n_sensors = len(sensor_names)

    def __init__(self, seed: int = 0, photos: list[np.ndarray] | None = None) -> None:
        """Loads the photos and places the window at random.

        Args:
            seed: Seed of the window's wandering.
            photos: Grayscale images in [0, 1] (default `load_photos()`).
        """
        self.photos = load_photos() if photos is None else photos
        self._rng = np.random.default_rng(seed)
        self._jump()

    def _jump(self) -> None:
        self.photo = int(self._rng.integers(len(self.photos)))
        h, w = self.photos[self.photo].shape
        self.row = int(self._rng.integers(h - VIEW_PIXELS + 1))
        self.col = int(self._rng.integers(w - VIEW_PIXELS + 1))

    def view(self) -> np.ndarray:
        """The window's current pixels."""
        img = self.photos[self.photo]
        return img[self.row : self.row + VIEW_PIXELS, self.col : self.col + VIEW_PIXELS]

    def next(self) -> np.ndarray:
        """Moves (or jumps) the window and returns the new view's 50 sensors."""
        if self._rng.random() < JUMP_PROBABILITY:
            self._jump()
        else:
            h, w = self.photos[self.photo].shape
            dr, dc = self._rng.integers(-MAX_SHIFT, MAX_SHIFT + 1, 2)
            self.row = int(np.clip(self.row + dr, 0, h - VIEW_PIXELS))
            self.col = int(np.clip(self.col + dc, 0, w - VIEW_PIXELS))
        return patch_sensors(self.view())


def to_pixels(sensor_weights: np.ndarray) -> np.ndarray:
    """A vector over the 50 sensors drawn in pixel space: on minus off, `VIEW_PIXELS` square."""
    w = np.asarray(sensor_weights, dtype=np.float64)
    field = (w[: FOV * FOV] - w[FOV * FOV :]).reshape(FOV, FOV)
    return np.kron(field, np.ones((BLOCK, BLOCK)))
