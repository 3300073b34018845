"""The MuJoCo worlds arm1d and quad3d: models, controllers, seeds, oracles, and whole runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the MuJoCo worlds need mujoco (uv add mujoco==4.0.1)")

from agent_proc.random_agent import RandomAgent  # noqa: E402
from world_procs import arm1d, quad3d, quad_grid  # noqa: E402
from world_procs.mujoco_util import physics_steps  # noqa: E402
from world_procs.registry import make  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
_SCRIPT = Path(sys.executable).with_name("becca")
BECCA = (
    [str(_SCRIPT)]
    if _SCRIPT.is_file()
    else [sys.executable, "-c", "from launch.cli import main; main()"]
)


def command(step, effort: float = 0.0) -> dict:
    return {"step": np.asarray(step, dtype=np.int64), "effort": np.array([effort])}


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
    world = quad3d.Quad3DWorld()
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
    world = quad3d.Quad3DWorld(gust_force_std=3 * quad3d.GUST_FORCE_STD)
    obs = world.reset(seed=7)
    rng = np.random.default_rng(7)
    for _ in range(60):
        obs = world.step(command(rng.integers(-1, 2, 3)))
        np.testing.assert_array_equal(obs["position"], obs["target"])
        assert np.isfinite(obs["xyz"]).all() and np.abs(obs["attitude"][0]) > 0.8  # < 37 degrees


@pytest.mark.parametrize(
    "world_cls", [arm1d.Arm1DWorld, quad3d.Quad3DWorld], ids=["arm1d", "quad3d"]
)
def test_seeds_reproduce_and_differ(world_cls):
    def run(seed):
        world = world_cls()
        obs = world.reset(seed=seed)
        rng = np.random.default_rng(0)
        n = len(obs["target"])
        out = []
        for _ in range(8):
            obs = world.step(command(rng.integers(-1, 2, n)))
            out.append(np.concatenate([obs["position"], obs["velocity"]]))
        world.close()
        world.close()
        return np.array(out)

    np.testing.assert_array_equal(run(3), run(3))
    assert any(not np.array_equal(run(3), run(s)) for s in (4, 5, 6))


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


@pytest.mark.parametrize("name", ["arm1d", "quad3d"])
def test_oracle_beats_random(name):
    task = make(name)
    pre = task.preprocess
    rnd = RandomAgent(pre.n_sensors, pre.n_actions, seed=0)
    for seed in (0, 1):
        oracle = _score(task, lambda obs, r: task.oracle(obs), 40, seed)
        chance = _score(task, lambda obs, r: rnd.step(pre.sensors(obs), r), 40, seed)
        assert oracle > 0.95 and oracle > chance + 0.5, (oracle, chance)


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize("name", ["arm1d", "quad3d"])
def test_becca_run_completes(name):
    args = ["run", name, "--agent", "random", "--steps", "100", "--json", "--no-progress"]
    proc = subprocess.Popen(
        [*BECCA, *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 0, f"becca {' '.join(args)} exited {proc.returncode}:\n{err}"
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["world"] == name and summary["rewards_received"] == 100
    assert -1.0 <= summary["score"] <= 1.0
