"""gym:<EnvId>: any Gymnasium environment as a BECCA world, preprocessing and reward calculator.

`make_gym_task("CartPole-v1")` (task id `gym:CartPole-v1`) wraps `gymnasium.make(env_id)` with
no rendering. A task id names what `gymnasium.make` is given (`task_id`):
`gym:minigrid:MiniGrid-Empty-5x5-v0` imports `minigrid` first, which registers its
environments, and `gym:FrozenLake-v1(is_slippery=False,map_name='8x8')` passes keyword
arguments, each a Python literal. The three parts follow the paper's split, so each runs as its
own process, and each makes its part from the same id:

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
| image Box            | 50: the retina's center-surround on/off channels (below)          |
| category Box         | per element, one-hot over its channel's categories (MiniGrid)     |
| Text (a part)        | none: dropped, with a log line naming it                          |
| Tuple, Dict          | the sensors of each part, in order                                |

An image Box is uint8, H x W or H x W x C with C = 1, 3 or 4, each side at least 10 pixels (a
smaller one is binned as numbers): a camera frame of any size (CarRacing's 96 x 96 x 3, an Atari
screen's 210 x 160 x 3) becomes the field of view the camera worlds use (`lattice.retina.
retina_sensors`): the mean of the colour channels, averaged into 10 x 10 blocks, then 5 x 5
center-surround cells, each an on and an off channel (`image.on_r_c`, `image.off_r_c`), 50
sensors whatever the frame's size. A category Box is one whose values are indices: MiniGrid's
symbolic view (`third_party.env_hints`), 7 x 7 cells of (object, colour, state), one-hot over
MiniGrid's 11 objects, 6 colours and 3 door states: 980 sensors named like
`image[3,6].object=wall`; its `direction` is Discrete(4), one-hot, and its `mission` (a
MissionSpace of strings) is dropped. A space whose values are strings (Text, MissionSpace)
alone is refused, as is a Dict or Tuple that keeps no sensor at all.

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
no-op where it has one (MountainCar: no push; MiniGrid: `done`, and its actions named by its
`Actions`), else `KNOWN_ENVS`' entry, else 0. Any other space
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
observation (no step led to it) has reward 0.

Oracles (used only to normalise benchmark scores; `oracles.py`, each with its measured level):

| environment                  | oracle                                                       |
|------------------------------|--------------------------------------------------------------|
| FrozenLake, Taxi, CliffWalking | value iteration on `env.unwrapped.P` under the mapped reward |
| Blackjack                    | the optimal strategy, by dynamic programming over the rules  |
| CartPole                     | a hand-written balance rule                                  |
| MountainCar(Continuous)      | energy pumping: push (full force) the way the car moves      |
| Acrobot                      | energy pumping: torque the way the elbow turns               |
| Pendulum                     | energy-based swing-up, then a PD balance near upright        |

Events (`becca bench suite`, `known.EVENTS`): FrozenLake `goals`, `holes`; Taxi `deliveries`,
`illegal_moves` (a pickup or drop-off refused, -10); CliffWalking `goals`, `falls` (into the
cliff, -100); CartPole `falls`; MountainCar and MountainCarContinuous `flags`; Acrobot `goals`;
Pendulum `upright` (a step that costs under 0.1, which only a pendulum within 18 degrees of
upright and slower than 1 rad/s does); Blackjack `wins`, `losses`, `draws`; any other environment `episodes` (ended or truncated).

An action space without a no-op (CartPole: no active channel draws a random push) says so in
the interface (`Interface.idle_action` is False), so an agent need not count "no action" as a
choice of its own.

Observation of the world: `obs` (the flattened raw observation, images left out), `reward` (raw
reward of the step into it), `terminated`, `truncated`, `episode_start` (each 0 or 1), and each
image part as its own uint8 array: `image` for a whole-space image, else its Dict key (MiniGrid's
symbolic `image` is numbers, in `obs`). Command: `action`.

Version history: v1, first version; v2, `MODULE:` ids, `gymnasium.make` arguments in the id,
Text parts dropped, image and category Boxes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from schemas.errors import BeccaError
from schemas.interface import Interface
from schemas.specs import ArraySpec

from ..base import Arrays, Preprocess, RewardCalc, State, Task, TaskSpec, World
from .known import EVENTS, RewardScale, defaults_for
from .oracles import make_oracle
from .spaces import RANDOM_ACTION, ActionMapping, ObsMapping
from .task_id import (
    GYM_PREFIX,
    GymDependencyMissing,
    GymId,
    check_env_id,
    import_module,
    parse_task,
)
from .third_party import env_hints, package_for_id

__all__ = [
    "GymArgsRefused",
    "GymPreprocess",
    "GymReward",
    "GymTaskSpec",
    "GymWorld",
    "check_gym_task",
    "gym_task_spec",
    "make_gym_task",
]


class GymArgsRefused(BeccaError, TypeError):
    """`gymnasium.make` refused the task's arguments; the message is Gymnasium's own."""


def _gym_id(env: str | GymId, kwargs: dict[str, Any]) -> GymId:
    """The id of `env` (a task id, with or without `gym:`, or a GymId) with `kwargs` added."""
    gid = env if isinstance(env, GymId) else parse_task(env)
    return gid.with_args(kwargs, "keyword arguments") if kwargs else gid


def check_gym_task(task: str) -> None:
    """Checks that `task`'s environment is registered once its module is imported; makes nothing.

    Raises:
        TaskNotFound: `GymEnvNotFound` or `GymModuleNotFound`, naming the closest match.
        GymDependencyMissing: The id's module is not installed.
        BadEnvArg: The id's arguments cannot be read.
    """
    check_env_id(parse_task(task))


class GymWorld(World):
    """A Gymnasium environment stepped in lockstep, its episodes reset inside the world."""

    family = "gym"

    def __init__(
        self, env: str | GymId, obs_mapping_args: dict[str, Any] | None = None, **kwargs: Any
    ) -> None:
        """Makes the environment (no rendering).

        Args:
            env: The task id (`gym:` optional, e.g. `CartPole-v1`, `minigrid:MiniGrid-Empty-5x5-v0`
                or `FrozenLake-v1(is_slippery=False)`), or its parsed `GymId`.
            obs_mapping_args: Overrides of `ObsMapping`'s `bins`, `bounds` and `names`.
            **kwargs: Further arguments of `gymnasium.make`.

        Raises:
            GymEnvNotFound: For an unknown id; `GymModuleNotFound` for an unknown module.
            GymDependencyMissing: The environment needs a package that is not installed.
            GymArgsRefused: `gymnasium.make` refused the arguments (its message).
            UnmappableSpace: For an observation or action space with no mapping.
        """
        gid = _gym_id(env, kwargs)
        check_env_id(gid)
        self.gid = gid
        self.env_id = gid.env_id
        self.family = f"{GYM_PREFIX}{gid.make_id}"
        self.env = _make(gid)
        self._closed = False
        try:
            d, hints = defaults_for(gid.env_id), env_hints(self.env)
            args: dict[str, Any] = {
                "bounds": d.obs_bounds,
                "names": d.obs_names,
                "categories": hints.categories,
                "channels": hints.channels,
            }
            args.update(obs_mapping_args or {})
            self.obs_map = ObsMapping(self.env.observation_space, **args)
            default = d.default_action if hints.default_action is None else hints.default_action
            names = hints.action_names or d.action_names
            self.action_map = ActionMapping(self.env.action_space, default, names)
        except BaseException:
            self.close()
            raise
        self.obs_spec, self.command_spec = _world_specs(self.obs_map, self.action_map)
        self._ended = False
        self._rng = np.random.default_rng()

    def _obs(
        self, obs: Any, reward: float, terminated: bool, truncated: bool, start: bool
    ) -> Arrays:
        return {
            **self.obs_map.arrays(obs),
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

    def state(self) -> State | None:
        """The bridge's and the environment's state, or None where it is not known.

        That is the bridge's episode flag and generator, the environment's `np_random`, its time
        limit's step count and the attributes `KNOWN_ENVS` names for it; an environment whose
        attributes are not known gives None (a restart then replays from the seed).
        """
        attrs = defaults_for(self.env_id).state_attrs
        if attrs is None:
            return None
        env = self.env.unwrapped
        return {
            "ended": self._ended,
            "rng": self._rng.bit_generator.state,
            "env_rng": env.np_random.bit_generator.state,
            "elapsed": [w._elapsed_steps for w in self._time_limits()],
            "env": {name: getattr(env, name) for name in attrs},
        }

    def load_state(self, state: State) -> None:
        """Puts the bridge and the environment (reset already) in the snapshot's state."""
        env = self.env.unwrapped
        self._ended = bool(state["ended"])
        self._rng.bit_generator.state = state["rng"]
        env.np_random.bit_generator.state = state["env_rng"]
        for wrapper, steps in zip(self._time_limits(), state["elapsed"], strict=True):
            wrapper._elapsed_steps = steps
        for name, value in state["env"].items():
            setattr(env, name, value)

    def _time_limits(self) -> list[Any]:
        """The `TimeLimit` wrappers around the environment (they count the episode's steps)."""
        import gymnasium
        from gymnasium.wrappers import TimeLimit

        out, env = [], self.env
        while isinstance(env, gymnasium.Wrapper):
            if isinstance(env, TimeLimit):
                out.append(env)
            env = env.env
        return out

    def close(self) -> None:
        """Closes the environment once."""
        if not self._closed:
            self._closed = True
            self.env.close()


