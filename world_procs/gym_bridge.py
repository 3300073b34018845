"""gym:<EnvId>: any Gymnasium environment as a BECCA world, preprocessing and reward calculator.

`make_gym_task("CartPole-v1")` (task id `gym:CartPole-v1`) wraps `gymnasium.make(env_id)` with
no rendering. The three parts follow the paper's split, so each runs as its own process:

- `GymWorld` steps the environment and reports its raw observation flattened to numbers, the
  raw reward of the step that led there, and the episode flags. Episodes reset transparently:
  a terminated or truncated step is reported as it is (so the reward stays with the state that
  earned it); the *next* step ignores its command, resets the environment and reports the new
  episode's first observation with `episode_start` = 1 and reward 0. The world itself never
  ends, as BECCA's worlds never do.
- `GymPreprocess` maps the observation to sensors in [0, 1] and action channels to a Gymnasium
  action (tables below).
- `GymReward` maps the raw reward into [-1, 1] by the environment's `RewardScale`.

Observation space → sensors (Tuple and Dict spaces concatenate their parts in order):

| space                | sensors                                                           |
|----------------------|-------------------------------------------------------------------|
| Discrete(n)          | n, one-hot                                                        |
| MultiDiscrete(nvec)  | sum(nvec), one-hot per element                                    |
| MultiBinary(n)       | n, the bits                                                       |
| Box(low, high)       | `bins` per element, one-hot over equal-width bins of [low, high]  |
| Tuple, Dict          | the sensors of each part, in order                                |

A Box element whose bound is infinite takes its range from `KNOWN_ENVS` (e.g. CartPole's
velocities) or else `UNBOUNDED_FALLBACK`, with a warning; values past the range fall into the
end bins. The last sensor is always `episode_start` (1 on an episode's first observation).

Action channels → Gymnasium action:

| space               | channels                    | rule                                         |
|---------------------|-----------------------------|----------------------------------------------|
| Discrete(n)         | n, one per action           | strongest channel wins; none active: default |
| MultiDiscrete(nvec) | sum(nvec)                   | the same, per element (default 0)            |
| MultiBinary(n)      | n                           | bit on when its channel is above 0.5         |
| Box(low, high)      | `ACTION_LEVELS` per element | strongest level wins; none active: 0 clipped |

A channel is active above `ACTIVE_THRESHOLD`. The default discrete action is the environment's
no-op where it has one (MountainCar: no push), else `KNOWN_ENVS`' entry, else 0. Any other space
(Graph, Text, Sequence, OneOf, an unbounded Box action) is refused with `UnmappableSpace`
naming the space.

Reward: `clip(scale * r + offset + terminated_bonus * terminated, -1, 1)`, per environment:

| environment            | scale    | offset | on terminated | meaning after mapping                  |
|------------------------|----------|--------|---------------|----------------------------------------|
| FrozenLake             | 2        | 0      | -1            | goal +1, hole -1, else 0               |
| Taxi                   | 0.05     | 0      | 0             | step -0.05, delivery +1, illegal -0.5  |
| CliffWalking           | 0.01     | 0      | +1            | step -0.01, cliff -1, goal +0.99       |
| CartPole               | 1        | -1     | -1            | balancing 0, falling -1                |
| MountainCar, Acrobot   | 0.01     | 0      | +1            | step -0.01, goal +0.99                 |
| MountainCarContinuous  | 0.01     | 0      | 0             | goal +1, small action cost             |
| Pendulum               | 1/16.27  | 0      | 0             | [-1, 0], 0 upright and still           |
| Blackjack              | 1        | 0      | 0             | win +1, loss -1 (natural clipped to 1) |
| anything else          | 1        | 0      | 0             | the raw reward, clipped                |

Truncation (a time limit) is not termination and earns no bonus. An episode's first
observation (no step led to it) has reward 0. Oracles (used only to
normalise benchmark scores): value iteration on the environment's own transition table
(`env.unwrapped.P`: FrozenLake, Taxi, CliffWalking) under the mapped reward; CartPole a
hand-written balance rule; MountainCar energy pumping (push the way it already moves).

Observation of the world: `obs` (the flattened raw observation), `reward` (raw reward of the
step into it), `terminated`, `truncated`, `episode_start` (each 0 or 1). Command: `action`.

Version history: v1, first version.
"""

