"""arm3d: a three-joint MuJoCo arm moving its hand between the 50 cells of a 3D grid (the WAM task).

Rules: the targets are the centres of a 5x5x2 grid of cells in front of the arm (0.1 m apart
along x and y, 0.2 m along z). Six actions move the commanded cell by one along +-x, +-y, +-z;
several active actions add up (the rounded sum per axis) and the target stops at the grid's
edges. Each agent step the world solves the inverse kinematics of the commanded cell's centre
(waist yaw, then a two-link shoulder-elbow solution, elbow up) and position servos on the three
joints move the arm there for `control_timestep` seconds of simulated time (default 0.3 s, 150
physics steps of 2 ms). The agent sees which cell the hand is in (the nearest cell centre to
the hand's true position), one-hot over the 50 cells; reward +1 in cell `REWARD_CELL`, minus
`ENERGY_COST` per unit of move asked for. Deterministic from the seed: the arm starts at rest
with its hand at the centre of a cell drawn from it. No camera in the loop (the model's `view`
camera only renders GIFs).

| observation | meaning                                             | range             |
|-------------|-----------------------------------------------------|-------------------|
| position    | cell the hand is in (x, y, z), nearest centre       | 0..4, 0..4, 0..1  |
| target      | the controller's commanded cell                     | same              |
| xyz         | hand position, world frame (z up), m                | finite            |
| attitude    | hand orientation quaternion (w, x, y, z)            | [-1, 1]           |
| joints      | waist, shoulder, elbow angles, rad                  | joint ranges      |
| velocity    | the joints' angular velocities, rad/s               | finite            |
| effort      | total move the last command asked for               | [0, 6]            |
| body_xyz    | `BODIES` positions (n, 3), world frame, m           | finite            |
| body_quat   | `BODIES` orientations (n, 4), w, x, y, z            | [-1, 1]           |

| sensor      | meaning                                                   | range  |
|-------------|-----------------------------------------------------------|--------|
| cell_i_j_k  | 1 when the hand is in cell (i, j, k), row-major over x, y, z | {0, 1} |

| action   | meaning                   |
|----------|---------------------------|
| +x, -x   | one cell forward / back   |
| +y, -y   | one cell left / right     |
| +z, -z   | one cell up / down        |

| reward                                                        | range   |
|---------------------------------------------------------------|---------|
| +1 in cell (3, 1, 1), minus 0.01 per unit of move asked for   | [-1, 1] |

Episodes never end. Oracle: value iteration over the grid's rules (`lattice.lattice_oracle` on
`Arm3DRules`).
Events (`becca bench suite`): `rewarded_cell` (a step with the hand in cell (3, 1, 1)).

Version history: v1, first version (mujoco 4.0.1); v2, the bodies' poses (`body_xyz`,
`body_quat`) in the observation, for the recorder and Rerun.
"""

from __future__ import annotations

import math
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
    "Arm3DPhysics",
    "Arm3DPreprocess",
    "Arm3DReward",
    "Arm3DRules",
    "Arm3DWorld",
    "cell_to_position",
    "inverse_kinematics",
    "make_task",
    "position_to_cell",
]

