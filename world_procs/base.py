"""The three parts of a task, each of which runs as its own process: world, preprocessing, reward.

The split follows the paper's figure 1: the world (embodiment and environment) emits raw
observations and applies commands; preprocessing turns observations into sensors in [0, 1] and
the agent's actions in [0, 1] into world commands; the reward calculator turns observations into
a reward in [-1, 1]. Observations and commands are dicts of named numpy arrays described by
`ArraySpec`s, so the transport can validate them without knowing the world.

A task module declares its parts in a `TaskSpec` (its id, its world's class, how to make the
preprocessing, the reward calculator and the oracle); `registry.make` gives a `Task` whose parts
are made on first use, and `TaskSpec.interface()` gives the run's interface without making the
world.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any, ClassVar, Literal

import numpy as np

from schemas.errors import BeccaError
from schemas.interface import Interface, agent_inputs
from schemas.scene import Scene
from schemas.specs import ArraySpec

__all__ = [
    "agent_inputs",
    "interface_of",
    "Arrays",
    "State",
    "Oracle",
    "World",
    "Preprocess",
    "RewardCalc",
    "Task",
    "TaskNotFound",
    "TaskSpec",
]

Arrays = dict[str, np.ndarray]
"""Named arrays: the payload of an observation or a command."""
State = dict[str, Any]
"""A world's changing state as plain values (see `World.state`)."""
_NO_BASIC = np.zeros(0)

Oracle = Callable[[Arrays], np.ndarray]
"""A policy that knows the task's rules: maps an observation (not sensors) to actions in [0, 1].

It sees the world's raw observation, so it runs only in-process; the suite uses its score as the
best achievable one when it normalises an agent's score."""


class World(abc.ABC):
    """A seedable world stepped in lockstep: `reset` gives obs(0), `step(command(k))` gives obs(k+1).

    Worlds here are continuing tasks (the paper's worlds never end an episode); a reset starts the
    world afresh from a seed. `close()` is idempotent and worlds work as context managers.
    """

    family: ClassVar[str]
    """The task family the world belongs to (recorded in checkpoints)."""
    obs_spec: ClassVar[dict[str, ArraySpec]]
    command_spec: ClassVar[dict[str, ArraySpec]]
    on_restart: ClassVar[Literal["resume", "reset"]] = "resume"
    """What a world process restarted mid-run does. resume: it loads its last snapshot (`state`)
    and replays the run's commands after it, or all of them from the seed, which rebuilds its
    state exactly (a deterministic simulation); reset: it starts afresh from the seed at the
    run's current step (a world whose state cannot be rebuilt)."""

    @abc.abstractmethod
    def reset(self, *, seed: int | None = None) -> Arrays:
        """Starts afresh; the same seed gives the same trajectory for the same commands."""

    @abc.abstractmethod
    def step(self, command: Arrays) -> Arrays:
        """Applies one command and returns the next observation."""

    def state(self) -> State | None:
        """Everything of the world that changes as it steps, its generators' states included.

        A world process snapshots it every few hundred steps, so that a restart loads the
        last snapshot and replays only the commands after it instead of every command since
        the seed. The values are plain (numbers, strings, bytes, lists, dicts, numpy arrays)
        and must be the world's whole changing state: `load_state(state())` on another world
        of the same task, reset with the same seed, continues exactly as this one (the
        conformance check, `world_procs.check`, steps both and compares).

        Returns:
            The state, or None for a world that cannot give it (the default): a restart then
            replays every command from the seed.
        """
        return None

    def load_state(self, state: State) -> None:
        """Puts the world, just reset with its run's seed, in `state`, one of its `state()`s."""
        raise NotImplementedError(f"{type(self).__name__} has no state() to load")

    def scene(self) -> Scene | None:
        """What a viewer draws of the world (bodies, shapes, meshes, cameras), or None (the default).

        The world process publishes it once when the run starts, so a log shows the robot
        without anyone building the world again; the observation's `body_xyz` and `body_quat`
        move its bodies (`schemas.scene`).
        """
        return None

    def close(self) -> None:  # noqa: B027 - most worlds hold nothing to release
        """Releases resources; safe to call more than once."""

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class Preprocess(abc.ABC):
    """Maps observations to sensors in [0, 1] and actions in [0, 1] to world commands."""

    sensor_names: ClassVar[tuple[str, ...]]
    action_names: ClassVar[tuple[str, ...]]
    basic_names: ClassVar[tuple[str, ...]] = ()
    """Names of the engineered basic features `basic()` returns (none by default)."""
    idle_action: ClassVar[bool] = True
    """Whether `command` of all-zero actions leaves the world alone (see `Interface`)."""

    @property
    def n_sensors(self) -> int:
        """Number of sensor channels the agent sees."""
        return len(self.sensor_names)

    @property
    def n_actions(self) -> int:
        """Number of action channels the agent drives."""
        return len(self.action_names)

    @abc.abstractmethod
    def sensors(self, obs: Arrays) -> np.ndarray:
        """Returns a float64 vector of `n_sensors` values in [0, 1]."""

    def basic(self, obs: Arrays) -> np.ndarray:
        """Basic features in [0, 1] engineered from the observation, one per `basic_names`."""
        return _NO_BASIC

    @abc.abstractmethod
    def command(self, action: np.ndarray) -> Arrays:
        """Turns an action vector of `n_actions` values in [0, 1] into a world command."""


