"""The Gymnasium bridge: space mappings, refusals, reward scaling, transparent resets, oracles,
`gym:` task ids in the registry and launch files, and one short run over the bus."""

from __future__ import annotations

import json
import logging
import os
import subprocess

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the Gymnasium bridge needs gymnasium")
from gymnasium import spaces  # noqa: E402
from mujoco_runs import BECCA, ROOT  # noqa: E402
from test_conformance import check_task  # noqa: E402

from agent_proc.random_agent import RandomAgent  # noqa: E402
from launch.launchfile import LaunchError, default_spec, new_run_id  # noqa: E402
from schemas.keys import validate_name  # noqa: E402
from world_procs.gym import (  # noqa: E402
    ACTIVE_THRESHOLD,
    ActionMapping,
    GymEnvNotFound,
    ObsMapping,
    RewardScale,
    UnmappableSpace,
    make_gym_task,
)
from world_procs.inprocess import run_inprocess  # noqa: E402
from world_procs.registry import TaskNotFound, check, make  # noqa: E402


def test_discrete_observation_is_one_hot():
    m = ObsMapping(spaces.Discrete(5, start=2))
    assert m.size == 1 and m.n_sensors == 5
    s = m.sensors(m.arrays(4), episode_start=0.0)
    np.testing.assert_array_equal(s, [0, 0, 1, 0, 0, 0])  # value 4 is category 2; flag last
    assert m.sensor_names[0] == "obs=2"


def test_box_observation_is_binned_per_element_with_given_bounds():
    box = spaces.Box(np.array([0.0, -np.inf]), np.array([1.0, np.inf]), dtype=np.float64)
    m = ObsMapping(box, bins=4, bounds=[(0.0, 1.0), (-2.0, 2.0)], names=["a", "b"])
    assert m.n_sensors == 8 and m.sensor_names[:2] == ["a_bin0", "a_bin1"]
    s = m.sensors(m.arrays(np.array([0.3, 5.0])), episode_start=1.0)
    # 0.3 falls in bin 1 of [0, 1]; 5.0 is past the range: the last bin.
    np.testing.assert_array_equal(s, [0, 1, 0, 0, 0, 0, 0, 1, 1])
    s = m.sensors(m.arrays(np.array([1.0, -9.0])), episode_start=0.0)
    np.testing.assert_array_equal(s, [0, 0, 0, 1, 1, 0, 0, 0, 0])


def test_unbounded_box_without_bounds_warns_and_uses_the_fallback():
    with pytest.warns(UserWarning, match="infinite bounds"):
        m = ObsMapping(spaces.Box(-np.inf, np.inf, (2,)), bins=[2, 3])
    assert m.n_sensors == 5


def test_tuple_and_dict_observations_concatenate_their_parts():
    t = spaces.Tuple((spaces.Discrete(3), spaces.Box(0.0, 1.0, (1,)), spaces.MultiBinary(2)))
    m = ObsMapping(t, bins=2)
    assert m.size == 4 and m.n_sensors == 3 + 2 + 2
    s = m.sensors(m.arrays((1, np.array([0.9]), np.array([1, 0]))), 0.0)
    np.testing.assert_array_equal(s, [0, 1, 0, 0, 1, 1, 0, 0])
    d = ObsMapping(spaces.Dict({"k": spaces.Discrete(2), "v": spaces.MultiDiscrete([2, 3])}))
    assert d.n_sensors == 2 + 5
    np.testing.assert_array_equal(
        d.sensors(d.arrays({"k": 1, "v": np.array([0, 2])}), 0.0), [0, 1, 1, 0, 0, 0, 1, 0]
    )


@pytest.mark.parametrize(
    "space",
    [spaces.Text(5), spaces.Graph(node_space=spaces.Discrete(3), edge_space=None)],
    ids=["Text", "Graph"],
)
def test_unmappable_observation_space_is_refused_naming_it(space):
    with pytest.raises(UnmappableSpace, match=type(space).__name__):
        ObsMapping(space)
    with pytest.raises(UnmappableSpace, match=type(space).__name__):
        ObsMapping(spaces.Tuple((space,)))  # a Tuple of nothing else maps to no sensor


