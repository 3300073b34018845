"""quad3d: a MuJoCo quadcopter flown between the cells of a 3D grid (the MAVLink world's twin).

Rules: those of `world_procs.vehicle.quad_grid` (shared with the MAVLink world): a 3x3x2 grid of cells
1 m apart, six actions move the commanded cell by one along +-x, +-y, +-z (several add up;
edges stop moves), the agent sees the cell the quad is in (one-hot per axis, binned from its
true position), reward +1 in cell (2, 2, 1) minus 0.01 per unit of move asked for. Each agent
step the world-side cascaded controller (position P -> velocity PI -> attitude and collective
thrust -> body rates, then a mixer to the four rotor thrusts) flies the quad towards the
commanded cell's centre for `control_timestep` seconds (default 1 s, 100 physics steps of
10 ms; a one-cell move in every axis at once ends within about 0.1 m of the cell's centre). Deterministic
from the seed: the quad starts hovering at the centre of a cell drawn from it, a small
horizontal gust force, drawn from it each agent step, pushes it about, and with
`RELOCATE_PROBABILITY` (0.05) per step, after the move, it is put hovering at the centre of
another drawn cell, its commanded cell too, so that a training run covers every cell, (0, 0, 0),
where a real vehicle takes off into, among them. No camera.

Frames: z-up ENU (MuJoCo's); the MAVLink world converts its NED positions with
`quad_grid.ned_to_enu` at its boundary, so both worlds' observations mean the same.

| observation | meaning                                          | range         |
|-------------|--------------------------------------------------|---------------|
| position    | cell the quad is in (x, y, z), from its position | 0..2, 0..2, 0..1 |
| target      | the controller's commanded cell                  | same          |
| xyz         | true position, ENU, m                            | finite        |
| velocity    | linear velocity, ENU, m/s                        | finite        |
| attitude    | orientation quaternion (w, x, y, z)              | [-1, 1]       |
| effort      | total move the last command asked for            | [0, 6]        |
| body_xyz    | `BODIES` positions (n, 3), world frame, m        | finite        |
| body_quat   | `BODIES` orientations (n, 4), w, x, y, z         | [-1, 1]       |

Sensors, actions and reward: see `world_procs.vehicle.quad_grid` (8 sensors, 6 actions).

Episodes never end. Oracle: value iteration over the grid's rules, the relocations planned
as the lattice worlds' jumps (`quad_grid.grid_oracle`).
Events (`becca bench suite`): `rewarded_cell` (a step in cell (2, 2, 1)).

Version history: v1, first version (mujoco 4.0.1); v2, the bodies' poses (`body_xyz`,
`body_quat`) in the observation, for the recorder and Rerun; v3, random relocations
(`RELOCATE_PROBABILITY`): an agent trained on v2 learned the way to the rewarded cell only from
its seed's start cell, and held a real vehicle where it took off.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from schemas.specs import ArraySpec

from ..base import Arrays, State, Task, TaskSpec
from ..lattice.base import TabularOracle, step_command_spec
from ..mujoco.physics import MujocoPhysics
from ..mujoco.servo_world import ServoCellWorld, observation_spec
from .quad_grid import (
    FAMILY,
    QuadGridPreprocess,
    QuadGridReward,
    QuadGridRules,
    cell_to_position,
    grid_oracle,
    position_to_cell,
)

__all__ = ["CascadedPid", "Quad3DPhysics", "Quad3DWorld", "make_task"]

MODEL_FILE = "quad3d.xml"
"""The MJCF model under world_procs/mujoco/models/."""
BODY = "quad"
BODIES = (BODY,)
"""The vehicle's one body, whose pose goes in the observation."""
JOINT = "root"
ROTORS = ("rotor_fl", "rotor_fr", "rotor_rl", "rotor_rr")
"""Rotor actuators (and their sites), in the order of the mixer's columns."""
CONTROL_TIMESTEP = 1.0
"""Simulated seconds per agent step: a 1 m move at up to 7 m/s^2 ends within about 0.1 m of
the cell's centre by then (0.75 s leaves moves short of their cell and tempts harder gains)."""
RELOCATE_PROBABILITY = 0.05
"""Chance per agent step that the quad is put hovering at the centre of a cell drawn from the
seed (its commanded cell too): about 150 relocations in a 3,000-step training, some 8 into each
cell, so an agent learns the way to the rewarded cell from every cell, not only from where its
seed started it. Trained 3,000 steps (seeds 0-4), then flown 30 steps from (0, 0, 0) with no
relocations: with none, seeds 0 and 3 never reached the rewarded cell (mean reward -0.008),
seeds 1, 2 and 4 reached it after wandering (+0.664, +0.631, +0.228); with 0.02, 0.05 or 0.1
every seed flew a shortest way there (+0.80 to +0.83; a fresh agent -0.009). 0.05 leaves a
margin over 0.02's 60 relocations. Measured again with 0 and 0.05 after the agent's discretiser,
Q(lambda) reaction and arbiter: the same numbers (deliberation acts alone through these 3,000
steps); on ArduCopter and PX4 SITL (`tests/mavlink/test_sitl_runs.py`) +0.72 to +0.83 against a
fresh agent's -0.009 to +0.158 (see the README)."""
GUST_FORCE_STD = 0.1
"""Standard deviation of the horizontal gust force drawn each agent step, N (1% of the weight):
enough that the controller must correct, far too little to push the quad out of a cell."""

