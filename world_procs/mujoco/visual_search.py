"""visual_search: a differential-drive MuJoCo robot rewarded in turn for dull and for busy views.

The paper's mobile-robot "hide and seek": a robot with a forward camera drives around a room
whose walls differ in contrast (bold black-and-white squares, mid-gray squares, plain light
gray, plain dark gray); it is rewarded for low-contrast views while hiding and high-contrast
views while seeking, and the mode switches every `switch_steps` agent steps.

Rules: the robot's pose lives on a lattice of 3 x 3 floor cells (`CELL_SIZE` apart, centred in
the room) times 8 headings (45 degrees apart). Four actions: forward and back move one cell
along the heading (diagonally for diagonal headings), left and right turn by 45 degrees;
several add up (the rounded sum; forward and back cancel); a turn comes before the move, and
a move that would leave the lattice is not made. Each agent step the world-side drive controller steers the
robot towards the commanded pose for `control_timestep` seconds (default 1 s, 100 physics
steps of 10 ms) with only a forward speed and a turn rate, as a differential drive moves; then
the camera renders a `FRAME` x `FRAME` frame. Contrast is the standard deviation of the
frame's 10 x 10 gray blocks (what the agent's field of view resolves), over `FULL_CONTRAST`,
clipped to [0, 1]. Reward: the contrast while seeking, one minus it while hiding, minus
`ENERGY_COST` per unit of action asked for. Deterministic from the seed: the robot starts at
rest in a pose drawn from it, hiding.

| observation | meaning                                             | range             |
|-------------|-----------------------------------------------------|-------------------|
| position    | nearest pose cell (x, y, heading)                   | 0..2, 0..2, 0..7  |
| target      | the controller's commanded pose cell                | same              |
| xyz         | robot position, world frame (z up), m               | finite            |
| attitude    | robot orientation quaternion (w, x, y, z)           | [-1, 1]           |
| image       | the forward camera's frame, uint8 RGB               | 0..255            |
| seek        | 1 while seeking (busy views pay), 0 while hiding    | {0, 1}            |
| effort      | total action the last command asked for             | [0, 4]            |
| body_xyz    | `BODIES` positions (n, 3), world frame, m           | finite            |
| body_quat   | `BODIES` orientations (n, 4), w, x, y, z            | [-1, 1]           |

| sensor            | meaning                                                   | range  |
|-------------------|-----------------------------------------------------------|--------|
| on_r_c, off_r_c   | center-surround of the frame's 10 x 10 blocks (`retina`)  | [0, 1] |
| heading_h         | 1 when the yaw is nearest to heading h (a compass), h = 0..7 | {0, 1} |
| hide, seek        | 1 in that mode                                            | {0, 1} |

| action          | meaning                                |
|-----------------|----------------------------------------|
| forward, back   | one cell along / against the heading   |
| left, right     | turn 45 degrees left / right           |

| reward                                                                      | range   |
|-----------------------------------------------------------------------------|---------|
| contrast (seeking) or 1 - contrast (hiding), minus 0.01 per unit of action  | [-1, 1] |

Episodes never end. Oracle: value iteration over the 72 poses for each mode, each pose worth
its rendered frame's reward at rest (rendered once on first use); it follows the current
mode's plan and ignores the coming switch (a switch every few hundred steps costs it little).
Events (`becca bench suite`): `good_view` (a step whose view pays at least 0.75 in the mode).

Version history: v1, first version (mujoco 4.0.1); v2, the bodies' poses (`body_xyz`,
`body_quat`) in the observation, for the recorder and Rerun.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from schemas.specs import ArraySpec

from ..base import Arrays, Oracle, RewardCalc, State, Task, TaskSpec
from ..lattice.base import (
    LatticePreprocess,
    LatticeWorld,
    TabularOracle,
    lattice_oracle,
    one_hot,
    step_command_spec,
)
from ..lattice.retina import VIEW_PIXELS
from .camera_sensors import (
    RenderedCellReward,
    blocks,
    gray,
    image_spec,
    retina_sensor_names,
    retina_sensors,
)
from .physics import MujocoPhysics
from .servo_world import ServoCellWorld, observation_spec

__all__ = [
    "DiffDrive",
    "VisualSearchPhysics",
    "VisualSearchPreprocess",
    "VisualSearchReward",
    "VisualSearchRules",
    "VisualSearchWorld",
    "contrast",
    "make_task",
]

MODEL_FILE = "visual_search.xml"
"""The MJCF model under world_procs/mujoco/models/."""
BODIES = ("robot",)
"""The robot's one body (chassis, wheels, mast, eye)."""
EYE = "eye"
"""The robot's forward camera, what the agent sees through."""
VIEW_CAMERA = "overhead"
"""The camera a GIF of an episode is rendered from."""
CELLS = 3
"""Floor cells along x and y."""
HEADINGS = 8
"""Discrete headings, 45 degrees apart: diagonal ones look into the room's corners."""
SHAPE = (CELLS, CELLS, HEADINGS)
CELL_SIZE = 0.6
"""Distance between neighbouring cell centres, m: the outer cells are 1.4 m from the walls,
near enough that a wall fills most of the view, far enough that the robot never touches one."""
STEPS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], dtype=np.int64)
"""(cells forward, 45-degree turns left) of each action channel."""
ACTION_NAMES = ("forward", "back", "left", "right")
SWITCH_STEPS = 500
"""Agent steps between switches of hide and seek: long enough to find the right view and
stay there a while, short enough that 50,000 steps hold 100 switches."""
FULL_CONTRAST = 0.25
"""Block standard deviation that counts as full contrast: a view half filled by the bold
squares reaches it; plain walls and the floor stay below 0.1."""
ENERGY_COST = 0.01
"""Reward lost per unit of action asked for (grid1d's cost: acting is not free)."""
GOOD_VIEW = 0.75
"""What a view must pay in the current mode (before the energy cost) to count as a `good_view`."""
CONTROL_TIMESTEP = 1.0
"""Simulated seconds per agent step: a diagonal move with a turn (0.85 m, 45 degrees) ends
within a few centimetres of its cell by then."""
MAX_SPEED = 1.2
"""Fastest forward speed, m/s (a small indoor robot)."""
MAX_TURN_RATE = 3.0
"""Fastest turn rate, rad/s."""
K_SPEED = 4.0
"""Forward speed per metre of distance to the goal, 1/s."""
K_TURN = 8.0
"""Turn rate per radian of heading error, 1/s."""
STEER_DISTANCE = 0.15
"""Distance to the goal below which the robot stops steering at the goal point and holds the
goal heading, m: near the point its bearing swings wildly with any small offset."""


