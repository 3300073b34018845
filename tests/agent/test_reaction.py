"""Reaction's feature values generalise to states never met; the arbiter gives it turns.

Reaction gets turns only once deliberation has found no way out, and whichever earns more acts.
"""

from __future__ import annotations

import numpy as np

from agent_proc.arbiter import Arbiter, Controller
from agent_proc.params import AgentParams
from agent_proc.reaction import REPLAY_STEPS, Reaction


def test_a_state_never_met_is_valued_by_the_features_it_shares():
    # Two sensed features x (0 or 1) and y (0 or 1): cause 1 pays when x is on, whatever y is.
    # Trained only on y = 0, the values must carry over to the states with y = 1.
    rng = np.random.default_rng(0)
    reaction = Reaction(4, 2, AgentParams(discount=0.5))
    reward = 0.0  # a reward comes with the state after the cause that earned it
    for _ in range(3000):
        x = int(rng.integers(2))
        sensed = np.array([x, 1 - x, 1.0, 0.0])  # x on/off, y = 0
        q = reaction.predict(sensed)
        cause = int(rng.integers(2))
        reaction.learn(reward, q, cause)
        reward = 1.0 if cause == x else 0.0
    for x in (0, 1):
        q = reaction.predict(np.array([x, 1 - x, 0.0, 1.0]))  # y = 1: never sensed
        assert int(q.argmax()) == x, q


def _bandit_steps(n: int) -> list[tuple[np.ndarray, float, int]]:
    """(sensors, reward, cause) of `n` steps of the bandit above."""
    rng = np.random.default_rng(1)
    steps, reward = [], 0.0
    for _ in range(n):
        x = int(rng.integers(2))
        cause = int(rng.integers(2))
        steps.append((np.array([x, 1 - x, 1.0, 0.0]), reward, cause))
        reward = 1.0 if cause == x else 0.0
    return steps


def test_remembered_steps_teach_what_learning_every_step_would():
    # Before the arbiter needs reaction it only remembers; its replay must learn the same values.
    steps = _bandit_steps(REPLAY_STEPS // 2)
    online, remembering = (Reaction(4, 2, AgentParams(discount=0.5)) for _ in range(2))
    for sensors, reward, cause in steps:
        online.learn(reward, online.predict(sensors), cause)
        remembering.remember(sensors, reward, cause)
    assert not remembering.weights.any()
    remembering.replay(lambda sensors: sensors)
    np.testing.assert_allclose(remembering.weights, online.weights, rtol=1e-12, atol=1e-15)
    assert remembering.remembered == 0


def test_only_the_latest_steps_are_remembered():
    steps = _bandit_steps(REPLAY_STEPS + 300)
    replayed, latest = (Reaction(4, 2, AgentParams(discount=0.5)) for _ in range(2))
    for sensors, reward, cause in steps:
        replayed.remember(sensors, reward, cause)
    for sensors, reward, cause in steps[-REPLAY_STEPS:]:
        latest.learn(reward, latest.predict(sensors), cause)
    replayed.replay(lambda sensors: sensors)
    np.testing.assert_allclose(replayed.weights, latest.weights, rtol=1e-12, atol=1e-15)


def test_a_restored_memory_replays_as_the_original(monkeypatch):
    # 250 steps into a memory of 100: the ring has wrapped; the restored copy must replay the same
    import agent_proc.reaction as reaction_module

    monkeypatch.setattr(reaction_module, "REPLAY_STEPS", 100)
    steps = _bandit_steps(250)
    original = Reaction(4, 2, AgentParams(discount=0.5))
    for sensors, reward, cause in steps[:200]:
        original.remember(sensors, reward, cause)
    restored = Reaction(4, 2, AgentParams(discount=0.5))
    restored.load_state(original.state())
    for reaction in (original, restored):
        for sensors, reward, cause in steps[200:]:
            reaction.remember(sensors, reward, cause)
        reaction.replay(lambda sensors: sensors)
    assert original.weights.any()
    np.testing.assert_array_equal(restored.weights, original.weights)
    latest = Reaction(4, 2, AgentParams(discount=0.5))
    for sensors, reward, cause in steps[150:]:
        latest.learn(reward, latest.predict(sensors), cause)
    np.testing.assert_allclose(original.weights, latest.weights, rtol=1e-12, atol=1e-15)


def test_where_situations_repeat_reaction_only_remembers():
    from agent_proc.agents import make_agent
    from world_procs.inprocess import rollout
    from world_procs.registry import make

    with make("grid1d") as task:
        agent = make_agent("becca", task.interface(), seed=0)
        rollout(task, 6000, 0, agent=agent)
    assert agent.arbiter.contest == -1 and agent.reaction.remembered == 6000
    assert not agent.reaction.weights.any()  # no learning step was spent on it


def test_deliberation_acts_alone_while_its_situations_repeat():
    arbiter = Arbiter(AgentParams(arbiter_block=500))
    # 1 new situation in 200 steps: below the contest's 1 % of a block
    acting = [arbiter.step(0.0, k % 200 == 0) for k in range(5000)]
    assert set(acting) == {Controller.DELIBERATION} and arbiter.contest == -1


def test_the_better_controller_acts_and_the_other_is_checked_ever_more_rarely():
    arbiter = Arbiter(AgentParams(arbiter_block=10))
    per_block = []
    for k in range(10 * 44):
        acting = arbiter.step(-0.01 if arbiter.acting is Controller.DELIBERATION else 0.0, True)
        if k % 10 == 9:
            per_block.append(acting)
    assert arbiter.contest == 5
    # the block after the contest opens is reaction's; it earns more, so it keeps the steps,
    # and deliberation is checked 1, 2, 4, 8, 16 and 32 blocks after reaction first acted
    checks = [b for b, c in enumerate(per_block, start=1) if c is Controller.DELIBERATION and b > 5]
    assert checks == [6, 7, 9, 13, 21, 37], checks


def test_one_controller_alone_always_acts():
    assert Arbiter(AgentParams(deliberation=False)).step(0.0, True) is Controller.REACTION
    alone = Arbiter(AgentParams(reaction=False))
    assert {alone.step(-1.0, True) for _ in range(3000)} == {Controller.DELIBERATION}
