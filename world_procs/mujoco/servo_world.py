"""The `World` every MuJoCo world is: a commanded cell on a lattice that a controller servos to.

Each agent step the world moves its commanded cell (`target`) by the commanded `step` with its
rules' `move`, then a world-side controller drives the robot towards that cell for
`control_timestep` seconds of simulated time. `reset` puts the robot at rest in a cell drawn
from the seed, and with `relocate_probability` per step a world puts it at rest in another
drawn cell (quad3d, so that training covers every cell its hardware twin may start from); the
RNG is the world's, for anything else it draws (quad3d's gusts). A world
module keeps what is its own: its physics and rules, how the robot is put in a cell and driven
to one (`_place`, `_follow`), and what it observes besides the cells and the effort
(`_sense`). The arms, whose controller is a position servo per joint, share `JointServoWorld`.
"""

from __future__ import annotations

import abc
from typing import ClassVar, Generic, TypeVar

import numpy as np

from schemas.scene import Scene
from schemas.specs import ArraySpec

from ..base import Arrays, State, World
from ..lattice.base import LatticeWorld
from .bodies import body_specs
from .physics import MujocoPhysics, ServoPhysics, physics_steps

__all__ = ["JointServoWorld", "ServoCellWorld", "observation_spec"]

P = TypeVar("P", bound=MujocoPhysics)
S = TypeVar("S", bound=ServoPhysics)


def observation_spec(
    ndim: int, state: dict[str, ArraySpec], bodies: tuple[str, ...]
) -> dict[str, ArraySpec]:
    """A servo-cell world's observation spec: the cells, the world's own `state`, effort, poses.

    Args:
        ndim: Axes of the lattice (`position` and `target` have one entry each).
        state: The world's own observation arrays, in order.
        bodies: The bodies whose poses are observed (`body_xyz`, `body_quat`).
    """
    return {
        "position": ArraySpec("position", (ndim,), "int64"),
        "target": ArraySpec("target", (ndim,), "int64"),
        **state,
        "effort": ArraySpec("effort", (1,), "float64"),
        **body_specs(bodies),
    }


class ServoCellWorld(World, Generic[P]):
    """A MuJoCo robot servoed to a commanded cell that the agent's steps move by the rules.

    Observations follow `obs_spec`: `position` (the cell the robot is in) and the world's own
    arrays from `_sense`, `target` (the commanded cell), `effort` (what the last command
    asked for) and the bodies' poses.

    Args:
        physics: The world's model and data.
        rules: The lattice whose `move` moves the commanded cell (and the oracle plans on).
        control_timestep: Simulated seconds per agent step, a multiple of the physics step.
        relocate_probability: Chance per step, after the move, that the robot is put at rest
            in a cell drawn uniformly (its commanded cell too); 0 draws nothing.

    Raises:
        ValueError: `control_timestep` is not a multiple of the physics step, or
            `relocate_probability` is not a probability.
    """

    obs_spec: ClassVar[dict[str, ArraySpec]]

    def __init__(
        self,
        physics: P,
        rules: LatticeWorld,
        control_timestep: float,
        relocate_probability: float = 0.0,
    ) -> None:
        if not 0.0 <= relocate_probability <= 1.0:
            raise ValueError(f"relocate_probability must lie in [0, 1], got {relocate_probability}")
        self.relocate_probability = relocate_probability
        self.physics: P | None = physics
        self.n_physics_steps = physics_steps(control_timestep, physics.timestep)
        self.control_timestep = control_timestep
        self.rules = rules
        self._rng = np.random.default_rng()
        self._target = np.zeros(len(rules.SHAPE), dtype=np.int64)

    @abc.abstractmethod
    def _place(self, physics: P, cell: np.ndarray) -> None:
        """Puts the robot at rest in `cell`."""

    @abc.abstractmethod
    def _follow(self, physics: P, cell: np.ndarray) -> None:
        """Drives the robot towards `cell` for one control step (`n_physics_steps`)."""

    @abc.abstractmethod
    def _sense(self, physics: P) -> Arrays:
        """The world's own observation arrays, `position` (the robot's cell) among them."""

    def _live(self) -> P:
        if self.physics is None:
            raise RuntimeError(f"{type(self).__name__} is closed; make a new one")
        return self.physics

    def _obs(self, effort: float) -> Arrays:
        p = self._live()
        obs = {
            **self._sense(p),
            "target": self._target.copy(),
            "effort": np.array([effort]),
            **p.body_poses(),
        }
        return {name: obs[name] for name in self.obs_spec}

    def reset(self, *, seed: int | None = None) -> Arrays:
        """Puts the robot at rest in a cell drawn from the seed (`_place`)."""
        self._rng = np.random.default_rng(seed)
        self._relocate(self._live())
        return self._obs(0.0)

    def step(self, command: Arrays) -> Arrays:
        """Moves the commanded cell, drives the robot towards it (`_follow`), maybe relocates it."""
        p = self._live()
        self._target = self.rules.move(self._target, command["step"])
        self._follow(p, self._target)
        if self.relocate_probability and self._rng.random() < self.relocate_probability:
            self._relocate(p)
        return self._obs(float(command["effort"][0]))

    def _relocate(self, physics: P) -> None:
        """Commands a cell drawn uniformly and puts the robot at rest in it."""
        self._target = self._rng.integers(self.rules.SHAPE).astype(np.int64)
        self._place(physics, self._target)

    def scene(self) -> Scene:
        """The robot's bodies, shapes, meshes and cameras, read from its model."""
        return self._live().scene()

    def state(self) -> State:
        """The commanded cell, the generator's state and MuJoCo's integration state."""
        return {
            "target": self._target.copy(),
            "rng": self._rng.bit_generator.state,
            "physics": self._live().integration_state(),
        }

    def load_state(self, state: State) -> None:
        """Puts the robot and the commanded cell where the snapshot has them."""
        self._target = np.array(state["target"], dtype=np.int64)
        self._rng.bit_generator.state = state["rng"]
        self._live().load_integration_state(state["physics"])

    def close(self) -> None:
        """Frees the physics' eye, if any, and drops the model and data (idempotent)."""
        if self.physics is not None:
            self.physics.close()
        self.physics = None


class JointServoWorld(ServoCellWorld[S]):
    """An arm whose cells are joint angles, held and reached by a position servo per joint.

    Args:
        physics: The arm's model and data.
        rules: The lattice whose `move` moves the commanded cell.
        control_timestep: Simulated seconds per agent step, a multiple of the physics step.
        kp: Servo stiffness, N m/rad.
        kv: Servo damping, N m s/rad.
        torque_limit: Most servo torque, N m.
    """

    def __init__(
        self,
        physics: S,
        rules: LatticeWorld,
        control_timestep: float,
        kp: float,
        kv: float,
        torque_limit: float,
    ) -> None:
        physics.set_servos(kp, kv, torque_limit)
        super().__init__(physics, rules, control_timestep)

    @abc.abstractmethod
    def _joint_angles(self, cell: np.ndarray) -> np.ndarray:
        """The joint angles that put the arm in `cell`, rad."""

    def _place(self, physics: S, cell: np.ndarray) -> None:
        """Puts the arm at rest at the cell's joint angles, the servos holding it there."""
        physics.reset(self._joint_angles(cell))

    def _follow(self, physics: S, cell: np.ndarray) -> None:
        """Commands the servos to the cell's joint angles for one control step."""
        physics.step(self._joint_angles(cell), self.n_physics_steps)
