"""arm1d: a one-joint MuJoCo arm moved between five discrete joint positions (the CoroBot task).

Rules: the arm's shoulder (a hinge about the vertical axis, so gravity does not load it) has
five discrete target angles, evenly spaced from -1 to +1 rad. Four actions step the target by
+1, +2, -1 or -2 positions; several active actions add up (the rounded sum), and the target
stops at the ends (no wrap-around). A PD servo on the joint (gains `KP`, `KV`, torque limit
`TORQUE_LIMIT`) then moves the arm there physically for `control_timestep` seconds of simulated
time. The agent sees which discrete position the arm is nearest to; reward +1 at position
`REWARD_POSITION`, minus `ENERGY_COST` per unit of step asked for. Deterministic from the seed:
the arm starts at rest at a position drawn from it. No random jumps (a physical arm does not
teleport) and no camera.

| observation | meaning                                             | range        |
|-------------|-----------------------------------------------------|--------------|
| position    | nearest discrete position to the joint angle        | 0..4         |
| target      | the servo's commanded discrete position             | 0..4         |
| angle       | joint angle, rad                                    | [-1.3, 1.3]  |
| velocity    | joint angular velocity, rad/s                       | finite       |
| effort      | total step size the last command asked for          | [0, 6]       |
| body_xyz    | `BODIES` positions (n, 3), world frame, m           | finite       |
| body_quat   | `BODIES` orientations (n, 4), w, x, y, z            | [-1, 1]      |

| sensor      | meaning                                   | range  |
|-------------|-------------------------------------------|--------|
| position_i  | 1 when nearest to position i, i = 0..4    | {0, 1} |

| action  | meaning                       |
|---------|-------------------------------|
| step+1  | target one position up        |
| step+2  | target two positions up       |
| step-1  | target one position down      |
| step-2  | target two positions down     |

| reward                                                              | range   |
|---------------------------------------------------------------------|---------|
| +1 at position 3, minus 0.01 per unit of step asked for             | [-1, 1] |

Episodes never end. Oracle: value iteration over the discrete positions with the same rules
(`lattice.lattice_oracle` on `Arm1DRules`): step to position 3, then stay.
Events (`becca bench suite`): `rewarded_cell` (a step nearest position 3).

Version history: v1, first version (mujoco 4.0.1); v2, the bodies' poses (`body_xyz`,
`body_quat`) in the observation, for the recorder and Rerun.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from schemas.specs import ArraySpec

from ..base import Arrays, Oracle, Task, TaskSpec
from ..lattice.base import (
    LatticePreprocess,
    LatticeReward,
    LatticeWorld,
    lattice_oracle,
    one_hot,
    step_command_spec,
)
from .physics import ServoPhysics
from .servo_world import JointServoWorld, observation_spec

__all__ = [
    "Arm1DPhysics",
    "Arm1DPreprocess",
    "Arm1DReward",
    "Arm1DRules",
    "Arm1DWorld",
    "make_task",
]

MODEL_FILE = "arm1d.xml"
"""The MJCF model under world_procs/mujoco/models/."""
BODIES = ("link",)
"""The robot's one moving body (the link)."""
N_POSITIONS = 5
"""Discrete joint positions (the CoroBot task's handful of states)."""
POSITION_ANGLES = np.linspace(-1.0, 1.0, N_POSITIONS)
"""Joint angle of each discrete position, rad: 0.5 rad (about 29 degrees) apart."""
STEPS = np.array([[1], [2], [-1], [-2]], dtype=np.int64)
"""Position step of each action channel."""
ACTION_NAMES = ("step+1", "step+2", "step-1", "step-2")
REWARD_POSITION = 3
"""The position that pays +1."""
ENERGY_COST = 0.01
"""Reward lost per unit of step asked for (grid1d's cost: acting is not free)."""
CONTROL_TIMESTEP = 0.3
"""Simulated seconds per agent step: the servo settles a two-position move in about 0.25 s."""
KP = 20.0
"""Servo stiffness, N m/rad: about 25 rad/s natural frequency with the link's inertia."""
KV = 1.6
"""Servo damping, N m s/rad: about critical for KP and the link's 0.033 kg m^2."""
TORQUE_LIMIT = 2.0
"""Most servo torque, N m: a two-position move saturates it, so moves take physical time."""
JOINT = "shoulder"
"""The arm's one joint, and its servo."""


