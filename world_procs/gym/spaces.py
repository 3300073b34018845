"""Gymnasium spaces to BECCA's sensors and action channels, and back (the tables of `bridge`).

`ObsMapping` flattens an observation of a space and turns it into sensors in [0, 1]: one-hot
for discrete parts and for Boxes of category indices, bins for Box elements, the bits of
MultiBinary, the retina's 50 channels for an image Box; a Text part of a Tuple or Dict is
dropped, with a log line. `ActionMapping` turns action
channels in [0, 1] into an action of the space: the strongest channel wins, none active gives
the default. A space neither maps is refused with `UnmappableSpace`. Gymnasium is imported only
when a mapping is built.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from schemas.errors import BeccaError
from schemas.specs import ArraySpec

from ..lattice.retina import VIEW_PIXELS, retina_sensor_names, retina_sensors

__all__ = [
    "ACTION_LEVELS",
    "ACTIVE_THRESHOLD",
    "DEFAULT_BINS",
    "IMAGE_KEY",
    "RANDOM_ACTION",
    "UNBOUNDED_FALLBACK",
    "ActionMapping",
    "ObsMapping",
    "UnmappableSpace",
    "is_image",
]

DEFAULT_BINS = 8
"""Bins per Box observation element: fine enough to tell CartPole's pole leaning a little
from a lot, coarse enough that each bin is visited often in a few thousand steps.

BECCA over 30,000 steps, seeds 0-4, last quarter (`make_gym_task(id, bins=B)` run
in-process), 8 bins against 12, and against the raw values (`bins=0`) binned by the agent's
own discretiser (`agent_proc/discretiser.py`, 16 bins once a channel spreads):

| task | 8 bins | 12 bins | raw, the agent's bins |
|---|---:|---:|---:|
| CartPole | -0.0044 | -0.0050 | -0.0053 |
| MountainCar | -0.0067 | -0.0082 | -0.0078 |
| Acrobot | -0.0016 | -0.0037 | -0.0082 |
| Pendulum | -0.211 | -0.116 | -0.131 |
| MountainCarContinuous | +0.0048 | +0.0052 | +0.0036 |