# Controller gains (per unit mass or inertia, so they read as rates).
KP_POSITION = 2.5
"""Position loop: desired velocity per metre of error, 1/s."""
BRAKING_ACCEL = 3.0
"""Deceleration the position loop plans to brake at, m/s^2 (below MAX_TILT_ACCEL, for margin)."""
SQRT_LINEAR_ERROR = BRAKING_ACCEL / KP_POSITION**2
"""Position error below which the position loop is linear, m (where sqrt_controller's pieces meet)."""
MAX_SPEED = 2.5
"""Largest desired speed per axis, m/s."""
KP_VELOCITY = 7.0
"""Velocity loop: desired acceleration per m/s of error, 1/s (with KP_POSITION: about 4.2
rad/s, damping ratio about 0.8)."""
KI_VELOCITY = 2.0
"""Velocity loop integral gain, 1/s^2: trims out drag and gusts."""
MAX_INTEGRAL = 1.0
"""Largest integrated velocity error per axis, m/s (anti-windup)."""
MAX_TILT_ACCEL = 7.0
"""Largest horizontal acceleration asked for, m/s^2 (a tilt of about 35 degrees)."""
KP_ATTITUDE = 600.0
"""Attitude loop: angular acceleration per radian of tilt error, 1/s^2 (about 24 rad/s)."""
KD_ATTITUDE = 40.0
"""Attitude loop: angular acceleration per rad/s of body rate, 1/s (damping ratio about 0.8)."""
KP_YAW = 100.0
"""Yaw loop: angular acceleration per radian of heading error, 1/s^2 (heading held at 0)."""
KD_YAW = 20.0
"""Yaw loop: angular acceleration per rad/s of yaw rate, 1/s."""


class Quad3DPhysics(MujocoPhysics):
    """The quad's MuJoCo model and data, with named accessors for its state and rotors."""

    def __init__(self) -> None:
        super().__init__(MODEL_FILE, BODIES)
        m = self.model
        body = m.body(BODY)
        self._body = int(body.id)
        joint = m.joint(JOINT)
        self._qpos = int(joint.qposadr[0])
        self._qvel = int(joint.dofadr[0])
        ids = [int(m.actuator(r).id) for r in ROTORS]
        if ids != list(range(ids[0], ids[0] + len(ids))):
            raise ValueError(
                f"{MODEL_FILE}: rotor actuators {ROTORS} must be consecutive, ids={ids}"
            )
        self._rotors = slice(ids[0], ids[0] + len(ids))
        """The rotors' slice of `data.ctrl` (a slice assigns faster than an index list)."""
        self.mass = float(body.subtreemass[0])
        self.gravity = -float(m.opt.gravity[2])
        rot = np.zeros(9)
        self.mujoco.mju_quat2Mat(rot, body.iquat)
        rot = rot.reshape(3, 3)
        self.inertia = np.diag(rot @ np.diag(body.inertia) @ rot.T).copy()
        """Body-frame moments of inertia about x, y, z, kg m^2."""
        self.max_thrust = m.actuator_ctrlrange[self._rotors, 1].copy()
        # Mixer: (collective thrust, body torques x, y, z) of each rotor's unit thrust.
        com = body.ipos
        columns = []
        for name, a in zip(ROTORS, ids, strict=True):
            x, y, _ = m.site(name).pos - com
            columns.append((1.0, y, -x, float(m.actuator_gear[a, 5])))
        self.mix = np.array(columns).T
        """Maps the four rotor thrusts to (thrust, torque x, y, z) in the body frame."""
        self.unmix = np.linalg.inv(self.mix)

    @property
    def position(self) -> np.ndarray:
        """Body origin in the world frame (ENU), m."""
        return self.data.qpos[self._qpos : self._qpos + 3].copy()

    @property
    def quaternion(self) -> np.ndarray:
        """Orientation (w, x, y, z), body to world."""
        return self.data.qpos[self._qpos + 3 : self._qpos + 7].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Linear velocity in the world frame, m/s."""
        return self.data.qvel[self._qvel : self._qvel + 3].copy()

    def state(self) -> tuple[list[float], list[float]]:
        """(qpos, qvel) of the free joint as lists of floats: the controller's fast read."""
        qpos = self.data.qpos[self._qpos : self._qpos + 7].tolist()
        qvel = self.data.qvel[self._qvel : self._qvel + 6].tolist()
        return qpos, qvel

    def set_rotors(self, thrusts: list[float]) -> None:
        """Commands each rotor's thrust, N (clipped by MuJoCo to the rotors' ctrlrange)."""
        self.data.ctrl[self._rotors] = thrusts

    def set_gust(self, force: np.ndarray) -> None:
        """An external force on the body's centre of mass in the world frame, N."""
        self.data.xfrc_applied[self._body, :3] = force

    def reset(self, position: np.ndarray) -> None:
        """Puts the quad level and at rest at `position`, rotors at hover thrust."""
        self.mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos : self._qpos + 3] = position
        self.data.qpos[self._qpos + 3 : self._qpos + 7] = (1.0, 0.0, 0.0, 0.0)
        self.set_rotors([self.mass * self.gravity / len(ROTORS)] * len(ROTORS))
        self.mujoco.mj_forward(self.model, self.data)

    def step(self) -> None:
        """Advances one physics step."""
        self.mujoco.mj_step(self.model, self.data)


