"""MuJoCo worlds: arm1d and quad3d (models, controllers, seeds), and all of them (oracles, runs).

The robot worlds' own tests (arm3d, handeye, visual_search) are in test_mujoco_robots.py.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the MuJoCo worlds need mujoco (uv add mujoco==4.0.1)")

from mujoco_runs import assert_seeds_reproduce_and_differ, becca, command, summary  # noqa: E402

from agent_proc.random_agent import RandomAgent  # noqa: E402
from world_procs.mujoco import arm1d  # noqa: E402
from world_procs.mujoco.physics import physics_steps  # noqa: E402
from world_procs.registry import make  # noqa: E402
from world_procs.vehicle import quad3d, quad_grid  # noqa: E402


def test_step_ratio_is_checked():
    assert physics_steps(0.3, 0.002) == 150
    assert physics_steps(1.0, 0.01) == 100
    with pytest.raises(ValueError, match="integer multiple.*control_timestep=0.301"):
        physics_steps(0.301, 0.002)
    with pytest.raises(ValueError, match="integer multiple"):
        arm1d.Arm1DWorld(control_timestep=0.001)
    with pytest.raises(ValueError, match="integer multiple"):
        quad3d.Quad3DWorld(control_timestep=0.015)


def test_models_load_and_step():
    arm = arm1d.Arm1DPhysics()
    arm.reset(0.0)
    arm.step(1.0, 50)
    assert 0.0 < arm.angle <= 1.0 and np.isfinite(arm.velocity)
    quad = quad3d.Quad3DPhysics()
    assert quad.mass == pytest.approx(1.0) and quad.mix.shape == (4, 4)
    start = quad_grid.cell_to_position((1, 1, 0))
    quad.reset(start)
    for _ in range(20):
        quad.step()  # rotors at hover thrust: it stays put
    np.testing.assert_allclose(quad.position, start, atol=1e-3)
    np.testing.assert_allclose(quad.quaternion, [1, 0, 0, 0], atol=1e-6)


def test_arm_reaches_every_position_in_one_agent_step():
    world = arm1d.Arm1DWorld()
    obs = world.reset(seed=0)
    # every pair of positions, each move at most two positions (one command)
    for goal in [0, 2, 4, 3, 1, 0, 1, 3, 4, 2, 0, 4]:
        while int(obs["target"][0]) != goal:
            step = int(np.clip(goal - int(obs["target"][0]), -2, 2))
            obs = world.step(command([step]))
            assert obs["position"][0] == obs["target"][0], obs
            assert abs(obs["angle"][0] - arm1d.POSITION_ANGLES[obs["target"][0]]) < 0.05
        obs = world.step(command([0]))
        assert obs["position"][0] == goal and abs(obs["velocity"][0]) < 0.05


def test_quad_reaches_every_cell_in_one_agent_step():
    world = quad3d.Quad3DWorld(relocate_probability=0.0)
    obs = world.reset(seed=1)
    cells = [(i, j, k) for k in range(2) for j in range(3) for i in range(3)]
    moves = [np.array([1, 1, 1]), np.array([-1, -1, -1])]  # all three axes at once, both ways
    for cell in cells:
        while not np.array_equal(obs["target"], cell):
            step = np.clip(np.array(cell) - obs["target"], -1, 1)
            moves.append(step)
            obs = world.step(command(step))
            np.testing.assert_array_equal(obs["position"], obs["target"])
            off = obs["xyz"] - quad_grid.cell_to_position(obs["target"])
            assert np.abs(off).max() < 0.25, (obs["target"], off)
    for step in moves[:2]:
        obs = world.step(command(step))
        np.testing.assert_array_equal(obs["position"], obs["target"])
    assert np.abs(obs["velocity"]).max() < 1.0


def test_quad_stays_in_its_cell_under_random_moves_and_gusts():
    world = quad3d.Quad3DWorld(gust_force_std=3 * quad3d.GUST_FORCE_STD, relocate_probability=0)
    obs = world.reset(seed=7)
    rng = np.random.default_rng(7)
    for _ in range(60):
        obs = world.step(command(rng.integers(-1, 2, 3)))
        np.testing.assert_array_equal(obs["position"], obs["target"])
        assert np.isfinite(obs["xyz"]).all() and np.abs(obs["attitude"][0]) > 0.8  # < 37 degrees


def _relocations(world: quad3d.Quad3DWorld, steps: int) -> tuple[int, set[tuple[int, ...]]]:
    """Holds the quad still for `steps`; counts the steps that put it elsewhere, and its cells."""
    obs = world.reset(seed=3)
    visited, relocations = {tuple(obs["position"].tolist())}, 0
    for _ in range(steps):
        before = obs["target"]
        obs = world.step(command([0, 0, 0]))  # no move: only a relocation changes the cell
        if not np.array_equal(obs["target"], before):
            relocations += 1  # put at rest at the centre of its new commanded cell
            np.testing.assert_array_equal(obs["position"], obs["target"])
            np.testing.assert_allclose(obs["xyz"], quad_grid.cell_to_position(obs["target"]))
            assert not obs["velocity"].any() and world.controller.integral == [0.0, 0.0, 0.0]
        visited.add(tuple(obs["position"].tolist()))
    return relocations, visited


def test_quad_is_relocated_now_and_then_to_any_cell():
    def world(p: float) -> quad3d.Quad3DWorld:  # one physics step an agent step: quick
        return quad3d.Quad3DWorld(control_timestep=0.01, relocate_probability=p)

    steps = 1000
    relocations, _ = _relocations(world(quad3d.RELOCATE_PROBABILITY), steps)
    expected = steps * quad3d.RELOCATE_PROBABILITY * 17 / 18  # 1 in 18 lands where it was
    assert expected / 2 < relocations < expected * 2
    _, visited = _relocations(world(1.0), 200)
    assert len(visited) == 18
    assert _relocations(world(0.0), 50) == (0, {(2, 0, 0)})
    with pytest.raises(ValueError, match="relocate_probability must lie in"):
        world(1.5)


def test_quad3d_oracle_plans_for_the_relocations():
    oracle = make("quad3d").oracle
    calm = quad_grid.grid_oracle()
    for cell in oracle.cells:  # the same way to the rewarded cell, valued lower
        np.testing.assert_array_equal(oracle.action_for(cell), calm.action_for(cell))
    assert (oracle.value < calm.value).all()


@pytest.mark.parametrize(
    "world_cls", [arm1d.Arm1DWorld, quad3d.Quad3DWorld], ids=["arm1d", "quad3d"]
)
def test_seeds_reproduce_and_differ(world_cls):
    assert_seeds_reproduce_and_differ(world_cls, ("position", "velocity"))


def test_grid_conversions():
    cell = np.array([2, 0, 1])
    pos = quad_grid.cell_to_position(cell)
    np.testing.assert_allclose(pos, [2.0, 0.0, 2.0])
    np.testing.assert_array_equal(quad_grid.position_to_cell(pos + 0.4), cell)
    np.testing.assert_array_equal(quad_grid.position_to_cell([9.0, -9.0, -9.0]), [2, 0, 0])
    ned = quad_grid.enu_to_ned([1.0, 2.0, 3.0])  # 1 m east, 2 m north, 3 m up
    np.testing.assert_allclose(ned, [2.0, 1.0, -3.0])  # 2 m north, 1 m east, 3 m down
    np.testing.assert_allclose(quad_grid.ned_to_enu(ned), [1.0, 2.0, 3.0])
    pre = quad_grid.QuadGridPreprocess()
    s = pre.sensors({"position": cell})
    assert s.tolist() == [0, 0, 1, 1, 0, 0, 0, 1] and len(pre.sensor_names) == 8
    c = pre.command(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]))  # +x, -x cancel; +y
    assert c["step"].tolist() == [0, 1, 0] and c["effort"][0] == 3.0


def test_grid_rules_run_as_a_lattice_world_and_share_the_family():
    rules = quad_grid.QuadGridRules()
    obs = rules.reset(seed=0)
    obs = rules.step(command([1, 1, 1], 3.0))
    assert obs.keys() == rules.obs_spec.keys() and obs["position"].shape == (3,)
    assert quad3d.Quad3DWorld.family == quad_grid.FAMILY == make("quad3d").interface().family


def _score(task, policy, steps: int, seed: int) -> float:
    obs = task.world.reset(seed=seed)
    rewards = []
    for _ in range(steps):
        reward = task.reward.reward(obs)
        rewards.append(reward)
        obs = task.world.step(task.preprocess.command(policy(obs, reward)))
    return float(np.mean(rewards[steps // 2 :]))


ORACLE_BARS = {
    "arm1d": (0.95, 0.5),
    "quad3d": (0.8, 0.5),  # a relocation (1 step in 20) costs it a step or two
    "arm3d": (0.8, 0.3),
    "handeye": (0.8, 0.3),
    "visual_search": (0.8, 0.3),
}
"""Per world, the oracle's least score and its least lead over chance (40 steps, second half)."""


@pytest.mark.parametrize("name", list(ORACLE_BARS))
def test_oracle_beats_random(name):
    least, margin = ORACLE_BARS[name]
    task = make(name)
    pre = task.preprocess
    rnd = RandomAgent(pre.n_sensors, pre.n_actions, seed=0)
    for seed in (0, 1):
        oracle = _score(task, lambda obs, r: task.oracle(obs), 40, seed)
        chance = _score(task, lambda obs, r: rnd.step(pre.sensors(obs), r), 40, seed)
        assert oracle > least and oracle > chance + margin, (oracle, chance)


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize(
    ("name", "steps"), [("arm1d", 100), ("quad3d", 100), ("arm3d", 40), ("handeye", 40)]
)
def test_becca_run_completes(name, steps):
    args = ["run", name, "--agent", "random", "--steps", str(steps), "--json", "--no-progress"]
    result = summary(becca(args))
    assert result["task"] == name and result["rewards_received"] == steps
    assert -1.0 <= result["score"] <= 1.0
