"""Gymnasium spaces to BECCA's sensors and action channels, and back (the tables of `bridge`).

`ObsMapping` flattens an observation of a space and turns it into sensors in [0, 1]: one-hot
for discrete parts, bins for Box elements, the bits of MultiBinary. `ActionMapping` turns action
channels in [0, 1] into an action of the space: the strongest channel wins, none active gives
the default. A space neither maps is refused with `UnmappableSpace`. Gymnasium is imported only
when a mapping is built.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from schemas.errors import BeccaError
from schemas.specs import ArraySpec

__all__ = [
    "ACTION_LEVELS",
    "ACTIVE_THRESHOLD",
    "DEFAULT_BINS",
    "RANDOM_ACTION",
    "UNBOUNDED_FALLBACK",
    "ActionMapping",
    "ObsMapping",
    "UnmappableSpace",
]

DEFAULT_BINS = 8
"""Bins per Box observation element: fine enough to tell CartPole's pole leaning a little
from a lot, coarse enough that each bin is visited often in a few thousand steps."""
ACTION_LEVELS = 5
"""Action channels per Box action element: low, half-low, middle, half-high, high."""
ACTIVE_THRESHOLD = 0.1
"""An action channel counts as active above this (BECCA's deliberate actions are 1)."""
RANDOM_ACTION = int(np.iinfo(np.int64).min)
"""Command value meaning "no channel active, draw an action" (no real action is this low)."""
UNBOUNDED_FALLBACK = 10.0
"""Range (+-) assumed for an infinite Box bound of an environment not in `KNOWN_ENVS`."""


class UnmappableSpace(BeccaError, ValueError):
    """A Gymnasium space has no mapping to sensors or action channels."""


@dataclass
class _Leaf:
    """One part of a flattened observation: where it lies and how it becomes sensors."""

    kind: str  # "onehot" (Discrete, MultiDiscrete), "bits" (MultiBinary), "bins" (Box)
    start: int  # first index in the flat observation
    size: int  # flat elements
    sizes: np.ndarray  # sensors per element
    low: np.ndarray  # one-hot: the value of the first category; bins: the range's low end
    high: np.ndarray  # bins: the range's high end (unused otherwise)


class ObsMapping:
    """Flattens observations of a Gymnasium space and maps them to sensors in [0, 1]."""

    def __init__(
        self,
        space: Any,
        bins: int | Sequence[int] = DEFAULT_BINS,
        bounds: Sequence[tuple[float, float]] | None = None,
        names: Sequence[str] | None = None,
    ) -> None:
        """Builds the mapping.

        Args:
            space: The observation space.
            bins: Bins per Box element: one count for all, or one per Box element in order.
            bounds: Binning range per Box element (replacing the space's bounds), in order.
            names: Names of the Box elements, in order (default x0, x1, ...).

        Raises:
            UnmappableSpace: For a space (or a part of one) with no mapping.
        """
        self.space = space
        self.leaves: list[_Leaf] = []
        self.sensor_names: list[str] = []
        self._bins = bins
        self._bounds = None if bounds is None else [tuple(map(float, b)) for b in bounds]
        self._names = None if names is None else list(names)
        self._box_elems = 0
        self.size = self._add(space, "obs")
        self.n_sensors = sum(int(leaf.sizes.sum()) for leaf in self.leaves)
        self._offsets = np.concatenate(
            [[0], np.cumsum(np.concatenate([leaf.sizes for leaf in self.leaves]))]
        ).astype(np.int64)

    def _bins_at(self, i: int) -> int:
        if isinstance(self._bins, int):
            return self._bins
        if i >= len(self._bins):
            raise ValueError(f"ObsMapping: bins has {len(self._bins)} entries, needs > {i}")
        return int(self._bins[i])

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
        if isinstance(space, spaces.Box):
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
                    stacklevel=3,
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
        if isinstance(space, spaces.Tuple):
            return sum(self._add(s, f"{label}{i}") for i, s in enumerate(space.spaces))
        if isinstance(space, spaces.Dict):
            return sum(self._add(s, str(k)) for k, s in space.spaces.items())
        raise UnmappableSpace(
            f"observation space {space!r} ({type(space).__name__}) has no sensor mapping; "
            f"the bridge maps Discrete, MultiDiscrete, MultiBinary, Box, and Tuple/Dict of these"
        )

    def flatten(self, obs: Any) -> np.ndarray:
        """The raw observation as a float64 vector of `size` numbers."""
        out = np.empty(self.size)
        self._flatten(self.space, obs, out, 0)
        return out

    def _flatten(self, space: Any, obs: Any, out: np.ndarray, at: int) -> int:
        from gymnasium import spaces

        if isinstance(space, spaces.Tuple):
            for s, o in zip(space.spaces, obs, strict=True):
                at = self._flatten(s, o, out, at)
            return at
        if isinstance(space, spaces.Dict):
            for k, s in space.spaces.items():
                at = self._flatten(s, obs[k], out, at)
            return at
        values = np.asarray(obs, dtype=np.float64).ravel()
        out[at : at + values.size] = values
        return at + values.size

    def sensors(self, flat: np.ndarray, episode_start: float) -> np.ndarray:
        """Sensors of a flattened observation, then the `episode_start` flag."""
        out = np.zeros(self.n_sensors + 1)
        i = 0
        for leaf in self.leaves:
            v = flat[leaf.start : leaf.start + leaf.size]
            if leaf.kind == "raw":
                frac = (v - leaf.low) / (leaf.high - leaf.low)
                out[self._offsets[i] : self._offsets[i] + leaf.size] = np.clip(frac, 0.0, 1.0)
                i += leaf.size
                continue
            if leaf.kind == "onehot":
                idx = np.clip(np.rint(v - leaf.low).astype(np.int64), 0, leaf.sizes - 1)
            elif leaf.kind == "bits":
                out[self._offsets[i] : self._offsets[i] + leaf.size] = v > 0.5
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
