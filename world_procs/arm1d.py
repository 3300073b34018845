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

Version history: v1, first version (mujoco 4.0.1); v2, the bodies' poses (`body_xyz`,
`body_quat`) in the observation, for the recorder and Rerun.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from schemas.specs import ArraySpec

from .base import Arrays, Task, World
from .bodies import BodyPoses, body_specs
from .lattice import LatticePreprocess, LatticeReward, LatticeWorld, lattice_oracle, one_hot
from .mujoco_util import import_mujoco, load_model, physics_steps

__all__ = [
    "Arm1DPhysics",
    "Arm1DPreprocess",
    "Arm1DReward",
    "Arm1DRules",
    "Arm1DWorld",
    "make_task",
]

MODEL_FILE = "arm1d.xml"
"""The MJCF model under world_procs/models/."""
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
ACTUATOR = "shoulder"


class Arm1DRules(LatticeWorld):
    """The discrete rules the physical arm realises: a line of five cells, no jumps.

    Not a world to run: the oracle plans on it (`lattice_oracle`), and the physical world uses
    its `move` for the servo target.
    """

    family = "arm1d"
    SHAPE = (N_POSITIONS,)
    WRAP = False
    JUMP_PROBABILITY = 0.0


class Arm1DPhysics:
    """The arm's MuJoCo model and data, with named accessors for the one joint and its servo."""

    def __init__(self) -> None:
        self.mujoco = import_mujoco()
        self.model = load_model(MODEL_FILE)
        self.data = self.mujoco.MjData(self.model)
        self._bodies = BodyPoses(self.model, BODIES)
        joint = self.model.joint(JOINT)
        self._qpos = int(joint.qposadr[0])
        self._qvel = int(joint.dofadr[0])
        self._act = int(self.model.actuator(ACTUATOR).id)

    def set_servo(self, kp: float, kv: float, torque_limit: float) -> None:
        """Sets the position servo's gains: force = kp (ctrl - angle) - kv velocity, clipped."""
        m = self.model
        m.actuator_gainprm[self._act, 0] = kp
        m.actuator_biasprm[self._act, 1:3] = (-kp, -kv)
        m.actuator_forcerange[self._act] = (-torque_limit, torque_limit)

    def body_poses(self) -> Arrays:
        """The world poses of `BODIES`, as `body_xyz` and `body_quat`."""
        return self._bodies.arrays(self.data)

    @property
    def timestep(self) -> float:
        """The physics step, s."""
        return float(self.model.opt.timestep)

    @property
    def angle(self) -> float:
        """Joint angle, rad."""
        return float(self.data.qpos[self._qpos])

    @property
    def velocity(self) -> float:
        """Joint angular velocity, rad/s."""
        return float(self.data.qvel[self._qvel])

    def reset(self, angle: float) -> None:
        """Puts the arm at rest at `angle`, with the servo holding it there."""
        self.mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos] = angle
        self.data.ctrl[self._act] = angle
        self.mujoco.mj_forward(self.model, self.data)

    def step(self, target_angle: float, n: int) -> None:
        """Commands the servo to `target_angle` and advances `n` physics steps."""
        self.data.ctrl[self._act] = target_angle
        self.mujoco.mj_step(self.model, self.data, nstep=n)


def nearest_position(angle: float) -> int:
    """The discrete position whose angle is nearest to `angle`."""
    return int(np.argmin(np.abs(POSITION_ANGLES - angle)))


class Arm1DWorld(World):
    """The physical arm: a servo target on the discrete positions, moved by `Arm1DRules`."""

    family = "arm1d"
    obs_spec: ClassVar[dict[str, ArraySpec]] = {
        "position": ArraySpec("position", (1,), "int64"),
        "target": ArraySpec("target", (1,), "int64"),
        "angle": ArraySpec("angle", (1,), "float64"),
        "velocity": ArraySpec("velocity", (1,), "float64"),
        "effort": ArraySpec("effort", (1,), "float64"),
        **body_specs(BODIES),
    }
    command_spec: ClassVar[dict[str, ArraySpec]] = {
        "step": ArraySpec("step", (1,), "int64"),
        "effort": ArraySpec("effort", (1,), "float64"),
    }

    def __init__(
        self,
        control_timestep: float = CONTROL_TIMESTEP,
        kp: float = KP,
        kv: float = KV,
        torque_limit: float = TORQUE_LIMIT,
    ) -> None:
        """Loads the model and checks the step ratio.

        Args:
            control_timestep: Simulated seconds per agent step, a multiple of the physics step.
            kp: Servo stiffness, N m/rad.
            kv: Servo damping, N m s/rad.
            torque_limit: Most servo torque, N m.
        """
        self.physics: Arm1DPhysics | None = Arm1DPhysics()
        self.physics.set_servo(kp, kv, torque_limit)
        self.n_physics_steps = physics_steps(control_timestep, self.physics.timestep)
        self.control_timestep = control_timestep
        self.rules = Arm1DRules()
        self._rng = np.random.default_rng()
        self._target = 0

    def _live(self) -> Arm1DPhysics:
        if self.physics is None:
            raise RuntimeError("Arm1DWorld is closed; make a new one")
        return self.physics

    def _obs(self, effort: float) -> Arrays:
        p = self._live()
        return {
            "position": np.array([nearest_position(p.angle)], dtype=np.int64),
            "target": np.array([self._target], dtype=np.int64),
            "angle": np.array([p.angle]),
            "velocity": np.array([p.velocity]),
            "effort": np.array([effort]),
            **p.body_poses(),
        }

    def reset(self, *, seed: int | None = None) -> Arrays:
        """Puts the arm at rest at a position drawn from the seed."""
        self._rng = np.random.default_rng(seed)
        self._target = int(self._rng.integers(N_POSITIONS))
        self._live().reset(float(POSITION_ANGLES[self._target]))
        return self._obs(0.0)

    def step(self, command: Arrays) -> Arrays:
        """Moves the servo target by the commanded step and lets the arm follow."""
        self._target = int(self.rules.move(np.array([self._target]), command["step"])[0])
        self._live().step(float(POSITION_ANGLES[self._target]), self.n_physics_steps)
        return self._obs(float(command["effort"][0]))

    def close(self) -> None:
        """Drops the model and data (idempotent)."""
        self.physics = None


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


def make_task(**world_kwargs: Any) -> Task:
    """The arm1d task: the MuJoCo arm, its sensors and reward, and its oracle."""
    pre, calc = Arm1DPreprocess(), Arm1DReward()
    oracle = lattice_oracle(Arm1DRules(), pre, calc)
    return Task("arm1d", Arm1DWorld(**world_kwargs), pre, calc, oracle)