def contrast(image: np.ndarray) -> float:
    """The frame's contrast in [0, 1]: its gray blocks' standard deviation over `FULL_CONTRAST`."""
    return min(1.0, float(blocks(gray(image), VIEW_PIXELS).std()) / FULL_CONTRAST)


def heading_angle(h: int) -> float:
    """Yaw of discrete heading `h`, rad (0 faces +x, the mid-gray wall; 2 faces +y, the bold one)."""
    return 2 * math.pi * h / HEADINGS


def cell_to_position(cell: np.ndarray) -> np.ndarray:
    """The floor position (x, y) of a pose cell's centre, m."""
    return (np.asarray(cell[:2], dtype=np.float64) - (CELLS - 1) / 2) * CELL_SIZE


def _wrap(angle: float) -> float:
    """`angle` wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def nearest_pose(xy: np.ndarray, yaw: float) -> np.ndarray:
    """The pose cell nearest to a floor position and yaw."""
    index = np.clip(np.rint(np.asarray(xy) / CELL_SIZE + (CELLS - 1) / 2), 0, CELLS - 1)
    h = round(yaw / (2 * math.pi / HEADINGS)) % HEADINGS
    return np.array([int(index[0]), int(index[1]), h], dtype=np.int64)


class VisualSearchRules(LatticeWorld):
    """The pose lattice: turns wrap around, moves along the heading stop at the edges.

    Not a world to run: the oracle plans on its `move`, and the physical world uses it for
    the commanded pose.
    """

    family = "visual_search"
    SHAPE = SHAPE
    WRAP = False
    JUMP_PROBABILITY = 0.0

    def move(self, position: np.ndarray, step: np.ndarray) -> np.ndarray:
        """The pose after turning by `step[1]` headings, then moving `step[0]` cells along it.

        A move that would leave the lattice is not made (the turn still is), so the robot
        only ever drives along its heading.
        """
        x, y, h = (int(i) for i in position)
        forward, turn = int(step[0]), int(step[1])
        h = (h + turn) % HEADINGS
        yaw = heading_angle(h)
        nx, ny = x + forward * round(math.cos(yaw)), y + forward * round(math.sin(yaw))
        if 0 <= nx < CELLS and 0 <= ny < CELLS:
            x, y = nx, ny
        return np.array([x, y, h], dtype=np.int64)


class VisualSearchPhysics(MujocoPhysics):
    """The robot's MuJoCo model and data: its planar pose and drive, and its forward camera."""

    def __init__(self) -> None:
        super().__init__(MODEL_FILE, BODIES, eye=EYE)
        m = self.model
        self._qpos = [int(m.joint(j).qposadr[0]) for j in ("x", "y", "yaw")]
        self._act = slice(int(m.actuator("x").id), int(m.actuator("yaw").id) + 1)

    def pose(self) -> tuple[float, float, float]:
        """(x, y, yaw) of the robot, m and rad."""
        x, y, yaw = self.data.qpos[self._qpos].tolist()
        return x, y, yaw

    def set_drive(self, speed: float, turn_rate: float) -> None:
        """Drives at `speed` along the current heading while turning at `turn_rate`."""
        _, _, yaw = self.pose()
        self.data.ctrl[self._act] = (speed * math.cos(yaw), speed * math.sin(yaw), turn_rate)

    def reset(self, x: float, y: float, yaw: float) -> None:
        """Puts the robot at rest at (x, y) facing `yaw`."""
        self.mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos] = (x, y, yaw)
        self.mujoco.mj_forward(self.model, self.data)

    def step(self) -> None:
        """Advances one physics step."""
        self.mujoco.mj_step(self.model, self.data)


