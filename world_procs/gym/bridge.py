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

Events (`becca bench suite`, `known.EVENTS`): FrozenLake `goals`, `holes`; Taxi `deliveries`,
`illegal_moves` (a pickup or drop-off refused, -10); CliffWalking `goals`, `falls` (into the
cliff, -100); CartPole `falls`; MountainCar `flags`; any other environment `episodes` (ended or
truncated).

An action space without a no-op (CartPole: no active channel draws a random push) says so in
the interface (`Interface.idle_action` is False), so an agent need not count "no action" as a
choice of its own.

Observation of the world: `obs` (the flattened raw observation), `reward` (raw reward of the
step into it), `terminated`, `truncated`, `episode_start` (each 0 or 1). Command: `action`.

Version history: v1, first version.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from typing import Any

import numpy as np

from schemas.errors import BeccaError
from schemas.interface import Interface
from schemas.specs import ArraySpec

from ..base import Arrays, Preprocess, RewardCalc, State, Task, TaskNotFound, TaskSpec, World
from .known import EVENTS, RewardScale, defaults_for
from .oracles import make_oracle
from .spaces import RANDOM_ACTION, ActionMapping, ObsMapping

__all__ = [
    "GYM_PREFIX",
    "GymDependencyMissing",
    "GymEnvNotFound",
    "GymPreprocess",
    "GymReward",
    "GymTaskSpec",
    "GymWorld",
    "check_env_id",
    "gym_task_spec",
    "make_gym_task",
]

GYM_PREFIX = "gym:"
"""Task ids that start with this name a Gymnasium environment: `gym:<EnvId>`."""


class GymEnvNotFound(TaskNotFound):
    """No Gymnasium environment is registered under the requested id."""


class GymDependencyMissing(BeccaError, ImportError):
    """The Gymnasium environment needs a package that is not installed (box2d, mujoco...)."""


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
        self.obs_spec, self.command_spec = _world_specs(self.obs_map, self.action_map)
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
        return self.obs_map.sensors(obs["obs"], float(obs["episode_start"][0]))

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
    }
    return obs, {"action": action_map.spec}


class GymTaskSpec(TaskSpec):
    """The declaration of the task `gym:<env_id>`.

    Gymnasium declares an environment's spaces only on an instance, so the first part that
    needs them (the interface, the preprocessing) makes the environment, reads its spaces and
    closes it again, unless this task's world is made already, whose own mappings are used.
    The reward calculator needs no environment at all.

    Args:
        env_id: Gymnasium id, e.g. `CartPole-v1`.
        bins: Bins per Box observation element (default `DEFAULT_BINS`).
        reward_scale: Reward mapping (default: `KNOWN_ENVS`' entry, else the raw reward clipped).
        **kwargs: Passed to `gymnasium.make` (e.g. `is_slippery=False`).

    Raises:
        GymEnvNotFound: For an unknown id.
    """

    def __init__(
        self,
        env_id: str,
        bins: int | Sequence[int] | None = None,
        reward_scale: RewardScale | None = None,
        **kwargs: Any,
    ) -> None:
        check_env_id(env_id)
        self.env_id = env_id
        self.scale = reward_scale or defaults_for(env_id).reward
        self._obs_args = None if bins is None else {"bins": bins}
        self._kwargs = kwargs
        self._maps: tuple[ObsMapping, ActionMapping] | None = None
        super().__init__(
            f"{GYM_PREFIX}{env_id}",
            GymWorld,
            self._preprocess,
            lambda: GymReward(self.scale, defaults_for(self.env_id).events),
        )

    def make_world(self, **world_kwargs: Any) -> GymWorld:
        """Makes the environment (no rendering); its mappings serve the other parts."""
        world = GymWorld(self.env_id, self._obs_args, **self._kwargs, **world_kwargs)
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
            family=f"{GYM_PREFIX}{self.env_id}",
            idle_action=pre.idle_action,
        )

    def __repr__(self) -> str:
        return f"GymTaskSpec({self.env_id!r})"


def gym_task_spec(env_id: str, **kwargs: Any) -> GymTaskSpec:
    """The declaration of the task `gym:<env_id>` (see `GymTaskSpec` for the arguments)."""
    return GymTaskSpec(env_id.removeprefix(GYM_PREFIX), **kwargs)


def make_gym_task(
    env_id: str,
    bins: int | Sequence[int] | None = None,
    reward_scale: RewardScale | None = None,
    **kwargs: Any,
) -> Task:
    """The task `gym:<env_id>`: world, preprocessing, reward and (where known) oracle.

    The world is made at once, so a space with no mapping is refused here.

    Args:
        env_id: Gymnasium id (with or without the `gym:` prefix).
        bins: Bins per Box observation element (default `DEFAULT_BINS`).
        reward_scale: Reward mapping (default: `KNOWN_ENVS`' entry, else the raw reward clipped).
        **kwargs: Passed to `gymnasium.make` (e.g. `is_slippery=False`).

    Raises:
        GymEnvNotFound: For an unknown id.
        UnmappableSpace: For a space with no mapping.
    """
    task = gym_task_spec(env_id, bins=bins, reward_scale=reward_scale, **kwargs)()
    task.world  # noqa: B018 - made now: an unmappable space is an error here
    return task
