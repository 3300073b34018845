"""grid1d's rules: rewards, energy cost, summed steps, the ring, random jumps, seeding."""

import numpy as np
import pytest

from agent_proc.random_agent import RandomAgent
from world_procs.inprocess import run_inprocess
from world_procs.lattice.grid1d import (
    ENERGY_COST,
    JUMP_PROBABILITY,
    N_POSITIONS,
    PUNISH_POSITION,
    REWARD_POSITION,
    STEP_SIZES,
    Grid1DPreprocess,
    Grid1DReward,
    Grid1DWorld,
)
from world_procs.registry import make


def obs(position, effort=0.0):
    return {"position": np.array([position], dtype=np.int64), "effort": np.array([effort])}


def command(step, effort=0.0):
    return {"step": np.array([step], dtype=np.int64), "effort": np.array([effort])}


def action(**channels):
    """An action vector from channel names like p2=1 (step+2) or m3=0.5 (step-3)."""
    names = Grid1DPreprocess.action_names
    out = np.zeros(len(names))
    for key, value in channels.items():
        out[names.index(f"step{'+' if key[0] == 'p' else '-'}{key[1:]}")] = value
    return out


def world_at(position, jump_probability=0.0):
    """A world without jumps, moved to `position` by ordinary commands."""
    world = Grid1DWorld(jump_probability=jump_probability)
    start = int(world.reset(seed=0)["position"][0])
    got = int(world.step(command((position - start) % N_POSITIONS))["position"][0])
    assert got == position
    return world


def test_constants_are_the_papers():
    assert N_POSITIONS == 9
    assert (REWARD_POSITION, PUNISH_POSITION) == (3, 8)
    assert ENERGY_COST == 0.01 and JUMP_PROBABILITY == 0.1
    assert STEP_SIZES.tolist() == [1, 2, 3, 4, -1, -2, -3, -4]


class TestReward:
    @pytest.mark.parametrize(
        "position,expected", [(3, 1.0), (8, -1.0)] + [(p, 0.0) for p in (0, 1, 2, 4, 5, 6, 7)]
    )
    def test_reward_by_position(self, position, expected):
        assert Grid1DReward().reward(obs(position)) == expected

    @pytest.mark.parametrize("effort", [1.0, 2.0, 4.0, 10.0])
    def test_energy_cost_per_unit_of_effort(self, effort):
        r = Grid1DReward()
        assert r.reward(obs(0, effort)) == pytest.approx(-0.01 * effort)
        assert r.reward(obs(3, effort)) == pytest.approx(1.0 - 0.01 * effort)

    def test_reward_clipped_to_minus_one(self):
        assert Grid1DReward().reward(obs(8, 4.0)) == -1.0
        assert Grid1DReward(energy_cost=1.0).reward(obs(0, 5.0)) == -1.0

    def test_reward_is_a_python_float(self):
        assert type(Grid1DReward().reward(obs(3))) is float


class TestPreprocess:
    @pytest.mark.parametrize("channel", range(8))
    def test_each_action_channel_steps_by_its_size(self, channel):
        a = np.zeros(8)
        a[channel] = 1.0
        cmd = Grid1DPreprocess().command(a)
        assert cmd["step"].tolist() == [int(STEP_SIZES[channel])]
        assert cmd["effort"].tolist() == [abs(float(STEP_SIZES[channel]))]

    def test_several_active_actions_add_up(self):
        cmd = Grid1DPreprocess().command(action(p1=1, p3=1))
        assert cmd["step"][0] == 4 and cmd["effort"][0] == 4.0
        cmd = Grid1DPreprocess().command(action(p4=1, m1=1))
        assert cmd["step"][0] == 3 and cmd["effort"][0] == 5.0

    def test_opposite_actions_cancel_but_still_cost_energy(self):
        cmd = Grid1DPreprocess().command(action(p2=1, m2=1))
        assert cmd["step"][0] == 0 and cmd["effort"][0] == 4.0
        assert Grid1DReward().reward(obs(0, cmd["effort"][0])) == pytest.approx(-0.04)

    def test_all_actions_on(self):
        cmd = Grid1DPreprocess().command(np.ones(8))
        assert cmd["step"][0] == 0 and cmd["effort"][0] == 20.0

    def test_no_action_no_step_no_cost(self):
        cmd = Grid1DPreprocess().command(np.zeros(8))
        assert cmd["step"][0] == 0 and cmd["effort"][0] == 0.0

    def test_partial_actions_are_weighted(self):
        cmd = Grid1DPreprocess().command(action(p4=0.5, m1=0.25))
        assert cmd["step"][0] == 2  # round(2 - 0.25)
        assert cmd["effort"][0] == pytest.approx(2.25)

    def test_command_conforms_to_world_spec(self):
        cmd = Grid1DPreprocess().command(action(p3=1))
        for name, spec in Grid1DWorld.command_spec.items():
            spec.validate(cmd[name])

    @pytest.mark.parametrize("position", range(9))
    def test_sensors_are_one_hot(self, position):
        s = Grid1DPreprocess().sensors(obs(position))
        assert s.shape == (9,) and s.sum() == 1.0 and s[position] == 1.0

    def test_names(self):
        p = Grid1DPreprocess()
        assert p.n_sensors == 9 and p.n_actions == 8
        assert p.sensor_names[0] == "position_0" and p.action_names[:2] == ("step+1", "step+2")
        assert p.action_names[4] == "step-1"


