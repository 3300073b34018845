"""handeye: a two-joint MuJoCo arm rewarded for hiding its camera's view with its own hand.

The CoroBot hand-eye task: a fixed camera (the eye) looks past the arm at a checkered wall;
the arm's dark hand can swing into the view. Rules: each joint (pan, tilt) has five discrete
target angles; four actions step the pan or the tilt target by one (several add up per joint;
the targets stop at the ends). Position servos move the joints there for `control_timestep`
seconds (default 0.25 s, 125 physics steps of 2 ms), then the eye renders a `FRAME` x `FRAME`
RGB frame. Reward: the fraction of the central `OCCLUSION_WINDOW` x `OCCLUSION_WINDOW` pixels
the hand covers (found in the image as pixels darker than `DARK`; the hand is the only dark
thing in view), minus `ENERGY_COST` per unit of step asked for. With the hand centred the
window is fully covered; one step off, partly; further off, not at all. Deterministic from
the seed: the arm starts at rest at a pair of target angles drawn from it.

| observation | meaning                                         | range         |
|-------------|-------------------------------------------------|---------------|
| position    | nearest discrete (pan, tilt) to the joint angles | 0..4, 0..4   |
| target      | the servos' commanded discrete (pan, tilt)      | 0..4, 0..4    |
| joints      | pan and tilt angles, rad                        | joint ranges  |
| velocity    | their angular velocities, rad/s                 | finite        |
| xyz         | hand position, world frame (z up), m            | finite        |
| image       | the eye's frame, uint8 RGB, row 0 at the top    | 0..255        |
| effort      | total step the last command asked for           | [0, 4]        |
| body_xyz    | `BODIES` positions (n, 3), world frame, m       | finite        |
| body_quat   | `BODIES` orientations (n, 4), w, x, y, z        | [-1, 1]       |

| sensor            | meaning                                                     | range  |
|-------------------|-------------------------------------------------------------|--------|
| on_r_c, off_r_c   | center-surround of the frame's 10 x 10 blocks (`retina`)    | [0, 1] |
| pan_i, tilt_i     | 1 when the joint is nearest to its discrete angle i         | {0, 1} |

| action          | meaning                    |
|-----------------|----------------------------|
| pan+, pan-      | pan target one step left / right |
| tilt+, tilt-    | tilt target one step up / down   |

| reward                                                              | range   |
|---------------------------------------------------------------------|---------|
| fraction of the central window the hand covers, minus 0.01 per step asked for | [-1, 1] |

Episodes never end. Oracle: value iteration over the 25 joint cells (`lattice.lattice_oracle`),
each cell worth the reward its own frame gives, rendered once at rest on first use.
Events (`becca bench suite`): `covered` (a step with at least half the window covered).

Version history: v1, first version (mujoco 4.0.1); v2, the bodies' poses (`body_xyz`,
`body_quat`) in the observation, for the recorder and Rerun.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from schemas.specs import ArraySpec

from ..base import Arrays, Oracle, RewardCalc, Task, TaskSpec
from ..lattice.base import (
    LatticePreprocess,
    LatticeWorld,
    lattice_oracle,
    one_hot,
    step_command_spec,
)
from .camera_sensors import (
    FRAME,
    RenderedCellReward,
    gray,
    image_spec,
    retina_sensor_names,
    retina_sensors,
)
from .physics import ServoPhysics
from .servo_world import JointServoWorld, observation_spec

__all__ = [
    "HandEyePhysics",
    "HandEyePreprocess",
    "HandEyeReward",
    "HandEyeRules",
    "HandEyeWorld",
    "make_task",
    "occlusion",
    "rendered_cell_values",
]

MODEL_FILE = "handeye.xml"
"""The MJCF model under world_procs/mujoco/models/."""
BODIES = ("pan", "link")
"""The arm's links, base to hand: their poses go in the observation."""
EYE = "eye"
"""The camera the agent sees through."""
VIEW_CAMERA = "side"
"""The camera a GIF of an episode is rendered from."""
JOINTS = ("pan", "tilt")
PAN_ANGLES = np.array([-0.5, -0.25, 0.0, 0.25, 0.5])
"""Discrete pan angles, rad: the hand's bearing from the eye is the pan angle itself (the
shoulder is right below the eye), so these put it 0, 14 and 29 degrees off centre."""
TILT_ANGLES = np.array([-0.151, 0.128, 0.384, 0.617, 0.826])
"""Discrete tilt angles, rad: they put the hand -28, -14, 0, 14 and 28 degrees off the eye's
axis vertically (the shoulder is 0.15 m below the eye, the hand 0.4 m out)."""
SHAPE = (len(PAN_ANGLES), len(TILT_ANGLES))
STEPS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], dtype=np.int64)
"""Joint-cell step of each action channel."""
ACTION_NAMES = ("pan+", "pan-", "tilt+", "tilt-")
ENERGY_COST = 0.01
"""Reward lost per unit of step asked for (grid1d's cost: acting is not free)."""
COVERED = 0.5
"""Fraction of the central window a step must have covered to count as `covered`."""
CONTROL_TIMESTEP = 0.25
"""Simulated seconds per agent step: a one-step move of both joints settles in about 0.2 s."""
KP = 20.0
"""Servo stiffness, N m/rad: about 22 rad/s with the link and hand's 0.04 kg m^2."""
KV = 1.8
"""Servo damping, N m s/rad: about critical for KP."""
TORQUE_LIMIT = 4.0
"""Most servo torque, N m."""
OCCLUSION_WINDOW = 24
"""Side of the central window whose covered fraction is the reward, pixels (of FRAME = 64):
about 17 degrees across, a little smaller than the centred hand (20 degrees)."""
DARK = 0.15
"""Brightness below which a pixel is the hand: the lit wall and floor are above 0.4, the
hand's matte black below 0.1."""