from __future__ import annotations

import difflib
import re
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from schemas.errors import BeccaError
from schemas.specs import ArraySpec

from .base import Arrays, Oracle, Preprocess, RewardCalc, Task, World
from .registry import TaskNotFound

__all__ = [
    "GYM_PREFIX",
    "DEFAULT_BINS",
    "ACTION_LEVELS",
    "ACTIVE_THRESHOLD",
    "UNBOUNDED_FALLBACK",
    "KNOWN_ENVS",
    "EnvDefaults",
    "RewardScale",
    "UnmappableSpace",
    "GymEnvNotFound",
    "GymDependencyMissing",
    "GymWorld",
    "GymPreprocess",
    "GymReward",
    "ObsMapping",
    "ActionMapping",
    "check_env_id",
    "make_gym_task",
]

GYM_PREFIX = "gym:"
"""Task ids that start with this name a Gymnasium environment: `gym:<EnvId>`."""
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
ORACLE_DISCOUNT = 0.99
"""Discount of the value-iteration oracle: plans for the long run and converges."""
ORACLE_ITERATIONS = 2000
"""Most sweeps of value iteration (the toy-text tables have at most a few hundred states)."""


class UnmappableSpace(BeccaError, ValueError):
    """A Gymnasium space has no mapping to sensors or action channels."""


class GymEnvNotFound(TaskNotFound):
    """No Gymnasium environment is registered under the requested id."""


class GymDependencyMissing(BeccaError, ImportError):
    """The Gymnasium environment needs a package that is not installed (box2d, mujoco...)."""


@dataclass(frozen=True)
class RewardScale:
    """Maps a raw Gymnasium reward into [-1, 1]: clip(scale * r + offset + terminated_bonus * t)."""

    scale: float = 1.0
    """Factor on the raw reward."""
    offset: float = 0.0
    """Added to every step's reward (e.g. -1 turns CartPole's +1 per step into 0)."""
    terminated_bonus: float = 0.0
    """Added on a terminating step (not a truncated one): a goal's prize or a failure's cost."""

    def __call__(self, reward: float, terminated: bool) -> float:
        """The mapped reward."""
        value = self.scale * reward + self.offset + (self.terminated_bonus if terminated else 0.0)
        return float(np.clip(value, -1.0, 1.0))


@dataclass(frozen=True)
class EnvDefaults:
    """What the bridge knows about one environment family (ids without namespace or version)."""

    reward: RewardScale = RewardScale()
    """Reward mapping into [-1, 1]."""
    obs_bounds: tuple[tuple[float, float], ...] | None = None
    """Binning range of each Box observation element (replaces the space's bounds)."""
    obs_names: tuple[str, ...] | None = None
    """Names of the Box observation elements (for sensor names)."""
    action_names: tuple[str, ...] | None = None
    """Names of the discrete actions."""
    default_action: int | None = 0
    """Discrete action taken when no channel is active (the no-op where there is one); None:
    a uniformly random action drawn from the world's seeded generator, for environments with
    no no-op, where any fixed action would bias the run."""
    oracle: str | None = None
    """Oracle kind: `value_iteration`, `cartpole` or `mountaincar` (None: no oracle)."""