Pendulum gains from both finer binnings; CartPole, MountainCar and Acrobot lose from both,
Acrobot most; MountainCarContinuous moves little. So the bridge keeps its 8 bins for every Box,
and `bins` chooses otherwise."""
ACTION_LEVELS = 5
"""Action channels per Box action element: low, half-low, middle, half-high, high."""
ACTIVE_THRESHOLD = 0.1
"""An action channel counts as active above this (BECCA's deliberate actions are 1)."""
RANDOM_ACTION = int(np.iinfo(np.int64).min)
"""Command value meaning "no channel active, draw an action" (no real action is this low)."""
UNBOUNDED_FALLBACK = 10.0
"""Range (+-) assumed for an infinite Box bound of an environment not in `KNOWN_ENVS`."""
IMAGE_KEY = "image"
"""The world's array of an observation that is one image (and the prefix of a clashing name)."""
IMAGE_CHANNELS = (1, 3, 4)
"""Channels of an image Box's last axis: gray, RGB, RGBA."""
RESERVED_KEYS = ("obs", "reward", "terminated", "truncated", "episode_start")
"""The world's other arrays: an image part of one of these names is called `image_<name>`."""

log = logging.getLogger(__name__)


class UnmappableSpace(BeccaError, ValueError):
    """A Gymnasium space has no mapping to sensors or action channels."""


@dataclass
class _Leaf:
    """One part of an observation: where it lies and how it becomes sensors."""

    kind: str  # "onehot" (Discrete, MultiDiscrete, categories), "bits", "bins" (Box), "image"
    start: int  # first index in the flat observation (an image is not in it)
    size: int  # flat elements (0 for an image)
    sizes: np.ndarray  # sensors per element (an image: one per retina channel)
    low: np.ndarray  # one-hot: the value of the first category; bins: the range's low end
    high: np.ndarray  # bins: the range's high end (unused otherwise)
    key: str = ""  # an image: the name of its own array in the world's observation


def is_image(space: Any) -> bool:
    """Whether a space is a picture: a uint8 Box, H x W or H x W x C with C = 1, 3 or 4.

    Each side must be at least the retina's window (`retina.VIEW_PIXELS`), so every block of
    the field of view has pixels; a smaller uint8 Box is binned as numbers.
    """
    from gymnasium import spaces

    shape = getattr(space, "shape", None) or ()
    return (
        isinstance(space, spaces.Box)
        and space.dtype == np.uint8
        and (len(shape) == 2 or (len(shape) == 3 and shape[2] in IMAGE_CHANNELS))
        and min(shape[:2]) >= VIEW_PIXELS
    )


def _image_key(label: str) -> str:
    """The name of an image part's own array: after its label, `IMAGE_KEY` for a whole space."""
    key = IMAGE_KEY if label == "obs" else label
    return key if key not in RESERVED_KEYS else f"{IMAGE_KEY}_{key}"


def _parts(space: Any, label: str) -> list[tuple[str, Any, Any]]:
    """A Tuple's or Dict's parts: (label, index into an observation, space), in order."""
    from gymnasium import spaces

    if isinstance(space, spaces.Dict):
        return [(str(k), k, s) for k, s in space.spaces.items()]
    return [(f"{label}{i}", i, s) for i, s in enumerate(space.spaces)]


def _is_text(space: Any) -> bool:
    """Whether a space's values are strings (Text; MiniGrid's MissionSpace)."""
    from gymnasium import spaces

    if isinstance(space, spaces.Text):
        return True
    if getattr(space, "shape", None) is not None:
        return False  # arrays, even of strings, are no such space
    dtype = getattr(space, "dtype", None)
    if dtype is not None and np.dtype(dtype).kind == "U":
        return True
    try:
        return isinstance(space.sample(), str)
    except Exception:  # a space that cannot sample tells nothing; it is refused below
        return False


class ObsMapping:
    """Maps observations of a Gymnasium space to the world's arrays and to sensors in [0, 1].

    The world's `obs` array is the observation flattened to numbers; each image part (see
    `is_image`) travels as its own uint8 array instead, named `IMAGE_KEY` for a whole-space
    image, else after its Dict key (or Tuple label). A part whose values are strings (Text)
    carries no sensor value: inside a Dict or Tuple it is dropped and logged (`dropped`).
    """

    def __init__(
        self,
        space: Any,
        bins: int | Sequence[int] = DEFAULT_BINS,
        bounds: Sequence[tuple[float, float]] | None = None,
        names: Sequence[str] | None = None,
        categories: Mapping[str, Sequence[Sequence[str]]] | None = None,
        channels: Sequence[str] = (),
    ) -> None:
        """Builds the mapping.

        Args:
            space: The observation space.
            bins: Bins per Box element: one count for all, or one per Box element in order.
            bounds: Binning range per Box element (replacing the space's bounds), in order.
            names: Names of the Box elements, in order (default x0, x1, ...).
            categories: Box parts (by Dict key or label) holding category indices along their
                last axis: per channel, the names of its categories in index order; each
                element is then one-hot over its channel's categories (MiniGrid's view).
            channels: Names of those channels (default c0, c1, ...).

        Raises:
            UnmappableSpace: For a space (or a part of one) with no mapping.
        """
        self.space = space
        self.leaves: list[_Leaf] = []
        self.sensor_names: list[str] = []
        self.images: dict[str, ArraySpec] = {}
        """The image parts' own arrays of the world's observation, by name."""
        self.dropped: list[str] = []
        """The parts that carry no sensor value, as `label (space)`."""
        self._bins = bins
        self._bounds = None if bounds is None else [tuple(map(float, b)) for b in bounds]
        self._names = None if names is None else list(names)
        self._categories = {k: [tuple(c) for c in v] for k, v in (categories or {}).items()}
        self._channels = list(channels)
        self._box_elems = 0
        if _is_text(space):
            raise self._refusal(space)
        self.size = self._add(space, "obs")
        if self.dropped:
            log.info(
                "observation parts dropped, they carry no sensor value: %s", ", ".join(self.dropped)
            )
        self.n_sensors = sum(int(leaf.sizes.sum()) for leaf in self.leaves)
        if self.n_sensors == 0:
            raise self._refusal(space)
        self._offsets = np.concatenate(
            [[0], np.cumsum(np.concatenate([leaf.sizes for leaf in self.leaves]))]
        ).astype(np.int64)

    def _bins_at(self, i: int) -> int:
        if isinstance(self._bins, int):
            return self._bins
        if i >= len(self._bins):
            raise ValueError(f"ObsMapping: bins has {len(self._bins)} entries, needs > {i}")
        return int(self._bins[i])

    @staticmethod
    def _refusal(space: Any) -> UnmappableSpace:
        return UnmappableSpace(
            f"observation space {space!r} ({type(space).__name__}) has no sensor mapping; "
            f"the bridge maps Discrete, MultiDiscrete, MultiBinary, Box, and Tuple/Dict of "
            f"these (a Text part of a Tuple/Dict is dropped)"
        )

    def _add(self, space: Any, label: str) -> int:
        from gymnasium import spaces

        start = sum(leaf.size for leaf in self.leaves)
        if isinstance(space, spaces.Discrete):
            n, s = int(space.n), int(space.start)
            self.leaves.append(_Leaf("onehot", start, 1, np.array([n]), np.array([s]), np.zeros(1)))
            self.sensor_names += [f"{label}={s + i}" for i in range(n)]
            return 1
        if isinstance(space, spaces.MultiDiscrete):
            nvec = np.asarray(space.nvec, dtype=np.int64).ravel()
            starts = np.asarray(space.start, dtype=np.int64).ravel()
            self.leaves.append(_Leaf("onehot", start, nvec.size, nvec, starts, np.zeros(nvec.size)))
            for j, (n, s) in enumerate(zip(nvec, starts, strict=True)):
                self.sensor_names += [f"{label}[{j}]={s + i}" for i in range(int(n))]
            return int(nvec.size)
        if isinstance(space, spaces.MultiBinary):
            size = int(np.prod(space.shape))
            self.leaves.append(
                _Leaf("bits", start, size, np.ones(size, np.int64), np.zeros(size), np.ones(size))
            )
            self.sensor_names += [f"{label}[{j}]" for j in range(size)]
            return size
        if isinstance(space, spaces.Box) and label in self._categories:
            return self._add_categories(space, label, start)
        if is_image(space):
            key = _image_key(label)
            self.images[key] = ArraySpec(key, tuple(int(d) for d in space.shape), "uint8")
            n = len(retina_sensor_names())
            self.leaves.append(
                _Leaf("image", start, 0, np.ones(n, np.int64), np.zeros(0), np.zeros(0), key)
            )
            self.sensor_names += [f"{key}.{name}" for name in retina_sensor_names()]
            return 0
        if isinstance(space, spaces.Box):
            return self._add_box(space, label, start)
        if isinstance(space, spaces.Tuple | spaces.Dict):
            size = 0
            for key, _, part in _parts(space, label):
                if _is_text(part):
                    self.dropped.append(f"{key} ({type(part).__name__})")
                else:
                    size += self._add(part, key)
            return size
        raise self._refusal(space)

    def _add_categories(self, space: Any, label: str, start: int) -> int:
        """A Box of category indices along its last axis: one-hot per element."""
        per_channel = self._categories[label]
        shape = tuple(int(d) for d in space.shape)
        if shape[-1] != len(per_channel):
            raise UnmappableSpace(
                f"observation {label} {space}: its last axis has {shape[-1]} channels, the "
                f"categories name {len(per_channel)}"
            )
        counts = np.array([len(c) for c in per_channel], dtype=np.int64)
        size = int(np.prod(shape))
        self.leaves.append(
            _Leaf(
                "onehot",
                start,
                size,
                np.tile(counts, size // counts.size),
                np.zeros(size),
                np.zeros(size),
            )
        )
        channels = self._channels or [f"c{j}" for j in range(counts.size)]
        for index in np.ndindex(*shape):
            cell = ",".join(map(str, index[:-1]))
            channel = index[-1]
            self.sensor_names += [
                f"{label}[{cell}].{channels[channel]}={name}" for name in per_channel[channel]
            ]
        return size

    def _add_box(self, space: Any, label: str, start: int) -> int:
        """A Box of numbers: `bins` equal-width bins per element."""
        size = int(np.prod(space.shape))
        low = np.asarray(space.low, dtype=np.float64).ravel().copy()
        high = np.asarray(space.high, dtype=np.float64).ravel().copy()
        first = self._box_elems
        if self._bounds is not None:
            if len(self._bounds) < first + size:
                raise ValueError(
                    f"ObsMapping: bounds has {len(self._bounds)} entries, the Box "
                    f"observation elements need {first + size}"
                )
            for j in range(size):
                low[j], high[j] = self._bounds[first + j]
        bad = ~(np.isfinite(low) & np.isfinite(high))
        if bad.any():
            warnings.warn(
                f"Box observation {label} {space} has infinite bounds at elements "
                f"{np.flatnonzero(bad).tolist()}; binning them over "
                f"+-{UNBOUNDED_FALLBACK:g} (give bounds to choose the range)",
                stacklevel=4,
            )
            low[bad], high[bad] = -UNBOUNDED_FALLBACK, UNBOUNDED_FALLBACK
        if not np.all(high > low):
            raise UnmappableSpace(
                f"Box observation {label} {space}: every element needs high > low to be "
                f"binned, got low={low.tolist()} high={high.tolist()}"
            )
        sizes = np.array([self._bins_at(first + j) for j in range(size)], dtype=np.int64)
        raw = bool((sizes == 0).all())
        if not raw and (sizes < 1).any():
            raise ValueError(f"ObsMapping: bins must be >= 1 (or all 0), got {sizes.tolist()}")
        if raw:
            sizes = np.ones(size, dtype=np.int64)
        self.leaves.append(_Leaf("raw" if raw else "bins", start, size, sizes, low, high))
        for j in range(size):
            name = (
                self._names[first + j]
                if self._names and first + j < len(self._names)
                else f"x{first + j}"
            )
            if raw:
                self.sensor_names.append(name)
            else:
                self.sensor_names += [f"{name}_bin{b}" for b in range(int(sizes[j]))]
        self._box_elems += size
        return size

    def arrays(self, obs: Any) -> dict[str, np.ndarray]:
        """The world's arrays of a raw observation: `obs` (the flat numbers) and each image."""
        out = {"obs": np.empty(self.size)}
        self._flatten(self.space, obs, out, 0, "obs")
        return out

    def flatten(self, obs: Any) -> np.ndarray:
        """The raw observation's numbers (images left out) as a float64 vector of `size`."""
        return self.arrays(obs)["obs"]

    def _flatten(
        self, space: Any, obs: Any, out: dict[str, np.ndarray], at: int, label: str
    ) -> int:
        from gymnasium import spaces

        if isinstance(space, spaces.Tuple | spaces.Dict):
            for key, index, part in _parts(space, label):
                if not _is_text(part):
                    at = self._flatten(part, obs[index], out, at, key)
            return at
        if is_image(space) and label not in self._categories:
            out[_image_key(label)] = np.asarray(obs, dtype=np.uint8)
            return at
        values = np.asarray(obs, dtype=np.float64).ravel()
        out["obs"][at : at + values.size] = values
        return at + values.size

    def sensors(self, arrays: Mapping[str, np.ndarray], episode_start: float) -> np.ndarray:
        """Sensors of the world's arrays of an observation, then the `episode_start` flag."""
        flat = arrays["obs"]
        out = np.zeros(self.n_sensors + 1)
        i = 0
        for leaf in self.leaves:
            at = self._offsets[i]
            if leaf.kind == "image":
                n = int(leaf.sizes.size)
                out[at : at + n] = retina_sensors(arrays[leaf.key])
                i += n
                continue
            v = flat[leaf.start : leaf.start + leaf.size]
            if leaf.kind == "raw":
                frac = (v - leaf.low) / (leaf.high - leaf.low)
                out[at : at + leaf.size] = np.clip(frac, 0.0, 1.0)
                i += leaf.size
                continue
            if leaf.kind == "onehot":
                idx = np.clip(np.rint(v - leaf.low).astype(np.int64), 0, leaf.sizes - 1)
            elif leaf.kind == "bits":
                out[at : at + leaf.size] = v > 0.5
                i += leaf.size
                continue
            else:
                frac = (v - leaf.low) / (leaf.high - leaf.low)
                idx = np.clip(np.floor(frac * leaf.sizes).astype(np.int64), 0, leaf.sizes - 1)
            out[self._offsets[i : i + leaf.size] + idx] = 1.0
            i += leaf.size
        out[-1] = 1.0 if episode_start else 0.0
        return out


class ActionMapping:
    """Maps action channels in [0, 1] to a Gymnasium action and back (for oracles)."""

    def __init__(
        self, space: Any, default_action: int | None = 0, names: Sequence[str] | None = None
    ) -> None:
        """Builds the mapping.

        Args:
            space: The action space.
            default_action: Discrete action when no channel is active (offset from the start);
                None: `RANDOM_ACTION`, which the world replaces by a random one.
            names: Names of the discrete actions.

        Raises:
            UnmappableSpace: For a space with no mapping.
        """
        from gymnasium import spaces

        self.space = space
        self._scalar = isinstance(space, spaces.Discrete)
        if isinstance(space, spaces.Discrete):
            self.kind = "discrete"
            n = int(space.n)
            self.nvec = np.array([n])
            self.starts = np.array([int(space.start)])
            if default_action is None:
                self.defaults = np.array([RANDOM_ACTION - int(space.start)])
            elif 0 <= default_action < n:
                self.defaults = np.array([default_action])
            else:
                raise ValueError(f"default_action {default_action} outside 0..{n - 1}")
            self.names = (
                list(names)
                if names is not None and len(names) == n
                else [f"action_{int(space.start) + i}" for i in range(n)]
            )
            self.spec = ArraySpec("action", (1,), "int64")
        elif isinstance(space, spaces.MultiDiscrete):
            self.kind = "discrete"
            self.nvec = np.asarray(space.nvec, dtype=np.int64).ravel()
            self.starts = np.asarray(space.start, dtype=np.int64).ravel()
            self.defaults = np.zeros(self.nvec.size, dtype=np.int64)
            self.names = [
                f"a{j}={s + i}"
                for j, (n, s) in enumerate(zip(self.nvec, self.starts, strict=True))
                for i in range(int(n))
            ]
            self.spec = ArraySpec("action", (self.nvec.size,), "int64")
        elif isinstance(space, spaces.MultiBinary):
            self.kind = "bits"
            size = int(np.prod(space.shape))
            self.names = [f"bit{j}" for j in range(size)]
            self.spec = ArraySpec("action", (size,), "int64")
        elif isinstance(space, spaces.Box):
            low = np.asarray(space.low, dtype=np.float64).ravel()
            high = np.asarray(space.high, dtype=np.float64).ravel()
            if not (np.isfinite(low).all() and np.isfinite(high).all()):
                raise UnmappableSpace(
                    f"action space {space!r} (Box) has infinite bounds: it cannot be "
                    f"discretised into {ACTION_LEVELS} levels per element"
                )
            self.kind = "box"
            self.levels = np.linspace(low, high, ACTION_LEVELS).T  # (elements, levels)
            self.box_default = np.clip(0.0, low, high)
            self.names = [f"a{j}={lvl:+.3g}" for j in range(low.size) for lvl in self.levels[j]]
            self.spec = ArraySpec("action", (low.size,), "float64")
        else:
            raise UnmappableSpace(
                f"action space {space!r} ({type(space).__name__}) has no action mapping; the "
                f"bridge maps Discrete, MultiDiscrete, MultiBinary and bounded Box"
            )
        self.n_channels = len(self.names)
        self.idle_is_noop = not (
            self.kind == "discrete" and bool((self.defaults + self.starts == RANDOM_ACTION).any())
        )
        """Whether no active channel gives a fixed action (a no-op or a documented default)
        rather than a random one."""

    def command(self, action: np.ndarray) -> np.ndarray:
        """The world command (`action` array) for action channels in [0, 1]."""
        a = np.asarray(action, dtype=np.float64)
        if self.kind == "bits":
            return (a > 0.5).astype(np.int64)
        if self.kind == "box":
            rows = a.reshape(self.levels.shape)
            best = rows.argmax(axis=1)
            active = rows.max(axis=1) > ACTIVE_THRESHOLD
            picked = self.levels[np.arange(rows.shape[0]), best]
            return np.where(active, picked, self.box_default)
        out = np.empty(self.nvec.size, dtype=np.int64)
        at = 0
        for j, n in enumerate(self.nvec):
            part = a[at : at + n]
            best = int(part.argmax())
            out[j] = self.starts[j] + (best if part[best] > ACTIVE_THRESHOLD else self.defaults[j])
            at += n
        return out

    def to_gym(self, command: np.ndarray) -> Any:
        """The Gymnasium action for a world command."""
        if self.kind == "box":
            return np.asarray(command, dtype=self.space.dtype).reshape(self.space.shape)
        if self.kind == "bits":
            return np.asarray(command, dtype=self.space.dtype).reshape(self.space.shape)
        if self._scalar:
            return int(command[0])
        return np.asarray(command, dtype=self.space.dtype)

    def channels_for(self, gym_action: int | np.ndarray) -> np.ndarray:
        """The action channels that choose `gym_action` (for an oracle).

        Args:
            gym_action: A discrete action (a Discrete space), or the Box action's values, each
                element then choosing the level nearest to it.

        Returns:
            One active channel (per element, for a Box), the others 0.
        """
        out = np.zeros(self.n_channels)
        if self.kind == "box":
            values = np.asarray(gym_action, dtype=np.float64).reshape(-1, 1)
            nearest = np.abs(self.levels - values).argmin(axis=1)
            out[np.arange(len(nearest)) * ACTION_LEVELS + nearest] = 1.0
            return out
        out[int(gym_action) - int(self.starts[0])] = 1.0
        return out