def occlusion(image: np.ndarray) -> float:
    """The fraction of the frame's central window covered by the hand (dark pixels)."""
    lo = (FRAME - OCCLUSION_WINDOW) // 2
    window = gray(image)[lo : lo + OCCLUSION_WINDOW, lo : lo + OCCLUSION_WINDOW]
    return float(np.mean(window < DARK))


def nearest_cell(joints: np.ndarray) -> np.ndarray:
    """The discrete (pan, tilt) nearest to the joint angles."""
    return np.array(
        [np.argmin(np.abs(PAN_ANGLES - joints[0])), np.argmin(np.abs(TILT_ANGLES - joints[1]))],
        dtype=np.int64,
    )


def cell_angles(cell: np.ndarray) -> np.ndarray:
    """The joint angles of a discrete (pan, tilt) cell, rad."""
    return np.array([PAN_ANGLES[int(cell[0])], TILT_ANGLES[int(cell[1])]])


class HandEyeRules(LatticeWorld):
    """The discrete rules the arm realises: a 5 x 5 box of joint cells, no jumps."""

    family = "handeye"
    SHAPE = SHAPE
    WRAP = False
    JUMP_PROBABILITY = 0.0


class HandEyePhysics(ServoPhysics):
    """The arm's MuJoCo model and data: its joints and servos, its hand, and the eye (`render`)."""

    def __init__(self) -> None:
        super().__init__(MODEL_FILE, BODIES, JOINTS, eye=EYE)
        self._hand = int(self.model.site("hand").id)

    @property
    def hand(self) -> np.ndarray:
        """The hand's position in the world frame, m."""
        return self.data.site_xpos[self._hand].copy()