def sqrt_controller(error: float) -> float:
    """Desired speed towards a position error: linear near the goal, then the square root of it.

    Beyond `SQRT_LINEAR_ERROR` it asks only for the speed it can brake from at
    `BRAKING_ACCEL` (ArduPilot's position controller does the same), so long moves do not
    overshoot; the two pieces meet with the same value and slope.
    """
    size = abs(error)
    if size <= SQRT_LINEAR_ERROR:
        return KP_POSITION * error
    return math.copysign(math.sqrt(2 * BRAKING_ACCEL * (size - SQRT_LINEAR_ERROR / 2)), error)


class CascadedPid:
    """Position P -> velocity PI -> attitude and thrust -> body rates, then the rotor mixer.

    Plain-float arithmetic: it runs every physics step, where small numpy calls would cost
    more than the physics itself.
    """

    def __init__(self, physics: Quad3DPhysics) -> None:
        self.physics = physics
        self.dt = physics.timestep
        self.integral = [0.0, 0.0, 0.0]
        self._unmix = physics.unmix.tolist()
        self._inertia = physics.inertia.tolist()
        self._max_thrust = physics.max_thrust.tolist()

    def reset(self) -> None:
        """Forgets the velocity loop's integral."""
        self.integral = [0.0, 0.0, 0.0]

    def rotor_thrusts(self, target: list[float]) -> list[float]:
        """The four rotor thrusts that fly towards `target` (ENU, m), from the current state."""
        p = self.physics
        (px, py, pz, qw, qx, qy, qz), (vx, vy, vz, wx, wy, wz) = p.state()
        # Position P -> desired velocity; velocity PI -> desired acceleration.
        acc = []
        for axis, (err, v) in enumerate(
            ((target[0] - px, vx), (target[1] - py, vy), (target[2] - pz, vz))
        ):
            v_des = max(-MAX_SPEED, min(MAX_SPEED, sqrt_controller(err)))
            ev = v_des - v
            i = max(-MAX_INTEGRAL, min(MAX_INTEGRAL, self.integral[axis] + ev * self.dt))
            self.integral[axis] = i
            acc.append(KP_VELOCITY * ev + KI_VELOCITY * i)
        ax, ay, az = acc
        horizontal = math.hypot(ax, ay)
        if horizontal > MAX_TILT_ACCEL:
            ax, ay = ax * MAX_TILT_ACCEL / horizontal, ay * MAX_TILT_ACCEL / horizontal
        fx, fy, fz = ax * p.mass, ay * p.mass, max(0.1 * p.gravity, az + p.gravity) * p.mass
        # Body axes (columns of the rotation matrix) from the quaternion.
        b1 = (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy))
        b2 = (2 * (qx * qy - qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz + qw * qx))
        b3 = (2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx * qx + qy * qy))
        thrust = fx * b3[0] + fy * b3[1] + fz * b3[2]
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        dx, dy, dz = fx / norm, fy / norm, fz / norm  # desired body z axis
        # Tilt error: the rotation taking b3 to the desired axis, in the body frame.
        ex, ey, ez = b3[1] * dz - b3[2] * dy, b3[2] * dx - b3[0] * dz, b3[0] * dy - b3[1] * dx
        e1 = b1[0] * ex + b1[1] * ey + b1[2] * ez
        e2 = b2[0] * ex + b2[1] * ey + b2[2] * ez
        yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        ix, iy, iz = self._inertia
        u = (
            thrust,
            ix * (KP_ATTITUDE * e1 - KD_ATTITUDE * wx),
            iy * (KP_ATTITUDE * e2 - KD_ATTITUDE * wy),
            iz * (-KP_YAW * yaw - KD_YAW * wz),
        )
        return self._mix(u)

    def _mix(self, u: tuple[float, float, float, float]) -> list[float]:
        """Rotor thrusts for (thrust, torques), keeping the torques' proportions at saturation.

        The collective share is clipped to what the rotors can give; the torque shares are
        then scaled down together until every rotor lies within [0, max thrust], so a large
        tilt error never costs the controller its authority (no flips from clipped rotors).
        """
        base = [r[0] * u[0] for r in self._unmix]
        base = [max(0.0, min(f_max, b)) for b, f_max in zip(base, self._max_thrust, strict=True)]
        delta = [r[1] * u[1] + r[2] * u[2] + r[3] * u[3] for r in self._unmix]
        scale = 1.0
        for b, d, f_max in zip(base, delta, self._max_thrust, strict=True):
            if b + d > f_max:
                scale = min(scale, (f_max - b) / d)
            elif b + d < 0.0:
                scale = min(scale, -b / d)
        return [b + scale * d for b, d in zip(base, delta, strict=True)]