KNOWN_ENVS: dict[str, EnvDefaults] = {
    "FrozenLake": EnvDefaults(
        RewardScale(2.0, 0.0, -1.0),
        action_names=("left", "down", "right", "up"),
        oracle="value_iteration",
    ),
    "FrozenLake8x8": EnvDefaults(
        RewardScale(2.0, 0.0, -1.0),
        action_names=("left", "down", "right", "up"),
        oracle="value_iteration",
    ),
    "Taxi": EnvDefaults(
        RewardScale(0.05),
        action_names=("south", "north", "east", "west", "pickup", "dropoff"),
        oracle="value_iteration",
    ),
    "CliffWalking": EnvDefaults(
        RewardScale(0.01, 0.0, 1.0),
        action_names=("up", "right", "down", "left"),
        oracle="value_iteration",
    ),
    "CliffWalkingSlippery": EnvDefaults(
        RewardScale(0.01, 0.0, 1.0),
        action_names=("up", "right", "down", "left"),
        oracle="value_iteration",
    ),
    # Velocities are unbounded in the space; these ranges cover what a balancing run visits.
    # The position and angle ranges are where the episode terminates (2.4 m, 12 degrees).
    "CartPole": EnvDefaults(
        RewardScale(1.0, -1.0, -1.0),
        obs_bounds=((-2.4, 2.4), (-2.0, 2.0), (-0.21, 0.21), (-2.0, 2.0)),
        obs_names=("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"),
        action_names=("push_left", "push_right"),
        default_action=None,
        oracle="cartpole",
    ),
    "MountainCar": EnvDefaults(
        RewardScale(0.01, 0.0, 1.0),
        obs_names=("position", "velocity"),
        action_names=("push_left", "no_push", "push_right"),
        default_action=1,
        oracle="mountaincar",
    ),
    "Acrobot": EnvDefaults(
        RewardScale(0.01, 0.0, 1.0),
        obs_names=("cos1", "sin1", "cos2", "sin2", "omega1", "omega2"),
        action_names=("torque_neg", "torque_zero", "torque_pos"),
        default_action=1,
    ),
    "MountainCarContinuous": EnvDefaults(RewardScale(0.01), obs_names=("position", "velocity")),
    "Pendulum": EnvDefaults(
        RewardScale(1.0 / 16.2736044), obs_names=("cos_theta", "sin_theta", "omega")
    ),
    "Blackjack": EnvDefaults(RewardScale(1.0), action_names=("stick", "hit")),
}
"""Per-family defaults, keyed by the id without namespace and version (`CartPole-v1` → CartPole)."""

_UNKNOWN = EnvDefaults()


def family_of(env_id: str) -> str:
    """`ns/Name-v3` → `Name`: the key of `KNOWN_ENVS`."""
    return re.sub(r"-v\d+$", "", env_id.rsplit("/", 1)[-1])


def defaults_for(env_id: str) -> EnvDefaults:
    """The known defaults of `env_id`'s family, or the generic ones."""
    return KNOWN_ENVS.get(family_of(env_id), _UNKNOWN)


# --- observation mapping ------------------------------------------------------------------------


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
            if (sizes < 1).any():
                raise ValueError(f"ObsMapping: bins must be >= 1, got {sizes.tolist()}")
            self.leaves.append(_Leaf("bins", start, size, sizes, low, high))
            for j in range(size):
                name = (
                    self._names[first + j]
                    if self._names and first + j < len(self._names)
                    else f"x{first + j}"
                )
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


# --- action mapping -----------------------------------------------------------------------------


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

    def channels_for(self, gym_action: int) -> np.ndarray:
        """The one-hot action channels that choose discrete action `gym_action`."""
        out = np.zeros(self.n_channels)
        out[int(gym_action) - int(self.starts[0])] = 1.0
        return out


# --- world, preprocessing, reward ---------------------------------------------------------------


def check_env_id(env_id: str) -> None:
    """Raises `GymEnvNotFound` (with the closest id) if Gymnasium has no `env_id`."""
    import gymnasium

    if env_id not in gymnasium.registry:
        close = difflib.get_close_matches(env_id, list(gymnasium.registry), n=1)
        hint = f"; did you mean {GYM_PREFIX}{close[0]}?" if close else ""
        raise GymEnvNotFound(
            f"no Gymnasium environment {env_id!r} (task {GYM_PREFIX}{env_id}){hint} "
            f"(gymnasium {gymnasium.__version__} registers {len(gymnasium.registry)} ids)"
        )