class RewardCalc(abc.ABC):
    """Computes the task's reward in [-1, 1] from an observation, and counts its events.

    Events are what a person would count to tell whether the task is being done (FrozenLake's
    goals and holes, a grid's visits to its rewarded cell): `event_names` lists them, and
    `events(obs)` says which happened in the step that led to `obs`. Each task's datasheet
    defines its own; the suite reports them over the last quarter of a run.
    """

    event_names: tuple[str, ...] = ()
    """The task's events, in the order `events` gives them."""

    @abc.abstractmethod
    def reward(self, obs: Arrays) -> float:
        """Returns the reward for the observation."""

    def events(self, obs: Arrays) -> tuple[bool, ...]:
        """Which of `event_names` happened in the step that led to `obs` (none by default)."""
        return ()


class TaskNotFound(BeccaError, KeyError):
    """No task is registered under the requested id."""

    def __str__(self) -> str:
        return str(self.args[0])


def interface_of(world: type[World] | World, preprocess: Preprocess) -> Interface:
    """The interface of a world (its class or an instance) seen through `preprocess`."""
    return Interface(
        n_sensors=preprocess.n_sensors,
        n_actions=preprocess.n_actions,
        n_basic=len(preprocess.basic_names),
        obs_spec=dict(world.obs_spec),
        command_spec=dict(world.command_spec),
        sensor_names=tuple(preprocess.sensor_names),
        action_names=tuple(preprocess.action_names),
        family=world.family,
        idle_action=preprocess.idle_action,
    )


