"""The paper's suite worlds: each world's rules, seeding, and its oracle.

Rules are checked with jumps switched off: the world is first placed on a known cell with a raw
command (a lattice world accepts any integer step), then a scripted action sequence goes through
the task's own preprocessing, and every sensor vector and reward is compared with the value
worked out by hand from the datasheet.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from agent_proc.random_agent import RandomAgent
from world_procs.base import Task
from world_procs.inprocess import rollout, run_inprocess
from world_procs.lattice.grid1d import Grid1DReward, Grid1DWorld
from world_procs.lattice.grid1d_ms import Grid1DMSPreprocess
from world_procs.lattice.retina import CS_GAIN, FOV, center_surround, contrast_normalise
from world_procs.registry import TASKS, make, oracle_for

SUITE = (
    "grid1d",
    "grid1d_ms",
    "grid1d_noise",
    "grid1d_cont",
    "grid2d",
    "grid2d_dc",
    "grid2d_cont",
    "image1d",
    "image2d",
)
CONTINUOUS = {"grid1d_cont": ("grid1d", 9, 1), "grid2d_cont": ("grid2d", 5, 2)}
"""Each continuous-sensor grid: its discrete twin, its cells per axis and its axes."""


def _no_jumps(task: Task) -> Task:
    """The task with a world of the same class that never jumps."""
    world = type(task.world)(jump_probability=0.0)
    return Task(task.name, world, task.preprocess, task.reward, task.oracle)


def _place(task: Task, cell: tuple[int, ...], seed: int = 0) -> dict:
    """Resets, then moves the world to `cell` with one raw command of zero effort."""
    obs = task.world.reset(seed=seed)
    step = np.array(cell, dtype=np.int64) - obs["position"]
    obs = task.world.step({"step": step, "effort": np.zeros(1)})
    assert tuple(obs["position"]) == cell
    return obs


def _script(task: Task, start: tuple[int, ...], actions: list[list[str]]) -> list[tuple]:
    """Runs named actions (several names = several channels on) from `start`.

    Returns (position, sensors, reward) after each action.
    """
    names = task.preprocess.action_names
    obs = _place(task, start)
    out = []
    for on in actions:
        action = np.zeros(len(names))
        for name in on:
            action[names.index(name)] = 1.0
        obs = task.world.step(task.preprocess.command(action))
        out.append(
            (
                tuple(int(i) for i in obs["position"]),
                task.preprocess.sensors(obs),
                task.reward.reward(obs),
            )
        )
    return out


def _one_hot(i: int, n: int) -> np.ndarray:
    v = np.zeros(n)
    v[i] = 1.0
    return v


def test_every_suite_world_is_registered_with_an_oracle():
    for name in SUITE:
        assert name in TASKS
        task = make(name)
        assert task.name == name
        assert oracle_for(name, task) is not None, f"{name} has no oracle"


@pytest.mark.parametrize("name", SUITE, ids=SUITE)
def test_each_world_module_has_a_datasheet(name):
    module = TASKS[name].partition(":")[0]
    doc = importlib.import_module(module).__doc__
    for part in ("| sensor", "| action", "| reward", "Version history"):
        assert part in doc, f"{module} datasheet lacks {part!r}"


def test_grid1d_ms_rules():
    task = Task(
        "grid1d_ms", Grid1DWorld(jump_probability=0.0), Grid1DMSPreprocess(), Grid1DReward()
    )
    got = _script(
        task,
        (0,),
        [
            ["step+1"],
            ["step+1"],
            ["step+1"],
            [],
            ["step+1", "step-1"],
            ["step-1"],
            ["step-1"],
            ["step-1"],
            ["step-1"],
        ],
    )
    expected = [
        ((1,), -0.01),
        ((2,), -0.01),
        ((3,), 0.99),  # the rewarded cell, minus one unit of energy
        ((3,), 1.0),  # staying costs nothing
        ((3,), 0.98),  # both channels cancel but cost two units
        ((2,), -0.01),
        ((1,), -0.01),
        ((0,), -0.01),
        ((8,), -1.0),  # the ring wraps to the punished cell: -1 - 0.01 is clipped to -1
    ]
    for k, ((pos, sensors, reward), (want_pos, want_reward)) in enumerate(
        zip(got, expected, strict=True)
    ):
        assert pos == want_pos, f"step {k}"
        np.testing.assert_array_equal(sensors, _one_hot(want_pos[0], 9))
        assert reward == pytest.approx(want_reward, abs=1e-12), f"step {k}"


def test_grid1d_noise_rules():
    task = _no_jumps(make("grid1d_noise"))
    got = _script(
        task,
        (0,),
        [["step-1"], ["step+1"], ["step+1"], ["step+1"], ["step-1"], [], ["step+1", "step-1"]],
    )
    expected = [
        ((0,), -1.0),  # the edge stops the move; -1 - 0.1 clips to -1
        ((1,), 0.9),
        ((2,), -1.0),
        ((2,), -1.0),  # the other edge
        ((1,), 0.9),
        ((1,), 1.0),
        ((1,), 0.8),  # both on: no move, two units of energy
    ]
    noise = []
    for k, ((pos, sensors, reward), (want_pos, want_reward)) in enumerate(
        zip(got, expected, strict=True)
    ):
        assert pos == want_pos, f"step {k}"
        assert sensors.shape == (13,)
        np.testing.assert_array_equal(sensors[:3], _one_hot(want_pos[0], 3))
        assert set(np.unique(sensors[3:])) <= {0.0, 1.0}
        noise.append(sensors[3:])
        assert reward == pytest.approx(want_reward, abs=1e-12), f"step {k}"
    assert len({tuple(n) for n in noise}) > 1, "the distractor bits never change"


def test_grid1d_noise_distractors_carry_no_information():
    task = make("grid1d_noise")
    obs = task.world.reset(seed=3)
    bits = []
    for _ in range(2000):
        bits.append(task.preprocess.sensors(obs)[3:])
        obs = task.world.step(task.preprocess.command(np.zeros(2)))
    assert abs(np.mean(bits) - 0.5) < 0.03


GRID2D_SCRIPT = [["S1"], ["E1"], [], ["E2"], ["N2"], ["S1", "E1"], ["W1", "E1"], ["S2", "E2"]]
GRID2D_EXPECTED = [
    ((1, 0), -0.05),
    ((1, 1), 0.95),  # rewarded cell
    ((1, 1), 1.0),
    ((1, 3), -1.0),  # punished cell: -1 - 0.1 clips to -1
    ((4, 3), -0.1),  # north off the top wraps to the bottom row
    ((0, 4), -0.1),  # diagonal, wrapping the row
    ((0, 4), -0.1),  # east and west cancel, both cost
    ((2, 1), -0.2),  # two rows down, two columns right, wrapping the column
]


@pytest.mark.parametrize("name", ["grid2d", "grid2d_dc"])
def test_grid2d_rules(name):
    task = _no_jumps(make(name))
    got = _script(task, (0, 0), GRID2D_SCRIPT)
    for k, ((pos, sensors, reward), (want_pos, want_reward)) in enumerate(
        zip(got, GRID2D_EXPECTED, strict=True)
    ):
        assert pos == want_pos, f"step {k}"
        row, col = want_pos
        if name == "grid2d":
            want = _one_hot(5 * row + col, 25)
        else:
            want = np.concatenate([_one_hot(row, 5), _one_hot(col, 5)])
        np.testing.assert_array_equal(sensors, want, err_msg=f"step {k}")
        assert reward == pytest.approx(want_reward, abs=1e-12), f"step {k}"
    assert make("grid2d_dc").preprocess.sensor_names[:2] == ("row_0", "row_1")


def test_grid2d_punished_and_rewarded_cells():
    task = make("grid2d")
    for cell, value in {
        (1, 1): 1.0,
        (3, 3): 1.0,
        (1, 3): -1.0,
        (3, 1): -1.0,
        (2, 2): 0.0,
        (0, 0): 0.0,
    }.items():
        assert task.reward.reward({"position": np.array(cell), "effort": np.zeros(1)}) == value


@pytest.mark.parametrize("name", list(CONTINUOUS), ids=list(CONTINUOUS))
def test_a_continuous_grid_is_its_twin_sensed_as_the_raw_place(name):
    """The twin's cells and rewards for the same seed and actions; sensors in the cell's span."""
    twin, cells, ndim = CONTINUOUS[name]

    def run(task_name):
        task = make(task_name)
        rng = np.random.default_rng(3)
        seen: list[tuple] = []
        rewards = rollout(
            task,
            2000,
            7,
            act=lambda obs, inputs, reward: (rng.random(8) < 0.3).astype(float),
            on_step=lambda s: seen.append((tuple(s.obs["position"]), s.sensors.copy())),
        )
        return rewards, seen

    rewards, seen = run(name)
    twin_rewards, twin_seen = run(twin)
    np.testing.assert_array_equal(rewards, twin_rewards)
    assert [cell for cell, _ in seen] == [cell for cell, _ in twin_seen]
    sensors = np.array([s for _, s in seen])
    assert sensors.shape == (2000, ndim)  # one number per axis
    place = sensors * cells
    np.testing.assert_array_equal(np.floor(place), [cell for cell, _ in seen])  # in its cell
    assert len(np.unique(sensors, axis=0)) == len(sensors)  # no reading repeats
    # The place is uniform inside the cell: each tenth of a cell holds about a tenth.
    tenths = np.bincount((10 * (place % 1.0)).astype(int).ravel(), minlength=10)
    assert tenths.min() > 0.7 * tenths.mean()


@pytest.mark.parametrize("name", list(CONTINUOUS), ids=list(CONTINUOUS))
def test_a_continuous_grid_has_its_twins_oracle(name):
    twin, cells, ndim = CONTINUOUS[name]
    oracle, twin_oracle = oracle_for(name), oracle_for(twin)
    for cell in np.ndindex(*(cells,) * ndim):
        position = np.array(cell)
        obs = {"position": position, "point": position + 0.5, "effort": np.zeros(1)}
        np.testing.assert_array_equal(oracle(obs), twin_oracle({"position": position}))


def test_contrast_normalise_puts_the_strongest_channel_at_one():
    channels = np.array([0.1, 0.3, 0.0, 0.15])
    np.testing.assert_allclose(contrast_normalise(channels), [1 / 3, 1.0, 0.0, 0.5])
    assert not contrast_normalise(np.zeros(4)).any()  # no contrast: nothing to normalise


def test_center_surround_of_known_views():
    np.testing.assert_allclose(center_surround(np.full((10, 10), 0.7)), np.zeros(50), atol=1e-12)
    view = np.zeros((10, 10))
    view[4:6, 4:6] = 1.0  # superpixel (2, 2) bright, the rest dark
    s = center_surround(view)
    on, off = s[:25].reshape(FOV, FOV), s[25:].reshape(FOV, FOV)
    assert on[2, 2] == 1.0  # 3 x (1 - 0), clipped
    assert on.sum() == 1.0
    want_off = np.zeros((FOV, FOV))
    want_off[1:4, 1:4] = CS_GAIN / 8  # each of its 8 neighbours: 3 x (0 - 1/8)
    want_off[2, 2] = 0.0
    np.testing.assert_allclose(off, want_off)


def test_image1d_rules():
    task = _no_jumps(make("image1d"))
    world = task.world
    got = _script(
        task,
        (0,),
        [
            ["right+4"],
            ["right+4", "right+2", "right+1"],
            ["left-2", "left-1"],
            [],
            ["left-4", "left-4"],
        ],
    )
    expected = [((4,), -0.04), ((11,), -0.07), ((8,), 0.97), ((8,), 1.0), ((4,), -0.04)]
    # the second saccade asks for +7 from 4 and stops at the image's edge (11)
    for k, ((pos, sensors, reward), (want_pos, want_reward)) in enumerate(
        zip(got, expected, strict=True)
    ):
        assert pos == want_pos, f"step {k}"
        view = world.image[:, 2 * pos[0] : 2 * pos[0] + 10]
        np.testing.assert_array_equal(sensors, contrast_normalise(center_surround(view)))
        assert reward == pytest.approx(want_reward, abs=1e-12), f"step {k}"
    assert world.image.shape == (10, 32)


def test_image2d_rules():
    task = _no_jumps(make("image2d"))
    world = task.world
    got = _script(
        task,
        (0, 0),
        [["down2", "right1"], ["down2"], [], ["up1", "left2"], ["down2", "down1", "right2"]],
    )
    expected = [
        ((2, 1), -0.03),
        ((4, 1), 0.98),
        ((4, 1), 1.0),
        ((3, 0), -0.03),
        ((5, 2), -0.05),
    ]  # 3 rows down stop at the edge
    for k, ((pos, sensors, reward), (want_pos, want_reward)) in enumerate(
        zip(got, expected, strict=True)
    ):
        assert pos == want_pos, f"step {k}"
        r, c = pos
        view = world.image[2 * r : 2 * r + 10, 2 * c : 2 * c + 10]
        np.testing.assert_array_equal(sensors, contrast_normalise(center_surround(view)))
        assert sensors.max() == 1.0
        assert reward == pytest.approx(want_reward, abs=1e-12), f"step {k}"
    assert world.image.shape == (20, 20)


@pytest.mark.parametrize("name", ["image1d", "image2d"])
def test_every_fixation_looks_different(name):
    """No two positions give the same sensors, so the task is solvable from the sensors alone."""
    task = make(name)
    world = task.world
    cells = np.stack(np.meshgrid(*(np.arange(n) for n in world.SHAPE), indexing="ij"), -1).reshape(
        -1, len(world.SHAPE)
    )
    s = np.array([task.preprocess.sensors({"view": world.view_at(c)}) for c in cells])
    assert s.shape == (len(cells), 50) and s.min() >= 0.0 and s.max() <= 1.0
    dist = np.linalg.norm(s[:, None] - s[None], axis=2) + np.eye(len(cells)) * 9
    assert dist.min() > 0.3


def test_the_image_is_the_same_in_every_process():
    np.testing.assert_array_equal(make("image2d").world.image, make("image2d").world.image)


@pytest.mark.parametrize("name", SUITE, ids=SUITE)
def test_same_seed_same_trajectory_other_seed_other(name):
    def trajectory(seed):
        task = make(name)
        agent = RandomAgent(task.preprocess.n_sensors, task.preprocess.n_actions, seed=1)
        obs = task.world.reset(seed=seed)
        out = []
        for _ in range(200):
            sensors, reward = task.preprocess.sensors(obs), task.reward.reward(obs)
            out.append((tuple(obs["position"]), tuple(sensors), reward))
            obs = task.world.step(task.preprocess.command(agent.step(sensors, reward)))
        return out

    assert trajectory(5) == trajectory(5)
    assert trajectory(5) != trajectory(6)


def test_grid_oracles_follow_the_rules():
    grid1d = oracle_for("grid1d")
    steps = np.array([1, 2, 3, 4, -1, -2, -3, -4])
    for p in range(9):  # one step straight to cell 3, the shortest way round the ring
        want = (3 - p + 4) % 9 - 4
        assert grid1d({"position": np.array([p])}) @ steps == want
    ms = make("grid1d_ms").oracle
    moves = {p: ms({"position": np.array([p])}) @ np.array([1, -1]) for p in range(9)}
    assert moves == {0: 1, 1: 1, 2: 1, 3: 0, 4: -1, 5: -1, 6: -1, 7: -1, 8: 1}  # never through 8
    noise = make("grid1d_noise").oracle
    assert [noise({"position": np.array([p])}) @ np.array([1, -1]) for p in range(3)] == [1, 0, -1]


@pytest.mark.parametrize("name", SUITE, ids=SUITE)
def test_oracle_beats_random(name):
    steps = 2000
    task = make(name)
    oracle = oracle_for(name, task)
    obs = task.world.reset(seed=0)
    rewards = []
    for _ in range(steps):
        rewards.append(task.reward.reward(obs))
        action = oracle(obs)
        assert (
            action.shape == (task.preprocess.n_actions,) and action.min() >= 0 and action.max() <= 1
        )
        obs = task.world.step(task.preprocess.command(action))
    oracle_score = float(np.mean(rewards[-steps // 4 :]))
    task = make(name)
    agent = RandomAgent(task.preprocess.n_sensors, task.preprocess.n_actions, seed=0)
    random_score = float(run_inprocess(task, agent, steps, seed=0)[-steps // 4 :].mean())
    assert oracle_score > random_score + 0.5, (
        f"{name}: oracle {oracle_score:.3f}, random {random_score:.3f}"
    )
    assert oracle_score > 0.7