class GymWorld(World):
    """A Gymnasium environment stepped in lockstep, its episodes reset inside the world."""

    family = "gym"

    def __init__(self, env_id: str, obs_mapping_args: dict[str, Any] | None = None, **kwargs: Any):
        """Makes the environment (no rendering).

        Args:
            env_id: Gymnasium id, e.g. `CartPole-v1`.
            obs_mapping_args: Overrides of `ObsMapping`'s `bins`, `bounds` and `names`.
            **kwargs: Passed to `gymnasium.make`.

        Raises:
            GymEnvNotFound: For an unknown id.
            UnmappableSpace: For an observation or action space with no mapping.
        """
        import gymnasium

        check_env_id(env_id)
        self.env_id = env_id
        self.family = f"gym:{env_id}"
        d = defaults_for(env_id)
        try:
            self.env = gymnasium.make(env_id, **kwargs)
        except gymnasium.error.DependencyNotInstalled as e:
            raise GymDependencyMissing(
                f"Gymnasium environment {env_id!r} needs an extra package: {e}"
            ) from None
        self._closed = False
        try:
            args: dict[str, Any] = {"bounds": d.obs_bounds, "names": d.obs_names}
            args.update(obs_mapping_args or {})
            self.obs_map = ObsMapping(self.env.observation_space, **args)
            self.action_map = ActionMapping(self.env.action_space, d.default_action, d.action_names)
        except BaseException:
            self.close()
            raise
        self.obs_spec = {
            "obs": ArraySpec("obs", (self.obs_map.size,), "float64"),
            "reward": ArraySpec("reward", (1,), "float64"),
            "terminated": ArraySpec("terminated", (1,), "float64"),
            "truncated": ArraySpec("truncated", (1,), "float64"),
            "episode_start": ArraySpec("episode_start", (1,), "float64"),
        }
        self.command_spec = {"action": self.action_map.spec}
        self._ended = False
        self._rng = np.random.default_rng()

    def _obs(
        self, obs: Any, reward: float, terminated: bool, truncated: bool, start: bool
    ) -> Arrays:
        return {
            "obs": self.obs_map.flatten(obs),
            "reward": np.array([float(reward)]),
            "terminated": np.array([float(terminated)]),
            "truncated": np.array([float(truncated)]),
            "episode_start": np.array([float(start)]),
        }

    def reset(self, *, seed: int | None = None) -> Arrays:
        """Starts a first episode; later episodes continue the environment's seeded generator."""
        self._rng = np.random.default_rng(seed)
        obs, _ = self.env.reset(seed=seed)
        self._ended = False
        return self._obs(obs, 0.0, False, False, True)

    def step(self, command: Arrays) -> Arrays:
        """Steps the environment; after an episode's last step, resets it instead."""
        if self._ended:
            obs, _ = self.env.reset()
            self._ended = False
            return self._obs(obs, 0.0, False, False, True)
        action = command["action"]
        if self.action_map.kind == "discrete" and (action == RANDOM_ACTION).any():
            action = action.copy()
            pick = action == RANDOM_ACTION
            action[pick] = self.action_map.starts[pick] + self._rng.integers(
                self.action_map.nvec[pick]
            )
        obs, reward, terminated, truncated, _ = self.env.step(self.action_map.to_gym(action))
        self._ended = bool(terminated or truncated)
        return self._obs(obs, float(reward), bool(terminated), bool(truncated), False)

    def close(self) -> None:
        """Closes the environment once."""
        if not self._closed:
            self._closed = True
            self.env.close()


class GymPreprocess(Preprocess):
    """Observation to sensors and action channels to a Gymnasium action (module tables)."""

    def __init__(self, world: GymWorld) -> None:
        self.obs_map = world.obs_map
        self.action_map = world.action_map
        self.sensor_names = (*world.obs_map.sensor_names, "episode_start")
        self.action_names = tuple(world.action_map.names)

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot and binned sensors, then `episode_start`."""
        return self.obs_map.sensors(obs["obs"], float(obs["episode_start"][0]))

    def command(self, action: np.ndarray) -> Arrays:
        """The strongest channel (per element) wins; none active gives the default."""
        return {"action": self.action_map.command(action)}


class GymReward(RewardCalc):
    """The raw reward mapped into [-1, 1] by the environment's `RewardScale`."""

    def __init__(self, scale: RewardScale) -> None:
        self.scale = scale

    def reward(self, obs: Arrays) -> float:
        """Mapped reward of the step that led to `obs`; 0 on an episode's first observation."""
        if obs["episode_start"][0] > 0.5:
            return 0.0  # no step led here: the scale's offset must not count
        return self.scale(float(obs["reward"][0]), bool(obs["terminated"][0] > 0.5))


