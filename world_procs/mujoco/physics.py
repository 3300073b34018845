"""What the MuJoCo worlds' `Physics` share: the model and data, the bodies' poses, the step ratio.

Each MuJoCo world keeps three parts apart (STYLE point 4, after dm_control): a `Physics` class
with named accessors over one `mujoco.MjModel`/`MjData` pair, the rules (a lattice of cells
from `world_procs.lattice.base`, which also give the oracle), and the `World` that composes them,
runs a world-side controller for `control_timestep` seconds per agent step and owns the RNG.
The models are MJCF files under `world_procs/mujoco/models/`, shipped as package data and
loaded by `model`. The camera worlds (handeye, visual_search) render through `camera` and turn
frames into sensors with `camera_sensors`.

Here live the parts of `Physics` every world repeats: `MujocoPhysics` (the model and data, the
bodies' poses, the physics step, the eye) and `ServoPhysics` (position servos on named hinge
joints, for the arms). The `World` part they share is `servo_world`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from schemas.scene import Scene

from ..base import Arrays
from .bodies import BodyPoses, scene_of
from .model import import_mujoco, load_model

if TYPE_CHECKING:  # imported only when an eye renders: the camera needs OpenGL
    from .camera import Camera

__all__ = ["MujocoPhysics", "ServoPhysics", "physics_steps"]

STEP_RATIO_TOLERANCE = 1e-9
"""How far control_timestep / timestep may be from an integer (float rounding of e.g. 0.1/0.002)."""


def physics_steps(control_timestep: float, timestep: float) -> int:
    """Physics steps per agent step; raises unless `control_timestep` is a multiple of `timestep`.

    Args:
        control_timestep: Simulated seconds per agent step.
        timestep: The model's physics step in seconds (`model.opt.timestep`).

    Raises:
        ValueError: `control_timestep` is not a positive integer multiple of `timestep`.
    """
    ratio = control_timestep / timestep
    n = round(ratio)
    if n < 1 or not math.isclose(ratio, n, rel_tol=0.0, abs_tol=STEP_RATIO_TOLERANCE * max(1, n)):
        raise ValueError(
            f"control_timestep must be a positive integer multiple of the physics timestep, "
            f"control_timestep={control_timestep}, timestep={timestep}, ratio={ratio:.6g}"
        )
    return n


class MujocoPhysics:
    """One MuJoCo model and its data, with the accessors every world's `Physics` has.

    A world's `Physics` adds named accessors for its own joints, sites and actuators. The eye's
    GL context is made on first `render`, so a process that only builds the task
    (preprocessing, reward) never touches OpenGL.

    Args:
        model_file: The MJCF model under `world_procs/mujoco/models/`.
        bodies: The bodies whose world poses go in the observation (`body_poses`).
        eye: The model's camera the agent sees through (`render`); None: no camera in the loop.
    """

    def __init__(self, model_file: str, bodies: tuple[str, ...], eye: str | None = None) -> None:
        self.mujoco = import_mujoco()
        self.model = load_model(model_file)
        self.data = self.mujoco.MjData(self.model)
        self._body_names = bodies
        self._bodies = BodyPoses(self.model, bodies)
        self._eye_name = eye
        self._eye: Camera | None = None

    def body_poses(self) -> Arrays:
        """The world poses of the bodies, as `body_xyz` and `body_quat`."""
        return self._bodies.arrays(self.data)

    def scene(self) -> Scene:
        """What a viewer draws of the model: the bodies' shapes and meshes, the cameras, the eye."""
        from .camera_sensors import FRAME

        return scene_of(self.model, self._body_names, self._eye_name, (FRAME, FRAME))

    def integration_state(self) -> np.ndarray:
        """MuJoCo's integration state (`mjSTATE_INTEGRATION`), as one float64 vector.

        It is all that the next steps depend on (time, positions, velocities, actuator
        activations, warm start, controls, applied forces, mocap poses), without the
        quantities derived from it.
        """
        spec = self.mujoco.mjtState.mjSTATE_INTEGRATION
        out = np.empty(self.mujoco.mj_stateSize(self.model, spec))
        self.mujoco.mj_getState(self.model, self.data, out, spec)
        return out

    def load_integration_state(self, state: np.ndarray) -> None:
        """Sets `integration_state()`'s values; the next `mj_step` derives the rest from them.

        Raises:
            ValueError: `state` is not of this model's integration state's size.
        """
        spec = self.mujoco.mjtState.mjSTATE_INTEGRATION
        size = self.mujoco.mj_stateSize(self.model, spec)
        state = np.ascontiguousarray(state, dtype=np.float64)
        if state.shape != (size,):
            raise ValueError(
                f"{type(self).__name__}: integration state of shape {state.shape}, the model's "
                f"has ({size},)"
            )
        self.mujoco.mj_setState(self.model, self.data, state, spec)

    @property
    def timestep(self) -> float:
        """The physics step, s."""
        return float(self.model.opt.timestep)

    def render(self) -> np.ndarray:
        """The eye's `FRAME` x `FRAME` RGB frame of the current state.

        Raises:
            ValueError: The physics has no eye.
        """
        if self._eye is None:
            if self._eye_name is None:
                raise ValueError(f"{type(self).__name__} has no eye to render from")
            from .camera import Camera
            from .camera_sensors import FRAME

            self._eye = Camera(self.model, self._eye_name, FRAME, FRAME)
        return self._eye.render(self.data)

    def close(self) -> None:
        """Frees the eye's GL context, if it made one (idempotent)."""
        if self._eye is not None:
            self._eye.close()
            self._eye = None


class ServoPhysics(MujocoPhysics):
    """A MuJoCo model whose hinge joints each carry a position servo: an actuator of its name.

    Args:
        model_file: The MJCF model under `world_procs/mujoco/models/`.
        bodies: The bodies whose world poses go in the observation (`body_poses`).
        joints: The servoed joints, in the order of `joints` and `velocity`.
        eye: The model's camera the agent sees through (`render`); None: no camera in the loop.
    """

    def __init__(
        self,
        model_file: str,
        bodies: tuple[str, ...],
        joints: tuple[str, ...],
        eye: str | None = None,
    ) -> None:
        super().__init__(model_file, bodies, eye)
        m = self.model
        self._qpos = [int(m.joint(j).qposadr[0]) for j in joints]
        self._qvel = [int(m.joint(j).dofadr[0]) for j in joints]
        self._act = [int(m.actuator(j).id) for j in joints]

    def set_servos(self, kp: float, kv: float, torque_limit: float) -> None:
        """Sets every servo's gains: torque = kp (target - angle) - kv velocity, clipped."""
        m = self.model
        for a in self._act:
            m.actuator_gainprm[a, 0] = kp
            m.actuator_biasprm[a, 1:3] = (-kp, -kv)
            m.actuator_forcerange[a] = (-torque_limit, torque_limit)

    @property
    def joints(self) -> np.ndarray:
        """The joints' angles, rad."""
        return self.data.qpos[self._qpos].copy()

    @property
    def velocity(self) -> np.ndarray:
        """The joints' angular velocities, rad/s."""
        return self.data.qvel[self._qvel].copy()

    def reset(self, angles: np.ndarray | float) -> None:
        """Puts the robot at rest at `angles`, with the servos holding it there."""
        self.mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos] = angles
        self.data.ctrl[self._act] = angles
        self.mujoco.mj_forward(self.model, self.data)

    def step(self, angles: np.ndarray | float, n: int) -> None:
        """Commands the servos to `angles` and advances `n` physics steps."""
        self.data.ctrl[self._act] = angles
        self.mujoco.mj_step(self.model, self.data, nstep=n)