class Quad3DWorld(ServoCellWorld[Quad3DPhysics]):
    """The flying quad: a commanded cell moved by `QuadGridRules`, flown to by `CascadedPid`."""

    family = FAMILY
    obs_spec: ClassVar[dict[str, ArraySpec]] = observation_spec(
        3,
        {
            "xyz": ArraySpec("xyz", (3,), "float64"),
            "velocity": ArraySpec("velocity", (3,), "float64"),
            "attitude": ArraySpec("attitude", (4,), "float64"),
        },
        BODIES,
    )
    command_spec: ClassVar[dict[str, ArraySpec]] = step_command_spec(3)

    def __init__(
        self,
        control_timestep: float = CONTROL_TIMESTEP,
        gust_force_std: float = GUST_FORCE_STD,
        relocate_probability: float = RELOCATE_PROBABILITY,
    ) -> None:
        """Loads the model and checks the step ratio.

        Args:
            control_timestep: Simulated seconds per agent step, a multiple of the physics step.
            gust_force_std: Standard deviation of the per-step horizontal gust, N (0: calm).
            relocate_probability: Chance per step of a relocation to a drawn cell (0: none).
        """
        if gust_force_std < 0:
            raise ValueError(f"gust_force_std must be >= 0, got {gust_force_std}")
        physics = Quad3DPhysics()
        super().__init__(physics, QuadGridRules(), control_timestep, relocate_probability)
        self.controller = CascadedPid(physics)
        self.gust_force_std = gust_force_std

    def state(self) -> State:
        """The servo world's state and the velocity loop's integral."""
        return {**super().state(), "integral": list(self.controller.integral)}

    def load_state(self, state: State) -> None:
        """Loads the servo world's state and the velocity loop's integral."""
        super().load_state(state)
        self.controller.integral = [float(v) for v in state["integral"]]

    def _place(self, physics: Quad3DPhysics, cell: np.ndarray) -> None:
        """Puts the quad hovering at the cell's centre, calm, the controller's integral cleared."""
        physics.reset(cell_to_position(cell))
        physics.set_gust(np.zeros(3))
        self.controller.reset()

    def _follow(self, physics: Quad3DPhysics, cell: np.ndarray) -> None:
        """Draws this step's gust, then flies towards the cell's centre with `CascadedPid`."""
        gust = self._rng.normal(0.0, 1.0, 2) * self.gust_force_std
        physics.set_gust(np.array([gust[0], gust[1], 0.0]))
        goal = cell_to_position(cell).tolist()
        for _ in range(self.n_physics_steps):
            physics.set_rotors(self.controller.rotor_thrusts(goal))
            physics.step()

    def _sense(self, physics: Quad3DPhysics) -> Arrays:
        xyz = physics.position
        return {
            "position": position_to_cell(xyz),
            "xyz": xyz,
            "velocity": physics.velocity,
            "attitude": physics.quaternion,
        }


def _oracle(task: Task) -> TabularOracle:
    """The grid's oracle, planning for the world's relocations."""
    world = task.world
    assert isinstance(world, Quad3DWorld)
    return grid_oracle(world.relocate_probability)


make_task = TaskSpec("quad3d", Quad3DWorld, QuadGridPreprocess, QuadGridReward, _oracle)
"""The quad3d task: the MuJoCo quad, the shared grid sensors and reward, and the oracle."""