# --- oracles ------------------------------------------------------------------------------------


def value_iteration_policy(
    table: dict[int, dict[int, list[tuple[float, int, float, bool]]]],
    scale: RewardScale,
    discount: float = ORACLE_DISCOUNT,
) -> np.ndarray:
    """The greedy policy of value iteration on a toy-text transition table under `scale`.

    Args:
        table: `env.unwrapped.P`: P[state][action] = [(prob, next_state, reward, terminated)].
        scale: The reward mapping the suite scores with.
        discount: Discount per step.

    Returns:
        The best action of every state (int64, one per state).
    """
    n_s = len(table)
    n_a = len(table[0])
    rows = [
        (s, a, p, s2, scale(r, t), t)
        for s in table
        for a in table[s]
        for p, s2, r, t in table[s][a]
    ]
    s_i, a_i, p, s2, r, t = (np.array(c) for c in zip(*rows, strict=True))
    cont = discount * (1.0 - t.astype(np.float64))
    v = np.zeros(n_s)
    q = np.zeros((n_s, n_a))
    for _ in range(ORACLE_ITERATIONS):
        q[:] = 0.0
        np.add.at(q, (s_i, a_i), p * (r + cont * v[s2]))
        new = q.max(axis=1)
        if np.max(np.abs(new - v)) < 1e-9:
            v = new
            break
        v = new
    return q.argmax(axis=1).astype(np.int64)


def _cartpole(obs: np.ndarray) -> int:
    """Push towards where the pole is falling, with a gentle pull back to the track's center."""
    x, x_dot, theta, theta_dot = obs
    return int(theta + 0.3 * theta_dot + 0.05 * x + 0.1 * x_dot > 0.0)


def _mountaincar(obs: np.ndarray) -> int:
    """Energy pumping: push the way the car already moves."""
    return 2 if obs[1] >= 0.0 else 0


def make_oracle(world: GymWorld, scale: RewardScale) -> Oracle | None:
    """The known-good policy of `world`'s environment, or None if there is none."""
    kind = defaults_for(world.env_id).oracle
    amap = world.action_map
    rule: Callable[[np.ndarray], int]
    if kind == "value_iteration":
        table = getattr(world.env.unwrapped, "P", None)
        if table is None:
            return None
        plan: list[np.ndarray] = []  # planned on first use: making the task stays cheap

        def rule(obs: np.ndarray) -> int:
            if not plan:
                plan.append(value_iteration_policy(table, scale))
            return int(plan[0][int(obs[0])])  # P's keys are the states' and actions' values

    elif kind == "cartpole":
        rule = _cartpole
    elif kind == "mountaincar":
        rule = _mountaincar
    else:
        return None

    def oracle(obs: Arrays) -> np.ndarray:
        return amap.channels_for(rule(obs["obs"]))

    return oracle


def make_gym_task(
    env_id: str,
    bins: int | Sequence[int] | None = None,
    reward_scale: RewardScale | None = None,
    **kwargs: Any,
) -> Task:
    """The task `gym:<env_id>`: world, preprocessing, reward and (where known) oracle.

    Args:
        env_id: Gymnasium id (with or without the `gym:` prefix).
        bins: Bins per Box observation element (default `DEFAULT_BINS`).
        reward_scale: Reward mapping (default: `KNOWN_ENVS`' entry, else the raw reward clipped).
        **kwargs: Passed to `gymnasium.make` (e.g. `is_slippery=False`).

    Raises:
        GymEnvNotFound: For an unknown id.
        UnmappableSpace: For a space with no mapping.
    """
    env_id = env_id.removeprefix(GYM_PREFIX)
    world = GymWorld(env_id, None if bins is None else {"bins": bins}, **kwargs)
    scale = reward_scale or defaults_for(env_id).reward
    return Task(
        f"{GYM_PREFIX}{env_id}",
        world,
        GymPreprocess(world),
        GymReward(scale),
        make_oracle(world, scale),
    )