class DiffDrive:
    """Steers towards a goal pose with a forward speed and a turn rate only.

    Far from the goal it turns towards the goal point (or away from it, driving backwards,
    when the point is behind) and drives at a speed that falls with the remaining distance
    and with the heading error; within `STEER_DISTANCE` it turns to the goal heading and
    closes the distance along it.
    """

    def __init__(self, physics: VisualSearchPhysics) -> None:
        self.physics = physics

    def command(self, goal_x: float, goal_y: float, goal_yaw: float) -> tuple[float, float]:
        """(forward speed, turn rate) towards the goal from the current pose."""
        x, y, yaw = self.physics.pose()
        ex, ey = goal_x - x, goal_y - y
        distance = math.hypot(ex, ey)
        if distance < STEER_DISTANCE:
            error = _wrap(goal_yaw - yaw)
            speed = K_SPEED * (ex * math.cos(yaw) + ey * math.sin(yaw))
        else:
            bearing = math.atan2(ey, ex)
            direction = 1.0 if math.cos(bearing - yaw) >= 0 else -1.0
            error = _wrap(bearing - yaw if direction > 0 else bearing + math.pi - yaw)
            speed = direction * K_SPEED * distance * max(0.0, math.cos(error))
        speed = max(-MAX_SPEED, min(MAX_SPEED, speed))
        return speed, max(-MAX_TURN_RATE, min(MAX_TURN_RATE, K_TURN * error))