MODEL_FILE = "arm3d.xml"
"""The MJCF model under world_procs/mujoco/models/."""
BODIES = ("waist", "upper", "fore")
"""The arm's links, base to hand: their poses go in the observation."""
SHAPE = (5, 5, 2)
"""Cells along x, y and z: the WAM task's 50 states."""
N_CELLS = int(np.prod(SHAPE))
CELL_SIZE = np.array([0.1, 0.1, 0.2])
"""Distance between neighbouring cell centres along x, y, z, m: the hand's servo error is a
few millimetres, so 0.1 m leaves every cell unambiguous."""
ORIGIN = np.array([0.3, -0.2, 0.2])
"""Centre of cell (0, 0, 0), m: the whole grid lies within the arm's reach (0.3 to 0.74 m
from the shoulder, links of 0.4 m each)."""
SHOULDER = np.array([0.0, 0.0, 0.3])
"""The shoulder joint's position (on top of the base), m."""
UPPER_LENGTH = 0.4
"""Shoulder to elbow, m (the model's upper link)."""
FORE_LENGTH = 0.4
"""Elbow to hand, m (the model's forearm)."""
STEPS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.int64
)
"""Cell step of each action channel."""
ACTION_NAMES = ("+x", "-x", "+y", "-y", "+z", "-z")
REWARD_CELL = (3, 1, 1)
"""The cell that pays +1: off the grid's edges along x and y, so no wall leads to it."""
ENERGY_COST = 0.01
"""Reward lost per unit of move asked for (grid1d's cost: acting is not free)."""
CONTROL_TIMESTEP = 0.3
"""Simulated seconds per agent step: a one-cell move along all three axes at once settles
inside its cell in about 0.2 s."""
JOINTS = ("waist", "shoulder", "elbow")
"""Joints, and the position servos on them, in the order of `joints` and `velocity`."""
KP = 60.0
"""Servo stiffness, N m/rad: about 17 rad/s with the extended arm's 0.2 kg m^2."""
KV = 6.0
"""Servo damping, N m s/rad: near critical for KP and the extended arm."""
TORQUE_LIMIT = 10.0
"""Most servo torque, N m: gravity is compensated, so this only limits acceleration."""


def cell_to_position(cell: np.ndarray | tuple[int, ...]) -> np.ndarray:
    """The centre of a cell in the world frame, m."""
    return ORIGIN + CELL_SIZE * np.asarray(cell, dtype=np.float64)


def position_to_cell(xyz: np.ndarray) -> np.ndarray:
    """The cell whose centre is nearest to `xyz` (clipped to the grid)."""
    index = np.rint((np.asarray(xyz, dtype=np.float64) - ORIGIN) / CELL_SIZE)
    return np.clip(index, 0, np.array(SHAPE) - 1).astype(np.int64)


def inverse_kinematics(xyz: np.ndarray) -> np.ndarray:
    """Joint angles (waist, shoulder, elbow) that put the hand at `xyz`, elbow up.

    The waist turns the arm's plane towards the point; in that plane the shoulder and elbow
    form a two-link chain from the shoulder (law of cosines). Pitch angles are positive
    upwards; the elbow bends negative so the elbow sits above the line to the hand.

    Raises:
        ValueError: `xyz` is out of the arm's reach.
    """
    x, y, z = (float(v) for v in xyz)
    waist = math.atan2(y, x)
    reach, height = math.hypot(x, y), z - float(SHOULDER[2])
    d2 = reach * reach + height * height
    cos_elbow = (d2 - UPPER_LENGTH**2 - FORE_LENGTH**2) / (2 * UPPER_LENGTH * FORE_LENGTH)
    if not -1.0 <= cos_elbow <= 1.0:
        raise ValueError(f"arm3d: point {xyz} is out of reach ({math.sqrt(d2):.3f} m)")
    elbow = -math.acos(cos_elbow)
    shoulder = math.atan2(height, reach) - math.atan2(
        FORE_LENGTH * math.sin(elbow), UPPER_LENGTH + FORE_LENGTH * math.cos(elbow)
    )
    return np.array([waist, shoulder, elbow])


class Arm3DRules(LatticeWorld):
    """The discrete rules the physical arm realises: a 5x5x2 box of cells, no jumps.

    Not a world to run: the oracle plans on it, and the physical world uses its `move` for
    the commanded cell.
    """

    family = "arm3d"
    SHAPE = SHAPE
    WRAP = False
    JUMP_PROBABILITY = 0.0


