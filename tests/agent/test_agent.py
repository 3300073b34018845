import numpy as np
import pytest

import world_procs
from agent_proc import (
    Agent,
    AgentParams,
    CheckpointError,
    Interface,
    InterfaceMismatch,
    format_inspection,
    inspect_checkpoint,
)
from schemas.errors import BeccaError
from world_procs.inprocess import run_inprocess

GRID = world_procs.make("grid1d")
GRID_INTERFACE = dict(
    sensor_names=GRID.preprocess.sensor_names,
    action_names=GRID.preprocess.action_names,
    family="grid1d",
)


def _trained_agent(steps=1500, seed=3, **params):
    task = world_procs.make("grid1d")
    agent = Agent(9, 8, seed=seed, **GRID_INTERFACE, **params)
    run_inprocess(task, agent, steps, seed=seed)
    return agent


def _drive(agent, steps, seed=11):
    """Feeds a fixed random sensor/reward stream and returns the actions."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        sensors = np.zeros(agent.n_sensors)
        sensors[rng.integers(agent.n_sensors)] = 1.0
        out.append(agent.step(sensors, float(rng.uniform(-1, 1))))
    return np.array(out)


def test_step_returns_actions_in_unit_interval():
    agent = Agent(9, 8, seed=0)
    actions = _drive(agent, 300)
    assert actions.shape == (300, 8)
    assert actions.min() >= 0.0 and actions.max() <= 1.0
    assert actions.max() > 0.0  # it does act
    stats = agent.stats()
    assert stats["step"] == 300 and stats["model_entries"] > 0
    assert 0 <= stats["attended"] < 9  # never an action channel


def test_same_seed_same_actions_and_other_seed_differs():
    a = _drive(Agent(9, 8, seed=5), 400)
    b = _drive(Agent(9, 8, seed=5), 400)
    c = _drive(Agent(9, 8, seed=6), 400)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_a_step_in_three_parts_is_the_whole_step():
    """The agent process perceives, decides and reflects apart; it must be `step` exactly."""
    from agent_proc.agents import Stepwise
    from agent_proc.random_agent import RandomAgent

    task = world_procs.make("grid1d")
    whole = Agent(9, 8, seed=4, **GRID_INTERFACE)
    wanted = run_inprocess(task, whole, 3000, seed=4)
    parts = Agent(9, 8, seed=4, **GRID_INTERFACE)
    stepwise = Stepwise(parts)

    class InParts:  # the agent process's order: sensors, then reward, then after the action
        def step(self, sensors, reward):
            stepwise.perceive(sensors)
            action = stepwise.decide(reward)
            stepwise.reflect()
            return action

    np.testing.assert_array_equal(run_inprocess(task, InParts(), 3000, seed=4), wanted)
    assert parts.to_bytes() == whole.to_bytes()
    one_part, chance = Stepwise(RandomAgent(9, 8, seed=1)), RandomAgent(9, 8, seed=1)
    for _ in range(20):
        one_part.perceive(np.zeros(9))
        assert np.array_equal(one_part.decide(0.0), chance.step(np.zeros(9), 0.0))
        one_part.reflect()


def test_decide_needs_the_sensors_and_reflect_the_decision():
    agent = _trained_agent(steps=300)
    before = agent.to_bytes()
    with pytest.raises(ValueError, match="perceive the step's sensors first"):
        agent.decide(0.0)
    with pytest.raises(ValueError, match="decide the step's action first"):
        agent.reflect()
    assert agent.to_bytes() == before
    agent.perceive(np.eye(9)[2])
    with pytest.raises(ValueError, match="reward must be finite"):
        agent.decide(2.0)
    assert agent.decide(0.5).shape == (8,)
    agent.reflect()
    assert agent.step_count == 301


@pytest.mark.parametrize(
    ("sensors", "reward", "match"),
    [
        (np.zeros(8), 0.0, "expected 9 sensors"),
        (np.zeros((9, 1)), 0.0, "expected 9 sensors"),
        (np.full(9, np.nan), 0.0, "finite and lie in"),
        (np.full(9, 1.5), 0.0, "finite and lie in"),
        (np.full(9, -0.1), 0.0, "finite and lie in"),
        (np.zeros(9), 1.5, "reward must be finite"),
        (np.zeros(9), float("nan"), "reward must be finite"),
        (np.zeros(9), "x", "reward must be a number"),
        (["a"] * 9, 0.0, "sensors must be numeric"),
    ],
)
def test_bad_arguments_raise_and_leave_state_unchanged(sensors, reward, match):
    agent = _trained_agent(steps=300)
    before = agent.to_bytes()
    with pytest.raises(ValueError, match=match):
        agent.step(sensors, reward)
    assert agent.to_bytes() == before


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((0, 8), {}, "n_sensors"),
        ((9, 0), {}, "n_actions"),
        ((9, 8), {"sensor_names": ["a"]}, "sensor_names has 1 names"),
        ((9, 8), {"context_macth": 0.5}, "did you mean 'context_match'"),
        ((9, 8), {"context_match": 1.5}, "context_match must lie in"),
        ((9, 8), {"max_entries": 2}, "max_entries must be an integer"),
        ((9, 8), {"restless_steps": 0.5}, "restless_steps must be finite and >= 1"),
        ((9, 8), {"tie_tolerance": -1.0}, "tie_tolerance must be finite"),
        ((9, 8), {"restless_probability": 0.6, "explore_probability": 0.5}, "must not exceed 1"),
    ],
)
def test_bad_construction_is_refused(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        Agent(*args, **kwargs)


def test_params_dataclass_has_paper_defaults():
    p = AgentParams()
    assert (p.new_group_threshold, p.min_coactivity, p.plasticity_rate) == (0.3, 0.05, 1e-3)
    assert (p.max_plasticity, p.group_discount, p.new_feature_margin) == (0.1, 0.5, 0.3)
    assert p.min_input_size == 0.2


def test_checkpoint_round_trip_continues_identically(tmp_path):
    agent = _trained_agent()
    path = tmp_path / "agent.becca"
    agent.save(path)
    restored = Agent.load(path, expect_interface=Interface(9, 8, **GRID_INTERFACE))
    assert restored.step_count == agent.step_count
    assert restored.stats() == agent.stats()
    np.testing.assert_array_equal(_drive(restored, 500), _drive(agent, 500))
    assert not list(tmp_path.glob("*.tmp"))  # the atomic write left no temp file


def test_bytes_round_trip_and_model_growth_after_restore():
    agent = _trained_agent(steps=800)
    clone = Agent.from_bytes(agent.to_bytes())
    task_a, task_b = world_procs.make("grid1d"), world_procs.make("grid1d")
    ra = run_inprocess(task_a, agent, 1500, seed=9)
    rb = run_inprocess(task_b, clone, 1500, seed=9)
    np.testing.assert_array_equal(ra, rb)
    assert clone.to_bytes() == agent.to_bytes()


def test_truncated_and_corrupt_checkpoints_are_refused(tmp_path):
    data = _trained_agent(steps=300).to_bytes()
    truncated = tmp_path / "truncated.becca"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        Agent.load(truncated)
    flipped = bytearray(data)
    flipped[len(data) - 100] ^= 0xFF  # inside the payload's array bytes
    corrupt = tmp_path / "corrupt.becca"
    corrupt.write_bytes(bytes(flipped))
    with pytest.raises(CheckpointError, match="checksum mismatch"):
        Agent.load(corrupt)
    with pytest.raises(CheckpointError, match="not a BECCA agent checkpoint"):
        Agent.from_bytes(b"\x81\xa1a\x01")
    with pytest.raises(CheckpointError, match="cannot read"):
        Agent.load(tmp_path / "missing.becca")
    assert issubclass(CheckpointError, BeccaError)


def test_other_interface_is_refused_with_a_diff(tmp_path):
    agent = _trained_agent(steps=300)
    path = tmp_path / "agent.becca"
    agent.save(path)
    names = list(GRID.preprocess.sensor_names)
    names[4] = "elsewhere"
    with pytest.raises(InterfaceMismatch) as info:
        Agent.load(path, expect_interface={"n_sensors": 9, "n_actions": 8, "sensor_names": names})
    assert "sensor_names differ: [4] 'position_4' != 'elsewhere'" in str(info.value)
    with pytest.raises(InterfaceMismatch, match="n_actions: checkpoint has 8, expected 4"):
        Agent.load(path, expect_interface=Interface(9, 4))
    with pytest.raises(InterfaceMismatch, match="family: checkpoint has 'grid1d'"):
        agent.check_interface(9, 8, family="image1d")
    agent.check_interface(9, 8, GRID.preprocess.sensor_names, family="grid1d")  # matches


def test_inspect_checkpoint_reports_sizes(tmp_path):
    agent = _trained_agent(steps=600)
    path = tmp_path / "agent.becca"
    agent.save(path)
    info = inspect_checkpoint(path)
    assert info["step"] == 600
    assert info["interface"]["family"] == "grid1d"
    assert info["summary"]["model_entries"] == agent.model.size > 0
    assert info["params"] == AgentParams().to_dict()
    text = format_inspection(info)
    assert "steps trained     600" in text and "position_0" in text
    assert f"model entries     {agent.model.size:,}" in text


def test_feature_creator_builds_a_hierarchy_from_correlated_sensors():
    # two sensor pairs that always fire together, alternating: groups, then features (the
    # agent does not act, so no action channel joins the sensors' groups)
    agent = Agent(4, 2, seed=0, deliberation=False, reaction=False)
    patterns = np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0]])
    for k in range(6000):
        agent.step(patterns[k % 2], 0.0)
    stats = agent.stats()
    assert stats["groups_per_level"][0] >= 2
    assert stats["n_features"] >= 2
    assert agent.features.grouper.n_inputs == 6 + stats["n_features"]


def _random_policy_rewards(steps, seed):
    task = world_procs.make("grid1d")
    rng = np.random.default_rng(seed)
    obs = task.world.reset(seed=seed)
    rewards = np.empty(steps)
    for k in range(steps):
        rewards[k] = task.reward.reward(obs)
        action = np.zeros(8)
        action[rng.integers(8)] = 1.0
        obs = task.world.step(task.preprocess.command(action))
    return rewards


def test_agent_learns_grid1d_far_better_than_random():
    steps, seed = 8000, 0
    agent = Agent(9, 8, seed=seed)
    rewards = run_inprocess(world_procs.make("grid1d"), agent, steps, seed=seed)
    learned = rewards[-steps // 4 :].mean()
    random_level = _random_policy_rewards(steps, seed)[-steps // 4 :].mean()
    assert random_level < 0.05
    assert learned > random_level + 0.5, (learned, random_level)


def test_without_the_idle_cause_the_agent_always_acts():
    agent = Agent(9, 8, seed=0, idle_cause=False)
    actions = _drive(agent, 400)
    assert (actions.max(axis=1) == 1.0).all()
    assert agent.model.n_causes == 8
    idle = _drive(Agent(9, 8, seed=0), 400)
    assert (idle.max(axis=1) == 0.0).any()  # with it, not acting is sometimes the choice


def test_a_checkpoint_from_before_restlessness_loads_with_calm_exploration():
    from agent_proc import checkpoint as ckpt

    agent = _trained_agent(steps=300)
    payload = ckpt.unpack(agent.to_bytes())
    del payload["state"]["exploration"]
    older = Agent.from_bytes(ckpt.pack(payload))
    assert older.exploration.state() == {"average": 0.0, "worst": 0.0, "held": -1, "left": 0}
    assert older.step(np.zeros(9), 0.0).shape == (8,)
