"""Shared machinery of the grid and image worlds: a point on a lattice of cells, and its oracle.

Every grid and image task of the suite is the same kind of world: a position on a lattice of
cells (a ring, a line, a torus or a rectangle), moved each step by the sum of the signed steps of
the active action channels, with an energy cost per unit of step asked for and, with a small
probability, a random jump so that a policy must keep correcting. The tasks differ in the
lattice's shape, whether it wraps, the step sizes, which cells pay or cost, and what the agent
sees (one-hot cells, rows and columns, or pixels). Each task module states its own rules in its
datasheet and builds them from the parts here:

- `LatticeWorld`: the position, the moves, the jumps, optional random distractor bits and,
  for the continuous-sensor worlds, the point's place inside its cell (`POINT`).
- `LatticePreprocess`: actions in [0, 1] to an integer step per axis and an effort.
- `LatticeReward`: a value per cell minus the energy cost of the effort.
- `TabularOracle`: the best action in every cell, found by value iteration over the known
  rules (moves, rewards, energy cost, jump probability).
- `lattice_task`: a lattice task's declaration from its world, preprocessing and reward classes,
  with its oracle; a task module's `make_task`.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import ClassVar

import numpy as np

from schemas.specs import ArraySpec

from ..base import Arrays, Oracle, Preprocess, RewardCalc, State, Task, TaskSpec, World

__all__ = [
    "LatticeWorld",
    "LatticePreprocess",
    "LatticeReward",
    "TabularOracle",
    "lattice_specs",
    "lattice_oracle",
    "step_command_spec",
    "one_hot",
    "lattice_task",
]

ORACLE_DISCOUNT = 0.99
"""Discount of the oracle's value iteration on top of the jump probability: close to 1 so the
oracle plans for the long run, below 1 so the iteration converges when nothing ever jumps."""
ORACLE_ITERATIONS = 1000
"""Most sweeps of value iteration (the lattices are tiny: a few dozen cells)."""
ORACLE_MAX_CHANNELS = 12
"""Most action channels the oracle enumerates every on/off combination of (2**12 candidates)."""


def lattice_specs(
    ndim: int, n_noise: int = 0, point: bool = False
) -> tuple[dict[str, ArraySpec], dict[str, ArraySpec]]:
    """The observation and command specs of a lattice world with `ndim` axes.

    Args:
        ndim: Number of axes of the lattice.
        n_noise: Number of random distractor bits in each observation (0: none).
        point: Whether each observation carries the point's continuous place (`POINT`).

    Returns:
        (obs_spec, command_spec).
    """
    obs = {
        "position": ArraySpec("position", (ndim,), "int64"),
        "effort": ArraySpec("effort", (1,), "float64"),
    }
    if n_noise:
        obs["noise"] = ArraySpec("noise", (n_noise,), "float64")
    if point:
        obs["point"] = ArraySpec("point", (ndim,), "float64")
    return obs, step_command_spec(ndim)


def step_command_spec(ndim: int) -> dict[str, ArraySpec]:
    """The command spec of a world moved by integer steps along `ndim` axes: step and effort."""
    return {
        "step": ArraySpec("step", (ndim,), "int64"),
        "effort": ArraySpec("effort", (1,), "float64"),
    }


class LatticeWorld(World):
    """A position on a lattice moved by integer steps; subclasses set the class constants.

    Step: the position moves by the commanded step (wrapping around on a ring or torus, stopping
    at the edge otherwise); then, with probability `jump_probability`, it jumps to a cell drawn
    uniformly; then the distractor bits (if any) are drawn. All randomness comes from the one
    generator seeded by `reset(seed=)`, but for a `POINT` world's place inside its cell, drawn
    from a generator spawned from that one, so the cells it visits are those of the same world
    without `POINT`, for the same seed and commands.

    Args:
        jump_probability: Chance per step of a jump (default: the class's `JUMP_PROBABILITY`).

    Raises:
        ValueError: `jump_probability` is not a probability.
    """

    SHAPE: ClassVar[tuple[int, ...]]
    """Cells along each axis."""
    WRAP: ClassVar[bool]
    """True: a ring or torus (moving off one edge enters the other); False: edges stop moves."""
    JUMP_PROBABILITY: ClassVar[float] = 0.1
    """Chance per step of a jump to a random cell (the paper's worlds all have it)."""
    N_NOISE: ClassVar[int] = 0
    """Random binary distractor values in each observation."""
    POINT: ClassVar[bool] = False
    """True: each observation also carries `point`, the point's place in cell units (cell c
    spans [c, c + 1) on each axis), drawn afresh and uniformly inside its cell every step, so
    no two readings repeat while the cell follows the lattice's rules exactly."""
    EXTRA_OBS: ClassVar[bool] = False
    """True when the subclass adds observation fields (`_extra_obs`)."""
    WALLS: ClassVar[frozenset[tuple[int, ...]]] = frozenset()
    """Cells no move enters and no reset or jump lands in (a maze's walls): a move into one
    stays where it was."""

    def __init__(self, jump_probability: float | None = None) -> None:
        p = self.JUMP_PROBABILITY if jump_probability is None else float(jump_probability)
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"jump_probability must lie in [0, 1], got {jump_probability}")
        self.jump_probability = p
        """Chance per step of a jump to a random cell."""
        self._rng = np.random.default_rng()
        self._cell: list[int] = [0] * len(self.SHAPE)
        """The position, as plain ints (cheaper than a tiny array on every step)."""
        self._place = np.random.default_rng()
        """A `POINT` world's generator of the point's place inside its cell."""

    @property
    def _position(self) -> np.ndarray:
        return np.array(self._cell, dtype=np.int64)

    def move(self, position: np.ndarray, step: np.ndarray) -> np.ndarray:
        """Where a step from `position` lands, before any jump (the deterministic rule)."""
        cell = np.asarray(position, dtype=np.int64).tolist()
        return np.array(self._moved(cell, step), dtype=np.int64)

    def _moved(self, cell: list[int], step: np.ndarray) -> list[int]:
        """`move` on plain ints: round a ring or torus, else stopping at the edge (and walls)."""
        if len(cell) == 1:  # a ring or a line, most of the suite: the cheapest path
            c, n = cell[0] + int(step[0]), self.SHAPE[0]
            target = [c % n if self.WRAP else min(max(c, 0), n - 1)]
        else:
            moves = np.asarray(step, dtype=np.int64).tolist()
            if self.WRAP:
                target = [(c + s) % n for c, s, n in zip(cell, moves, self.SHAPE, strict=True)]
            else:
                target = [
                    min(max(c + s, 0), n - 1)
                    for c, s, n in zip(cell, moves, self.SHAPE, strict=True)
                ]
        if self.WALLS and tuple(target) in self.WALLS:
            return cell
        return target

    def _extra_obs(self) -> Arrays:
        """Further observation fields of a subclass that sets `EXTRA_OBS` (an image world's view)."""
        return {}

    def _obs(self, effort: float) -> Arrays:
        obs = {
            "position": np.array(self._cell, dtype=np.int64),
            "effort": np.array([effort], dtype=np.float64),
        }
        if self.N_NOISE:
            obs["noise"] = self._rng.integers(0, 2, self.N_NOISE).astype(np.float64)
        if self.POINT:
            obs["point"] = obs["position"] + self._place.random(len(self.SHAPE))
        if self.EXTRA_OBS:
            obs.update(self._extra_obs())
        return obs

    def reset(self, *, seed: int | None = None) -> Arrays:
        """Places the point at a cell drawn from the seed."""
        self._rng = np.random.default_rng(seed)
        self._place = self._rng.spawn(1)[0]  # spawning draws nothing from the cells' generator
        self._cell = self._random_cell()
        return self._obs(0.0)

    def step(self, command: Arrays) -> Arrays:
        """Moves by the commanded step, then maybe jumps."""
        self._cell = self._moved(self._cell, command["step"])
        if self._rng.random() < self.jump_probability:
            self._cell = self._random_cell()
        return self._obs(float(command["effort"][0]))

    def state(self) -> State:
        """The position and the generators' states (the lattice and image never change)."""
        state = {"cell": list(self._cell), "rng": self._rng.bit_generator.state}
        if self.POINT:
            state["place"] = self._place.bit_generator.state
        return state

    def load_state(self, state: State) -> None:
        """Puts the point at the snapshot's cell with the snapshot's generators."""
        self._cell = [int(c) for c in state["cell"]]
        self._rng.bit_generator.state = state["rng"]
        if self.POINT:
            self._place.bit_generator.state = state["place"]

    def _random_cell(self) -> list[int]:
        """A cell drawn uniformly, axis after axis (as `integers(SHAPE)` draws), but no wall."""
        while True:
            cell = [int(self._rng.integers(n)) for n in self.SHAPE]
            if not self.WALLS or tuple(cell) not in self.WALLS:
                return cell


class LatticePreprocess(Preprocess):
    """Actions to commands for a lattice world; subclasses set `STEPS` and the sensors.

    Several active channels add up: the step per axis is the rounded weighted sum of the
    channels' step vectors, and the effort is the weighted sum of their sizes (|dx| + |dy|).
    """

    STEPS: ClassVar[np.ndarray]
    """Step vector of each action channel, shape (n_actions, ndim), integers."""

    _steps: ClassVar[np.ndarray]
    _sizes: ClassVar[np.ndarray]
    _axis: ClassVar[np.ndarray | None]

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if hasattr(cls, "STEPS"):  # once per class: the float steps and each channel's size
            cls._steps = np.asarray(cls.STEPS, dtype=np.float64)
            cls._sizes = np.abs(cls._steps).sum(axis=1)
            cls._axis = cls._steps[:, 0].copy() if cls._steps.shape[1] == 1 else None

    def command(self, action: np.ndarray) -> Arrays:
        """Net step per axis and the total step size asked for."""
        if self._axis is not None:  # one axis: a plain dot product, the cheaper path
            step = np.array([round(float(action @ self._axis))], dtype=np.int64)
        else:
            step = np.rint(action @ self._steps).astype(np.int64)
        return {"step": step, "effort": np.array([float(action @ self._sizes)])}


class LatticeReward(RewardCalc):
    """The value of the occupied cell minus `energy_cost` per unit of effort, clipped to [-1, 1].

    Events: `rewarded_cell` (a step in a cell of positive value) and, where some cell has a
    negative value, `punished_cell`.
    """

    def __init__(self, cell_values: np.ndarray, energy_cost: float) -> None:
        self.cell_values = np.asarray(cell_values, dtype=np.float64)
        if not np.all(np.abs(self.cell_values) <= 1.0):
            raise ValueError(
                f"LatticeReward: cell values must lie in [-1, 1], got min "
                f"{self.cell_values.min():g} and max {self.cell_values.max():g}"
            )
        if energy_cost < 0.0:
            raise ValueError(f"LatticeReward: energy_cost must be >= 0, got {energy_cost}")
        self.energy_cost = energy_cost
        self.event_names = ("rewarded_cell",) + (
            ("punished_cell",) if (self.cell_values < 0.0).any() else ()
        )

    def reward(self, obs: Arrays) -> float:
        """Reward for being where the observation says, after the effort it reports."""
        value = float(self.cell_values[tuple(obs["position"].tolist())])
        value -= self.energy_cost * float(obs["effort"][0])
        return min(1.0, max(-1.0, value))

    def events(self, obs: Arrays) -> tuple[bool, ...]:
        """In a rewarded cell, in a punished one."""
        value = float(self.cell_values[tuple(obs["position"].tolist())])
        return (value > 0.0, value < 0.0)[: len(self.event_names)]


def one_hot(index: int, size: int) -> np.ndarray:
    """A float vector of `size` zeros with a one at `index`."""
    out = np.zeros(size)
    out[index] = 1.0
    return out


class TabularOracle:
    """The best action in every cell of a small lattice, under rules known in advance.

    Built by value iteration: the reward of an action in a cell is its expected next reward
    (the landing cell's value minus the energy cost, averaged over the jump), and a jump,
    which no action can influence, discounts the future by `1 - jump_probability`. Among
    equally good actions it prefers the cheapest, then the one with fewer channels on.
    Call it with an observation; it returns a new action vector.
    """

    def __init__(
        self,
        cells: Sequence[tuple[int, ...]],
        candidates: np.ndarray,
        move: Callable[[tuple[int, ...], np.ndarray], tuple[int, ...]],
        reward: Callable[[tuple[int, ...], np.ndarray], float],
        jump_probability: float,
    ) -> None:
        """Stores the rules; the plan is made on first use, so making a task stays cheap.

        Args:
            cells: Every position the world can be in.
            candidates: Action vectors to choose from, shape (n_candidates, n_actions), in
                order of preference among ties.
            move: Landing cell of an action from a cell, before any jump.
            reward: Reward on landing in a cell after an action (value minus energy cost).
            jump_probability: Chance per step of a jump to a uniformly drawn cell.
        """
        self.cells = [tuple(int(i) for i in c) for c in cells]
        self._rules = (candidates, move, reward, jump_probability)
        self._plan: tuple[np.ndarray, dict[tuple[int, ...], np.ndarray]] | None = None

    def _planned(self) -> tuple[np.ndarray, dict[tuple[int, ...], np.ndarray]]:
        """Value iteration over the rules: the value of each cell and its best action."""
        if self._plan is not None:
            return self._plan
        candidates, move, reward, jump_probability = self._rules
        index = {c: i for i, c in enumerate(self.cells)}
        n, m = len(self.cells), len(candidates)
        nxt = np.empty((m, n), dtype=np.int64)
        gain = np.empty((m, n))
        for a, action in enumerate(candidates):
            for s, cell in enumerate(self.cells):
                nxt[a, s] = index[tuple(int(i) for i in move(cell, action))]
            landing = np.array([reward(cell, action) for cell in self.cells])
            gain[a] = (1 - jump_probability) * landing[nxt[a]] + jump_probability * landing.mean()
        gamma = (1 - jump_probability) * ORACLE_DISCOUNT
        value = np.zeros(n)
        for _ in range(ORACLE_ITERATIONS):
            q = gain + gamma * value[nxt]
            new = q.max(axis=0)
            if np.max(np.abs(new - value)) < 1e-12:
                value = new
                break
            value = new
        q = gain + gamma * value[nxt]
        best = np.argmax(q >= q.max(axis=0) - 1e-9, axis=0)  # first candidate within tolerance
        table = {
            cell: np.array(candidates[best[s]], dtype=np.float64)
            for s, cell in enumerate(self.cells)
        }
        self._plan = (value, table)
        return self._plan

    @property
    def value(self) -> np.ndarray:
        """The planned value of each cell, in the order of `cells`."""
        return self._planned()[0]

    def action_for(self, position: Sequence[int]) -> np.ndarray:
        """The planned action in a cell."""
        return self._planned()[1][tuple(int(i) for i in position)].copy()

    def __call__(self, obs: Arrays) -> np.ndarray:
        """The planned action for the observation's position."""
        return self.action_for(obs["position"])


def _candidates(steps: np.ndarray) -> np.ndarray:
    """Every on/off combination of the channels, cheapest first, then fewest channels on."""
    n = len(steps)
    if n > ORACLE_MAX_CHANNELS:
        raise ValueError(
            f"TabularOracle: {n} action channels give 2**{n} combinations; at most "
            f"{ORACLE_MAX_CHANNELS} channels are supported"
        )
    combos = np.array(list(itertools.product((0.0, 1.0), repeat=n)))
    effort = combos @ np.abs(np.asarray(steps, dtype=np.float64)).reshape(n, -1).sum(axis=1)
    order = np.lexsort((combos.sum(axis=1), effort))
    return combos[order]


def lattice_oracle(
    world: LatticeWorld, preprocess: LatticePreprocess, reward: RewardCalc
) -> TabularOracle:
    """The oracle of a lattice task, planned from its own world, preprocessing and reward."""

    def move(cell: tuple[int, ...], action: np.ndarray) -> tuple[int, ...]:
        return tuple(world.move(np.array(cell), preprocess.command(action)["step"]))

    def landing(cell: tuple[int, ...], action: np.ndarray) -> float:
        effort = preprocess.command(action)["effort"]
        return reward.reward({"position": np.array(cell), "effort": effort})

    cells = [c for c in itertools.product(*(range(n) for n in world.SHAPE)) if c not in world.WALLS]
    return TabularOracle(
        cells, _candidates(preprocess.STEPS), move, landing, world.jump_probability
    )


def lattice_task(
    world: type[LatticeWorld],
    preprocess: Callable[[], LatticePreprocess],
    reward: Callable[[], RewardCalc],
    name: str | None = None,
) -> TaskSpec:
    """The declaration of a lattice task, with its oracle planned on its own rules.

    Assign it to the task module's `make_task` and list the id in `registry.LATTICE_TASKS`.

    Args:
        world: The task's `LatticeWorld` subclass.
        preprocess: Makes its preprocessing (a `LatticePreprocess` subclass).
        reward: Makes its reward calculator.
        name: The task id; default: the world's `family` (a task that shares another's world,
            as grid1d_ms shares grid1d's, names itself).
    """
    return TaskSpec(name or world.family, world, preprocess, reward, _oracle)


def _oracle(task: Task) -> Oracle:
    world = task.world
    assert isinstance(world, LatticeWorld) and isinstance(task.preprocess, LatticePreprocess)
    return lattice_oracle(world, task.preprocess, task.reward)