class HandEyeWorld(JointServoWorld[HandEyePhysics]):
    """The arm and its eye: joint targets moved by `HandEyeRules`, reached by the servos."""

    family = "handeye"
    view_camera: ClassVar[str | None] = VIEW_CAMERA
    """The camera `becca render` draws an episode from."""
    obs_spec: ClassVar[dict[str, ArraySpec]] = observation_spec(
        2,
        {
            "joints": ArraySpec("joints", (2,), "float64"),
            "velocity": ArraySpec("velocity", (2,), "float64"),
            "xyz": ArraySpec("xyz", (3,), "float64"),
            "image": image_spec(),
        },
        BODIES,
    )
    command_spec: ClassVar[dict[str, ArraySpec]] = step_command_spec(2)

    def __init__(
        self,
        control_timestep: float = CONTROL_TIMESTEP,
        kp: float = KP,
        kv: float = KV,
        torque_limit: float = TORQUE_LIMIT,
    ) -> None:
        """Loads the model, sets the servos and checks the step ratio (see `JointServoWorld`)."""
        super().__init__(HandEyePhysics(), HandEyeRules(), control_timestep, kp, kv, torque_limit)

    def _joint_angles(self, cell: np.ndarray) -> np.ndarray:
        """The pan and tilt angles of the joint cell."""
        return cell_angles(cell)

    def _sense(self, physics: HandEyePhysics) -> Arrays:
        joints = physics.joints
        return {
            "position": nearest_cell(joints),
            "joints": joints,
            "velocity": physics.velocity,
            "xyz": physics.hand,
            "image": physics.render(),
        }


class HandEyePreprocess(LatticePreprocess):
    """The frame's center-surround channels, then the binned joint angles; actions per joint."""

    STEPS = STEPS
    sensor_names = (
        retina_sensor_names()
        + tuple(f"pan_{i}" for i in range(SHAPE[0]))
        + tuple(f"tilt_{i}" for i in range(SHAPE[1]))
    )
    action_names = ACTION_NAMES

    def sensors(self, obs: Arrays) -> np.ndarray:
        """50 center-surround channels of the frame, one-hot pan, one-hot tilt."""
        cell = nearest_cell(obs["joints"])
        return np.concatenate(
            [
                retina_sensors(obs["image"]),
                one_hot(int(cell[0]), SHAPE[0]),
                one_hot(int(cell[1]), SHAPE[1]),
            ]
        )


class HandEyeReward(RewardCalc):
    """The covered fraction of the eye's central window, minus the energy cost.

    Event: `covered`, a step with at least `COVERED` of the window covered.
    """

    event_names = ("covered",)

    def __init__(self, energy_cost: float = ENERGY_COST) -> None:
        if energy_cost < 0.0:
            raise ValueError(f"HandEyeReward: energy_cost must be >= 0, got {energy_cost}")
        self.energy_cost = energy_cost

    def reward(self, obs: Arrays) -> float:
        """Occlusion of the frame in the observation, after the effort it reports."""
        value = occlusion(obs["image"]) - self.energy_cost * float(obs["effort"][0])
        return min(1.0, max(-1.0, value))

    def events(self, obs: Arrays) -> tuple[bool, ...]:
        """Whether the hand covers most of the window."""
        return (occlusion(obs["image"]) >= COVERED,)


def rendered_cell_values() -> np.ndarray:
    """The occlusion at rest in every joint cell, shape `SHAPE` (the oracle's reward table)."""
    physics = HandEyePhysics()
    values = np.zeros(SHAPE)
    try:
        for cell in np.ndindex(SHAPE):
            physics.reset(cell_angles(np.array(cell)))
            values[cell] = occlusion(physics.render())
    finally:
        physics.close()
    return values


def _oracle(task: Task) -> Oracle:
    """Value iteration over the 25 joint cells, each worth its frame's occlusion at rest."""
    assert isinstance(task.preprocess, LatticePreprocess)
    cells = RenderedCellReward(rendered_cell_values, ENERGY_COST)
    return lattice_oracle(HandEyeRules(), task.preprocess, cells)


make_task = TaskSpec("handeye", HandEyeWorld, HandEyePreprocess, HandEyeReward, _oracle)
"""The handeye task: the arm and its eye, retina and joint sensors, occlusion reward, oracle."""