def test_a_graph_inside_a_tuple_is_refused():
    graph = spaces.Graph(node_space=spaces.Discrete(3), edge_space=None)
    with pytest.raises(UnmappableSpace, match="Graph"):
        ObsMapping(spaces.Tuple((spaces.Discrete(2), graph)))


def test_a_text_part_of_a_dict_is_dropped_with_a_log_line_naming_it(caplog):
    space = spaces.Dict({"note": spaces.Text(8), "cell": spaces.Discrete(3)})
    with caplog.at_level(logging.INFO, logger="world_procs.gym.spaces"):
        m = ObsMapping(space)
    assert m.dropped == ["note (Text)"] and m.n_sensors == 3
    assert any("note (Text)" in r.getMessage() for r in caplog.records)
    s = m.sensors(m.arrays({"note": "hello", "cell": 2}), 0.0)
    np.testing.assert_array_equal(s, [0, 0, 1, 0])


def test_unmappable_action_spaces_are_refused():
    with pytest.raises(UnmappableSpace, match="Text"):
        ActionMapping(spaces.Text(4))
    with pytest.raises(UnmappableSpace, match="infinite bounds"):
        ActionMapping(spaces.Box(-np.inf, np.inf, (1,)))


def test_discrete_actions_strongest_channel_wins_and_none_active_gives_the_default():
    a = ActionMapping(spaces.Discrete(3, start=1), default_action=1)
    assert a.n_channels == 3
    assert a.command(np.array([0.2, 0.9, 0.5]))[0] == 2
    assert a.command(np.zeros(3))[0] == 2  # default offset 1 from start 1
    assert a.command(np.full(3, ACTIVE_THRESHOLD))[0] == 2  # not above the threshold
    assert a.to_gym(a.command(np.array([1.0, 0, 0]))) == 1
    np.testing.assert_array_equal(a.channels_for(3), [0, 0, 1])


def test_box_actions_are_discretised_into_levels():
    a = ActionMapping(spaces.Box(-2.0, 2.0, (2,)))
    assert a.n_channels == 10
    ch = np.zeros(10)
    ch[4] = 1.0  # element 0: the top level
    ch[5] = 0.7  # element 1: the bottom level
    np.testing.assert_allclose(a.command(ch), [2.0, -2.0])
    np.testing.assert_allclose(a.command(np.zeros(10)), [0.0, 0.0])  # none active: 0
    assert a.to_gym(a.command(ch)).dtype == np.float32


def test_reward_scale_maps_into_unit_range():
    s = RewardScale(scale=0.05, offset=0.0, terminated_bonus=0.0)
    assert s(20.0, False) == 1.0 and s(-1.0, False) == pytest.approx(-0.05)
    assert s(-100.0, False) == -1.0  # clipped
    cp = RewardScale(1.0, -1.0, -1.0)  # CartPole: balancing 0, falling -1
    assert cp(1.0, False) == 0.0 and cp(1.0, True) == -1.0
    fl = make("gym:FrozenLake-v1").reward.scale  # goal +1, hole -1
    assert fl(1.0, True) == 1.0 and fl(0.0, True) == -1.0 and fl(0.0, False) == 0.0


def test_episodes_reset_transparently_inside_the_world():
    task = make_gym_task("FrozenLake-v1", is_slippery=False)
    obs = task.world.reset(seed=0)
    assert obs["episode_start"][0] == 1 and task.reward.reward(obs) == 0.0
    # From the start (0): down, down, right, right, down, right reaches the goal (15).
    left, down, right, up = (np.eye(4)[i] for i in range(4))
    for a in (down, down, right, right, down):
        obs = task.world.step(task.preprocess.command(a))
        assert obs["episode_start"][0] == 0 and obs["terminated"][0] == 0
    obs = task.world.step(task.preprocess.command(right))
    assert int(obs["obs"][0]) == 15 and obs["terminated"][0] == 1
    assert task.reward.reward(obs) == 1.0  # the reward stays with the state that earned it
    obs = task.world.step(task.preprocess.command(up))  # ignored: the world resets
    assert obs["episode_start"][0] == 1 and int(obs["obs"][0]) == 0
    assert task.reward.reward(obs) == 0.0
    assert task.preprocess.sensors(obs)[-1] == 1.0  # the agent sees the new episode start
    task.world.close()