def _make(gid: GymId) -> Any:
    """`gymnasium.make` of the id (no rendering), its errors told in the task's terms."""
    import gymnasium

    import_module(gid)
    try:
        return gymnasium.make(gid.env_id, **gid.make_kwargs())
    except gymnasium.error.DependencyNotInstalled as e:
        package = package_for_id(gid.env_id)
        hint = f"; {package.hint}" if package else ""
        raise GymDependencyMissing(
            f"Gymnasium environment {gid.env_id!r} needs an extra package: {e}{hint}"
        ) from None
    except (TypeError, ValueError, KeyError) as e:
        if not gid.kwargs:
            raise
        raise GymArgsRefused(
            f"task {gid.task}: gymnasium.make({gid.env_id!r}, "
            f"{', '.join(f'{k}={v!r}' for k, v in gid.kwargs)}) refused its arguments: "
            f"{type(e).__name__}: {e}"
        ) from None


class GymPreprocess(Preprocess):
    """Observation to sensors and action channels to a Gymnasium action (module tables).

    Args:
        obs_map: The mapping of the environment's observation space.
        action_map: The mapping of its action space.
    """

    def __init__(self, obs_map: ObsMapping, action_map: ActionMapping) -> None:
        self.obs_map = obs_map
        self.action_map = action_map
        self.sensor_names = (*obs_map.sensor_names, "episode_start")
        self.action_names = tuple(action_map.names)
        self.idle_action = action_map.idle_is_noop

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot and binned sensors, then `episode_start`."""
        return self.obs_map.sensors(obs, float(obs["episode_start"][0]))

    def command(self, action: np.ndarray) -> Arrays:
        """The strongest channel (per element) wins; none active gives the default."""
        return {"action": self.action_map.command(action)}


class GymReward(RewardCalc):
    """The raw reward mapped into [-1, 1] by the environment's `RewardScale`.

    Events: the environment family's (`known.EVENTS`), from the raw reward and the episode flags.
    """

    def __init__(self, scale: RewardScale, events: str = "episodes") -> None:
        self.scale = scale
        self.event_names, self._rule = EVENTS[events]

    def reward(self, obs: Arrays) -> float:
        """Mapped reward of the step that led to `obs`; 0 on an episode's first observation."""
        if obs["episode_start"][0] > 0.5:
            return 0.0  # no step led here: the scale's offset must not count
        return self.scale(float(obs["reward"][0]), bool(obs["terminated"][0] > 0.5))

    def events(self, obs: Arrays) -> tuple[bool, ...]:
        """The family's events in the step that led to `obs` (none on an episode's first)."""
        if obs["episode_start"][0] > 0.5:
            return (False,) * len(self.event_names)
        terminated, truncated = obs["terminated"][0] > 0.5, obs["truncated"][0] > 0.5
        return self._rule(float(obs["reward"][0]), bool(terminated), bool(truncated))