class TestWorld:
    @pytest.mark.parametrize(
        "start,step,end",
        [(8, 1, 0), (8, 2, 1), (0, -1, 8), (2, -4, 7), (5, 4, 0), (4, 13, 8), (1, -10, 0)],
    )
    def test_ring_wraps_around(self, start, step, end):
        world = world_at(start)
        assert world.step(command(step))["position"][0] == end

    def test_step_reports_effort_in_obs(self):
        world = world_at(0)
        o = world.step(command(2, effort=2.0))
        assert o["position"][0] == 2 and o["effort"][0] == 2.0

    def test_reset_obs_has_no_effort_and_conforms(self):
        o = Grid1DWorld().reset(seed=5)
        assert o["effort"][0] == 0.0 and 0 <= o["position"][0] < 9
        for name, spec in Grid1DWorld.obs_spec.items():
            spec.validate(o[name])
        assert o.keys() == Grid1DWorld.obs_spec.keys()

    def test_reset_start_position_varies_with_seed(self):
        starts = {int(Grid1DWorld().reset(seed=s)["position"][0]) for s in range(50)}
        assert len(starts) >= 7

    def test_without_jumps_position_only_moves_by_command(self):
        world = world_at(4)
        for _ in range(500):
            assert world.step(command(0))["position"][0] == 4

    def test_random_jump_rate(self):
        """With a standing command, the position changes when a jump lands elsewhere: p·8/9."""
        world = Grid1DWorld()
        position = int(world.reset(seed=1234)["position"][0])
        n, changes, landed = 20_000, 0, np.zeros(9)
        for _ in range(n):
            new = int(world.step(command(0))["position"][0])
            if new != position:
                changes += 1
                landed[new] += 1
            position = new
        expected = JUMP_PROBABILITY * 8 / 9
        sigma = np.sqrt(expected * (1 - expected) / n)
        assert abs(changes / n - expected) < 5 * sigma, (changes / n, expected)
        assert landed.min() > 0.5 * landed.mean()  # jumps land anywhere on the ring

    def test_always_jumping_is_uniform(self):
        world = Grid1DWorld(jump_probability=1.0)
        world.reset(seed=3)
        counts = np.bincount(
            [int(world.step(command(0))["position"][0]) for _ in range(9000)], minlength=9
        )
        assert counts.min() > 800 and counts.max() < 1200

    @pytest.mark.parametrize("p", [-0.1, 1.5])
    def test_jump_probability_must_be_a_probability(self, p):
        with pytest.raises(ValueError, match="jump_probability"):
            Grid1DWorld(jump_probability=p)

    def test_close_is_idempotent_and_world_is_a_context_manager(self):
        with Grid1DWorld() as world:
            world.reset(seed=0)
        world.close()
        world.close()


class TestSeeding:
    def test_same_seed_same_trajectory(self):
        a = run_inprocess(make("grid1d"), RandomAgent(9, 8, seed=4), 2000, seed=4)
        b = run_inprocess(make("grid1d"), RandomAgent(9, 8, seed=4), 2000, seed=4)
        np.testing.assert_array_equal(a, b)

    def test_world_seed_alone_fixes_the_world(self):
        cmds = [command(int(s)) for s in np.random.default_rng(0).integers(-4, 5, 300)]
        runs = []
        for _ in range(2):
            world = Grid1DWorld()
            runs.append(
                [int(world.reset(seed=9)["position"][0])]
                + [int(world.step(c)["position"][0]) for c in cmds]
            )
        assert runs[0] == runs[1]

    def test_different_seed_different_trajectory(self):
        a = run_inprocess(make("grid1d"), RandomAgent(9, 8, seed=4), 2000, seed=4)
        b = run_inprocess(make("grid1d"), RandomAgent(9, 8, seed=5), 2000, seed=5)
        assert not np.array_equal(a, b)

    def test_reset_restarts_the_trajectory(self):
        world = Grid1DWorld()
        first = [int(world.reset(seed=2)["position"][0])] + [
            int(world.step(command(1))["position"][0]) for _ in range(100)
        ]
        again = [int(world.reset(seed=2)["position"][0])] + [
            int(world.step(command(1))["position"][0]) for _ in range(100)
        ]
        assert first == again

    def test_random_agent_scores_near_chance(self):
        """A one-hot random walk: +1 and -1 cells equally likely, minus 2.5 effort on average."""
        r = run_inprocess(make("grid1d"), RandomAgent(9, 8, seed=0), 20_000, seed=0)
        assert r.min() >= -1.0 and r.max() <= 1.0
        assert r.mean() == pytest.approx(-0.025, abs=0.02)


def test_inprocess_pairs_reward_k_with_obs_k():
    """reward(0) comes from the reset observation, before any action."""
    task = make("grid1d")
    start = int(task.world.reset(seed=11)["position"][0])
    rewards = run_inprocess(make("grid1d"), RandomAgent(9, 8, seed=1), 1, seed=11)
    assert rewards[0] == Grid1DReward().reward(obs(start))