class VisualSearchWorld(ServoCellWorld[VisualSearchPhysics]):
    """The robot in the room: a commanded pose moved by `VisualSearchRules`, driven to by `DiffDrive`."""

    family = "visual_search"
    view_camera: ClassVar[str | None] = VIEW_CAMERA
    """The camera `becca render` draws an episode from."""
    obs_spec: ClassVar[dict[str, ArraySpec]] = observation_spec(
        3,
        {
            "xyz": ArraySpec("xyz", (3,), "float64"),
            "attitude": ArraySpec("attitude", (4,), "float64"),
            "image": image_spec(),
            "seek": ArraySpec("seek", (1,), "int64"),
        },
        BODIES,
    )
    command_spec: ClassVar[dict[str, ArraySpec]] = step_command_spec(2)

    def __init__(
        self, control_timestep: float = CONTROL_TIMESTEP, switch_steps: int = SWITCH_STEPS
    ) -> None:
        """Loads the model and checks the step ratio.

        Args:
            control_timestep: Simulated seconds per agent step, a multiple of the physics step.
            switch_steps: Agent steps between switches of hide and seek.
        """
        if switch_steps < 1:
            raise ValueError(f"switch_steps must be >= 1, got {switch_steps}")
        physics = VisualSearchPhysics()
        super().__init__(physics, VisualSearchRules(), control_timestep)
        self.drive = DiffDrive(physics)
        self.switch_steps = switch_steps
        self._steps = 0

    def reset(self, *, seed: int | None = None) -> Arrays:
        """Puts the robot at rest in a pose drawn from the seed, hiding."""
        self._steps = 0
        return super().reset(seed=seed)

    def step(self, command: Arrays) -> Arrays:
        """Moves the commanded pose, drives towards it for one control step, and looks."""
        self._steps += 1
        return super().step(command)

    def state(self) -> State:
        """The servo world's state and the steps taken (which give hide or seek)."""
        return {**super().state(), "steps": self._steps}

    def load_state(self, state: State) -> None:
        """Loads the servo world's state and the steps taken."""
        super().load_state(state)
        self._steps = int(state["steps"])

    def _place(self, physics: VisualSearchPhysics, cell: np.ndarray) -> None:
        """Puts the robot at rest on the pose's floor cell, facing its heading."""
        x, y = cell_to_position(cell)
        physics.reset(float(x), float(y), heading_angle(int(cell[2])))

    def _follow(self, physics: VisualSearchPhysics, cell: np.ndarray) -> None:
        """Steers towards the pose with `DiffDrive`, every physics step of the control step."""
        gx, gy = (float(v) for v in cell_to_position(cell))
        gyaw = heading_angle(int(cell[2]))
        for _ in range(self.n_physics_steps):
            physics.set_drive(*self.drive.command(gx, gy, gyaw))
            physics.step()

    def _sense(self, physics: VisualSearchPhysics) -> Arrays:
        x, y, yaw = physics.pose()
        return {
            "position": nearest_pose(np.array([x, y]), yaw),
            "xyz": np.array([x, y, 0.0]),
            "attitude": np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]),
            "image": physics.render(),
            "seek": np.array([(self._steps // self.switch_steps) % 2], dtype=np.int64),
        }


class VisualSearchPreprocess(LatticePreprocess):
    """The frame's center-surround channels, the binned heading and the mode; actions to steps.

    The binned heading is the robot's compass, as handeye's binned joint angles are its arm's
    sense of position: with the camera alone (50 channels and the mode) the agent scored
    normalised 0.31 in the suite at 50,000 steps, with the heading 0.78.
    """

    STEPS = STEPS
    sensor_names = (
        *retina_sensor_names(),
        *(f"heading_{h}" for h in range(HEADINGS)),
        "hide",
        "seek",
    )
    action_names = ACTION_NAMES

    def sensors(self, obs: Arrays) -> np.ndarray:
        """50 center-surround channels of the frame, one-hot heading, one-hot hide/seek."""
        return np.concatenate(
            [
                retina_sensors(obs["image"]),
                one_hot(int(obs["position"][2]), HEADINGS),
                one_hot(int(obs["seek"][0]), 2),
            ]
        )


def mode_reward(view_contrast: float, seek: bool) -> float:
    """What a view pays before the energy cost: its contrast seeking, its dullness hiding."""
    return view_contrast if seek else 1.0 - view_contrast


class VisualSearchReward(RewardCalc):
    """Contrast (seeking) or its complement (hiding) of the frame, minus the energy cost.

    Event: `good_view`, a step whose view pays at least `GOOD_VIEW` in the current mode.
    """

    event_names = ("good_view",)

    def __init__(self, energy_cost: float = ENERGY_COST) -> None:
        if energy_cost < 0.0:
            raise ValueError(f"VisualSearchReward: energy_cost must be >= 0, got {energy_cost}")
        self.energy_cost = energy_cost

    def reward(self, obs: Arrays) -> float:
        """The frame's reward in the observation's mode, after the effort it reports."""
        value = mode_reward(contrast(obs["image"]), bool(obs["seek"][0]))
        value -= self.energy_cost * float(obs["effort"][0])
        return min(1.0, max(-1.0, value))

    def events(self, obs: Arrays) -> tuple[bool, ...]:
        """Whether the view suits the mode (before the energy cost)."""
        return (mode_reward(contrast(obs["image"]), bool(obs["seek"][0])) >= GOOD_VIEW,)


def rendered_contrasts() -> np.ndarray:
    """The contrast at rest in every pose cell, shape `SHAPE` (the oracles' reward tables)."""
    physics = VisualSearchPhysics()
    values = np.zeros(SHAPE)
    try:
        for cell in np.ndindex(SHAPE):
            x, y = cell_to_position(np.array(cell))
            physics.reset(float(x), float(y), heading_angle(cell[2]))
            values[cell] = contrast(physics.render())
    finally:
        physics.close()
    return values


class VisualSearchOracle:
    """Follows the plan of the current mode: one value-iteration plan for hiding, one for seeking."""

    def __init__(self, preprocess: VisualSearchPreprocess) -> None:
        self.preprocess = preprocess
        self._contrasts: np.ndarray | None = None
        self.plans = (self._plan(seek=False), self._plan(seek=True))
        """The hiding plan, then the seeking plan (each planned on first use)."""

    def _contrasts_at_rest(self) -> np.ndarray:
        if self._contrasts is None:
            self._contrasts = rendered_contrasts()
        return self._contrasts

    def _plan(self, seek: bool) -> TabularOracle:
        def values() -> np.ndarray:
            return np.vectorize(lambda c: mode_reward(c, seek))(self._contrasts_at_rest())

        rules = VisualSearchRules()
        return lattice_oracle(rules, self.preprocess, RenderedCellReward(values, ENERGY_COST))

    def __call__(self, obs: Arrays) -> np.ndarray:
        """The current mode's planned action for the observation's pose."""
        return self.plans[int(obs["seek"][0])](obs)


def _oracle(task: Task) -> Oracle:
    pre = task.preprocess
    assert isinstance(pre, VisualSearchPreprocess)
    return VisualSearchOracle(pre)


make_task = TaskSpec(
    "visual_search", VisualSearchWorld, VisualSearchPreprocess, VisualSearchReward, _oracle
)
"""The visual_search task: the robot and its camera, retina sensors, hide/seek reward, oracle."""