def _world_specs(obs_map: ObsMapping, action_map: ActionMapping) -> tuple[dict, dict]:
    """The observation and command specs of a `GymWorld` with these mappings."""
    obs = {
        "obs": ArraySpec("obs", (obs_map.size,), "float64"),
        "reward": ArraySpec("reward", (1,), "float64"),
        "terminated": ArraySpec("terminated", (1,), "float64"),
        "truncated": ArraySpec("truncated", (1,), "float64"),
        "episode_start": ArraySpec("episode_start", (1,), "float64"),
        **obs_map.images,
    }
    return obs, {"action": action_map.spec}


class GymTaskSpec(TaskSpec):
    """The declaration of a `gym:` task (`task_id`: `gym:[MODULE:]ENV_ID[(KEY=VALUE, ...)]`).

    Gymnasium declares an environment's spaces only on an instance, so the first part that
    needs them (the interface, the preprocessing) makes the environment, reads its spaces and
    closes it again, unless this task's world is made already, whose own mappings are used.
    The reward calculator needs no environment at all. The task's name is the id's canonical
    spelling (`GymId.task`), arguments included.

    Args:
        env: The task id (`gym:` optional) or its parsed `GymId`.
        bins: Bins per Box observation element (default `DEFAULT_BINS`).
        reward_scale: Reward mapping (default: `KNOWN_ENVS`' entry, else the raw reward clipped).
        **kwargs: Further arguments of `gymnasium.make` (e.g. `is_slippery=False`).

    Raises:
        GymEnvNotFound: For an unknown id; `GymModuleNotFound` for an unknown module.
        BadEnvArg: For arguments that are not keywords of Python literals.
    """

    def __init__(
        self,
        env: str | GymId,
        bins: int | Sequence[int] | None = None,
        reward_scale: RewardScale | None = None,
        **kwargs: Any,
    ) -> None:
        self.gid = _gym_id(env, kwargs)
        check_env_id(self.gid)
        self.env_id = self.gid.env_id
        self.scale = reward_scale or defaults_for(self.env_id).reward
        self._obs_args = None if bins is None else {"bins": bins}
        self._maps: tuple[ObsMapping, ActionMapping] | None = None
        super().__init__(
            self.gid.task,
            GymWorld,
            self._preprocess,
            lambda: GymReward(self.scale, defaults_for(self.env_id).events),
        )

    def make_world(self, **world_kwargs: Any) -> GymWorld:
        """Makes the environment (no rendering); its mappings serve the other parts."""
        world = GymWorld(self.gid, self._obs_args, **world_kwargs)
        if self._maps is None:
            self._maps = (world.obs_map, world.action_map)
        return world

    def mappings(self) -> tuple[ObsMapping, ActionMapping]:
        """The environment's observation and action mappings (its spaces read once)."""
        if self._maps is None:
            self.make_world().close()  # sets the mappings
        assert self._maps is not None
        return self._maps

    def _preprocess(self) -> GymPreprocess:
        return GymPreprocess(*self.mappings())

    def make_oracle(self, task: Task) -> Any:
        """The environment's known-good policy (it plans on the task's own environment)."""
        world = task.world
        assert isinstance(world, GymWorld)
        return make_oracle(self.env_id, world.env, world.action_map, self.scale)

    def observation_interface(self) -> Interface:
        """The environment's observation and command specs, from its spaces (no preprocessing)."""
        obs_spec, command_spec = _world_specs(*self.mappings())
        family = f"{GYM_PREFIX}{self.env_id}"
        return Interface(0, 0, obs_spec=obs_spec, command_spec=command_spec, family=family)

    def interface(self, preprocess: Preprocess | None = None) -> Interface:
        """The task's interface, from the environment's spaces."""
        obs_map, action_map = self.mappings()
        pre = preprocess or GymPreprocess(obs_map, action_map)
        obs_spec, command_spec = _world_specs(obs_map, action_map)
        return Interface(
            n_sensors=pre.n_sensors,
            n_actions=pre.n_actions,
            obs_spec=obs_spec,
            command_spec=command_spec,
            sensor_names=tuple(pre.sensor_names),
            action_names=tuple(pre.action_names),
            family=f"{GYM_PREFIX}{self.gid.make_id}",
            idle_action=pre.idle_action,
        )

    def __repr__(self) -> str:
        return f"GymTaskSpec({self.gid.task!r})"


def gym_task_spec(task: str | GymId, **kwargs: Any) -> GymTaskSpec:
    """The declaration of a `gym:` task (see `GymTaskSpec` for the arguments)."""
    return GymTaskSpec(task, **kwargs)


def make_gym_task(
    env: str | GymId,
    bins: int | Sequence[int] | None = None,
    reward_scale: RewardScale | None = None,
    **kwargs: Any,
) -> Task:
    """A `gym:` task: world, preprocessing, reward and (where known) oracle.

    The world is made at once, so a space with no mapping is refused here.

    Args:
        env: The task id, with or without the `gym:` prefix (e.g. `FrozenLake-v1`).
        bins: Bins per Box observation element (default `DEFAULT_BINS`).
        reward_scale: Reward mapping (default: `KNOWN_ENVS`' entry, else the raw reward clipped).
        **kwargs: Further arguments of `gymnasium.make` (e.g. `is_slippery=False`).

    Raises:
        GymEnvNotFound: For an unknown id.
        UnmappableSpace: For a space with no mapping.
    """
    task = gym_task_spec(env, bins=bins, reward_scale=reward_scale, **kwargs)()
    task.world  # noqa: B018 - made now: an unmappable space is an error here
    return task