class Arm3DPhysics(ServoPhysics):
    """The arm's MuJoCo model and data: its joints and servos, its hand and the goal marker."""

    def __init__(self) -> None:
        super().__init__(MODEL_FILE, BODIES, JOINTS)
        self._hand = int(self.model.site("hand").id)
        self._goal = int(self.model.site("goal").id)

    def place_goal(self, xyz: np.ndarray) -> None:
        """Moves the (visual only) goal marker to `xyz`."""
        self.model.site_pos[self._goal] = xyz

    @property
    def hand(self) -> np.ndarray:
        """The hand's position in the world frame, m."""
        return self.data.site_xpos[self._hand].copy()

    @property
    def hand_quaternion(self) -> np.ndarray:
        """The hand's orientation (w, x, y, z), hand to world."""
        quat = np.zeros(4)
        self.mujoco.mju_mat2Quat(quat, self.data.site_xmat[self._hand])
        return quat


class Arm3DWorld(JointServoWorld[Arm3DPhysics]):
    """The physical arm: a commanded cell moved by `Arm3DRules`, reached by IK and servos."""

    family = "arm3d"
    view_camera: ClassVar[str | None] = "view"
    """The camera `becca render` draws an episode from."""
    obs_spec: ClassVar[dict[str, ArraySpec]] = observation_spec(
        3,
        {
            "xyz": ArraySpec("xyz", (3,), "float64"),
            "attitude": ArraySpec("attitude", (4,), "float64"),
            "joints": ArraySpec("joints", (3,), "float64"),
            "velocity": ArraySpec("velocity", (3,), "float64"),
        },
        BODIES,
    )
    command_spec: ClassVar[dict[str, ArraySpec]] = step_command_spec(3)

    def __init__(
        self,
        control_timestep: float = CONTROL_TIMESTEP,
        kp: float = KP,
        kv: float = KV,
        torque_limit: float = TORQUE_LIMIT,
    ) -> None:
        """Loads the model, sets the servos and checks the step ratio (see `JointServoWorld`)."""
        super().__init__(Arm3DPhysics(), Arm3DRules(), control_timestep, kp, kv, torque_limit)
        self._live().place_goal(cell_to_position(REWARD_CELL))
        self._angles = {
            cell: inverse_kinematics(cell_to_position(cell)) for cell in np.ndindex(SHAPE)
        }
        """Joint angles of every cell's centre, solved once."""

    def _joint_angles(self, cell: np.ndarray) -> np.ndarray:
        """The inverse kinematics of the cell's centre (from the table)."""
        return self._angles[tuple(int(i) for i in cell)]

    def _sense(self, physics: Arm3DPhysics) -> Arrays:
        xyz = physics.hand
        return {
            "position": position_to_cell(xyz),
            "xyz": xyz,
            "attitude": physics.hand_quaternion,
            "joints": physics.joints,
            "velocity": physics.velocity,
        }


class Arm3DPreprocess(LatticePreprocess):
    """One-hot of the hand's cell over all 50 cells; actions summed into one step per axis."""

    STEPS = STEPS
    sensor_names = tuple(f"cell_{i}_{j}_{k}" for i, j, k in np.ndindex(SHAPE))
    action_names = ACTION_NAMES

    def sensors(self, obs: Arrays) -> np.ndarray:
        """One-hot of the cell the hand is in."""
        cell = tuple(int(i) for i in obs["position"])
        return one_hot(int(np.ravel_multi_index(cell, SHAPE)), N_CELLS)


class Arm3DReward(LatticeReward):
    """+1 in `REWARD_CELL`, minus the energy cost."""

    def __init__(self, energy_cost: float = ENERGY_COST) -> None:
        values = np.zeros(SHAPE)
        values[REWARD_CELL] = 1.0
        super().__init__(values, energy_cost)


def _oracle(task: Task) -> Oracle:
    """Value iteration over the 50 cells with the task's own sensors and reward."""
    assert isinstance(task.preprocess, LatticePreprocess)
    return lattice_oracle(Arm3DRules(), task.preprocess, task.reward)


make_task = TaskSpec("arm3d", Arm3DWorld, Arm3DPreprocess, Arm3DReward, _oracle)
"""The arm3d task: the MuJoCo arm, its one-hot cell sensors and reward, and its oracle."""