def test_truncation_resets_too():
    task = make("gym:CartPole-v1")
    obs = task.world.reset(seed=1)
    ends = 0
    for _ in range(600):  # the oracle balances until the 500-step time limit
        if obs["truncated"][0]:
            ends += 1
            assert task.reward.reward(obs) == 0.0  # truncation is not failure
        obs = task.world.step(task.preprocess.command(task.oracle(obs)))
    assert ends == 1


@pytest.mark.parametrize("name", ["gym:FrozenLake-v1", "gym:Blackjack-v1", "gym:Pendulum-v1"])
def test_gym_tasks_conform(name):
    """The registry's conformance check, on a suite env, a Tuple one and a Box-action one."""
    check_task(name, seed=3)


@pytest.mark.parametrize("name", ["gym:FrozenLake-v1", "gym:CliffWalking-v1"])
def test_oracle_beats_random(name):
    def oracle_rewards():
        task = make(name)
        obs = task.world.reset(seed=0)
        out = []
        for _ in range(2000):
            out.append(task.reward.reward(obs))
            obs = task.world.step(task.preprocess.command(task.oracle(obs)))
        return np.array(out)

    task = make(name)
    pre = task.preprocess
    rnd = run_inprocess(task, RandomAgent(pre.n_sensors, pre.n_actions, seed=0), 2000, seed=0)
    assert oracle_rewards().mean() > rnd.mean() + 0.05


def test_unknown_gym_id_suggests_the_closest():
    with pytest.raises(GymEnvNotFound, match="did you mean gym:FrozenLake-v1"):
        make("gym:FrozenLak-v1")
    with pytest.raises(TaskNotFound, match="did you mean gym:CartPole-v1"):
        check("gym:CartPol-v1")
    check("gym:LunarLander-v3")  # registered in gymnasium, not in TASKS: fine


def test_launch_accepts_gym_ids_and_makes_key_safe_run_ids():
    spec = default_spec("gym:Acrobot-v1", agent="random", steps=10)
    assert spec.task == "gym:Acrobot-v1" and spec.run.startswith("gym-Acrobot-v1-")
    validate_name("run", new_run_id("gym:phys2d/CartPole-v1"))
    with pytest.raises(LaunchError, match="did you mean gym:Taxi-v4"):
        default_spec("gym:Taxi-v9")


@pytest.mark.slow
def test_short_bus_run_of_a_gym_world():
    r = subprocess.run(
        [*BECCA, "run", "gym:FrozenLake-v1"]
        + ["--agent", "random", "--steps", "200", "--json", "--no-progress", "--quiet"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["task"] == "gym:FrozenLake-v1" and summary["rewards_received"] == 200
    assert summary["rejected"] and not any(any(c.values()) for c in summary["rejected"].values())


def test_no_active_channel_on_an_env_without_a_no_op_draws_a_seeded_random_action():
    """CartPole has no "do nothing": an idle agent must not push one way forever."""
    from world_procs.gym import RANDOM_ACTION

    def idle_run(seed):
        task = make("gym:CartPole-v1")
        command = task.preprocess.command(np.zeros(task.preprocess.n_actions))
        assert command["action"][0] == RANDOM_ACTION
        task.world.reset(seed=seed)
        pushes = []
        for _ in range(60):
            before = task.world.env.unwrapped.state[1]
            task.world.step(command)
            pushes.append(float(task.world.env.unwrapped.state[1] - before) > 0)
        task.world.close()
        return pushes

    pushes = idle_run(4)
    assert 10 < sum(pushes) < 50, "an idle agent should push both ways about equally"
    assert pushes == idle_run(4)


def test_the_interface_says_whether_no_active_channel_leaves_the_world_alone():
    from schemas.interface import Interface
    from world_procs.registry import interface

    assert interface("gym:CartPole-v1").idle_action is False  # no no-op: a random push
    assert interface("gym:MountainCar-v0").idle_action is True  # the no-push action
    assert interface("grid1d").idle_action is True
    iface = interface("gym:CartPole-v1")
    assert Interface.from_wire(iface.to_wire()) == iface
    assert make("gym:CartPole-v1").interface().idle_action is False  # also from a made world