class Arm1DRules(LatticeWorld):
    """The discrete rules the physical arm realises: a line of five cells, no jumps.

    Not a world to run: the oracle plans on it (`lattice_oracle`), and the physical world uses
    its `move` for the servo target.
    """

    family = "arm1d"
    SHAPE = (N_POSITIONS,)
    WRAP = False
    JUMP_PROBABILITY = 0.0


class Arm1DPhysics(ServoPhysics):
    """The arm's MuJoCo model and data: the one joint (`joints`, `velocity`) and its servo."""

    def __init__(self) -> None:
        super().__init__(MODEL_FILE, BODIES, (JOINT,))

    @property
    def angle(self) -> float:
        """Joint angle, rad."""
        return float(self.joints[0])


def nearest_position(angle: float) -> int:
    """The discrete position whose angle is nearest to `angle`."""
    return int(np.argmin(np.abs(POSITION_ANGLES - angle)))


class Arm1DWorld(JointServoWorld[Arm1DPhysics]):
    """The physical arm: a servo target on the discrete positions, moved by `Arm1DRules`."""

    family = "arm1d"
    obs_spec: ClassVar[dict[str, ArraySpec]] = observation_spec(
        1,
        {
            "angle": ArraySpec("angle", (1,), "float64"),
            "velocity": ArraySpec("velocity", (1,), "float64"),
        },
        BODIES,
    )
    command_spec: ClassVar[dict[str, ArraySpec]] = step_command_spec(1)

    def __init__(
        self,
        control_timestep: float = CONTROL_TIMESTEP,
        kp: float = KP,
        kv: float = KV,
        torque_limit: float = TORQUE_LIMIT,
    ) -> None:
        """Loads the model, sets the servos and checks the step ratio (see `JointServoWorld`)."""
        super().__init__(Arm1DPhysics(), Arm1DRules(), control_timestep, kp, kv, torque_limit)

    def _joint_angles(self, cell: np.ndarray) -> np.ndarray:
        """The angle of the discrete position `cell`."""
        return POSITION_ANGLES[cell]

    def _sense(self, physics: Arm1DPhysics) -> Arrays:
        return {
            "position": np.array([nearest_position(physics.angle)], dtype=np.int64),
            "angle": physics.joints,
            "velocity": physics.velocity,
        }


class Arm1DPreprocess(LatticePreprocess):
    """One-hot nearest position; actions summed into one signed step."""

    STEPS = STEPS
    sensor_names = tuple(f"position_{i}" for i in range(N_POSITIONS))
    action_names = ACTION_NAMES

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot of the nearest discrete position."""
        return one_hot(int(obs["position"][0]), N_POSITIONS)


class Arm1DReward(LatticeReward):
    """+1 at `REWARD_POSITION`, minus the energy cost."""

    def __init__(self, energy_cost: float = ENERGY_COST) -> None:
        super().__init__(one_hot(REWARD_POSITION, N_POSITIONS), energy_cost)


def _oracle(task: Task) -> Oracle:
    """Value iteration over the discrete positions with the task's own sensors and reward."""
    assert isinstance(task.preprocess, LatticePreprocess)
    return lattice_oracle(Arm1DRules(), task.preprocess, task.reward)


make_task = TaskSpec("arm1d", Arm1DWorld, Arm1DPreprocess, Arm1DReward, _oracle)
"""The arm1d task: the MuJoCo arm, its sensors and reward, and its oracle."""