class Task:
    """One world with the preprocessing and reward calculator that define a task on it.

    A task made from its declaration (`TaskSpec`, as `registry.make` does) makes each part on
    first use, so a process makes only what it needs: the preprocessing and reward processes
    never load the world's MuJoCo model, and nothing is made twice. Parts given to the
    constructor are used as they are. `close()` (or `with task:`) closes the world if it was
    made.
    """

    def __init__(
        self,
        name: str,
        world: World,
        preprocess: Preprocess,
        reward: RewardCalc,
        oracle: Oracle | None = None,
    ) -> None:
        self.name = name
        self._spec: TaskSpec | None = None
        self._world_kwargs: dict[str, Any] = {}
        self._world: World | None = world
        self._preprocess: Preprocess | None = preprocess
        self._reward: RewardCalc | None = reward
        self._oracle: Oracle | None = oracle
        self._oracle_made = True

    @classmethod
    def declared(cls, spec: TaskSpec, **world_kwargs: Any) -> Task:
        """A task whose parts `spec` makes on first use; `world_kwargs` go to its world."""
        task = cls.__new__(cls)
        task.name = spec.name
        task._spec = spec
        task._world_kwargs = world_kwargs
        task._world = task._preprocess = task._reward = task._oracle = None
        task._oracle_made = False
        return task

    def _declaration(self) -> TaskSpec:
        assert self._spec is not None  # a task made from parts has them all
        return self._spec

    @property
    def world(self) -> World:
        """The world (made on first use)."""
        if self._world is None:
            self._world = self._declaration().make_world(**self._world_kwargs)
        return self._world

    @property
    def preprocess(self) -> Preprocess:
        """The preprocessing (made on first use; it never needs the world)."""
        if self._preprocess is None:
            self._preprocess = self._declaration().make_preprocess()
        return self._preprocess

    @property
    def reward(self) -> RewardCalc:
        """The reward calculator (made on first use; it never needs the world)."""
        if self._reward is None:
            self._reward = self._declaration().make_reward()
        return self._reward

    @property
    def oracle(self) -> Oracle | None:
        """Optional rule-knowing policy for this task (used only to normalise benchmark scores)."""
        if not self._oracle_made:
            self._oracle = self._declaration().make_oracle(self)
            self._oracle_made = True
        return self._oracle

    def interface(self) -> Interface:
        """The sizes and specs every message of a run on this task must match.

        Read from the world itself once it is made, else from the task's declaration, which
        builds nothing but the preprocessing.
        """
        if self._world is None and self._spec is not None:
            return self._spec.interface(self.preprocess)
        return interface_of(self.world, self.preprocess)

    def close(self) -> None:
        """Closes the world if it was made; idempotent."""
        if self._world is not None:
            self._world.close()

    def __enter__(self) -> Task:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class TaskSpec:
    """A task's declaration: its id, its world's class and how to make each part.

    Nothing is made until asked for: `interface()` reads the world class's declared specs and
    family (and makes only the preprocessing), and calling the spec gives a `Task` that makes
    its parts on first use. A task module assigns one to `make_task`, which the registry names
    as `"module:make_task"`.

    Args:
        name: The task id, as registered.
        world: The `World` subclass; called with the world's keyword arguments.
        preprocess: Makes the preprocessing (a `Preprocess` subclass, or any function).
        reward: Makes the reward calculator.
        oracle: Makes the task's oracle from the task (which makes any part it asks for);
            None: the task has no oracle.
    """

    def __init__(
        self,
        name: str,
        world: type[World],
        preprocess: Callable[[], Preprocess],
        reward: Callable[[], RewardCalc],
        oracle: Callable[[Task], Oracle | None] | None = None,
    ) -> None:
        self.name = name
        self.world = world
        self.preprocess = preprocess
        self.reward = reward
        self.oracle = oracle

    def make_world(self, **world_kwargs: Any) -> World:
        """A new world."""
        return self.world(**world_kwargs)

    def make_preprocess(self) -> Preprocess:
        """A new preprocessing."""
        return self.preprocess()

    def make_reward(self) -> RewardCalc:
        """A new reward calculator."""
        return self.reward()

    def make_oracle(self, task: Task) -> Oracle | None:
        """The oracle of `task` (one of this spec's), or None if the task has none."""
        return None if self.oracle is None else self.oracle(task)

    def interface(self, preprocess: Preprocess | None = None) -> Interface:
        """The task's interface, from the world class's declaration; no world is made.

        Args:
            preprocess: The task's preprocessing, if one is made already.
        """
        return interface_of(self.world, preprocess or self.make_preprocess())

    def observation_interface(self) -> Interface:
        """What a process that reads only observations (the reward's) checks them against.

        The world class's declared specs and family, no sensors or actions: nothing is made,
        not even the preprocessing, which such a process never uses.
        """
        return Interface(
            n_sensors=0,
            n_actions=0,
            obs_spec=dict(self.world.obs_spec),
            command_spec=dict(self.world.command_spec),
            family=self.world.family,
        )

    def __call__(self, **world_kwargs: Any) -> Task:
        """A task of this spec whose parts are made on first use."""
        return Task.declared(self, **world_kwargs)

    def __repr__(self) -> str:
        return f"TaskSpec({self.name!r}, {self.world.__name__})"
