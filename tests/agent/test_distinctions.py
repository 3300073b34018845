"""Distinctions: a created feature joins the situation where it tells apart aliased states.

The cue task (`world_procs/recall/cue.py`, a suite task) is the issue's "a task where only a
created feature separates two states that need different actions": a cue (A or B) shows, then a
`go` step that looks the same after either, and only the action that matches the cue is
rewarded. A situation is the sensed state, so `go` is one situation and no plan over situations
does better than chance; the created features of the `go` step's inputs hold the cue step's
features, and the one the distinction finder picks splits it.
"""

from __future__ import annotations

import numpy as np
import pytest

from agent_proc.agent import Agent
from agent_proc.agents import make_agent
from agent_proc.distinctions import DistinctionFinder
from agent_proc.params import AgentParams
from agent_proc.situations import Situations
from world_procs.inprocess import run_inprocess
from world_procs.registry import make

CUE_STEPS = 12_000
SEEDS = range(5)


def cue_run(seed: int, steps: int = CUE_STEPS, **params) -> tuple[Agent, float]:
    """The cue task: its agent, and the share of `go` steps in the last quarter it got right.

    The world's seed is 100 + `seed` (the agent's is `seed`).
    """
    task = make("cue")
    agent = make_agent("becca", task.interface(), seed=seed, **params)
    outcomes = run_inprocess(task, agent, steps, seed=100 + seed)[2::3]  # the result steps
    return agent, float(np.mean(outcomes[-len(outcomes) // 4 :] == 1.0))


def test_only_a_created_feature_tells_the_cue_apart_and_with_it_the_agent_follows_the_cue():
    with_distinctions, without = [], []
    for seed in SEEDS:
        agent, hit = cue_run(seed)
        with_distinctions.append(hit)
        assert agent.distinctions.inputs, f"seed {seed}: no distinction was chosen"
        assert all(i >= agent.n_base for i in agent.distinctions.inputs)  # created features only
        assert agent.situations.n_distinctions == len(agent.distinctions.inputs)
        blind, hit = cue_run(seed, max_distinctions=0)
        without.append(hit)
        assert not blind.distinctions.inputs
    assert max(without) < 0.6, without  # chance: the go step is one situation
    assert np.mean(with_distinctions) > 0.9 and min(with_distinctions) > 0.8, with_distinctions


def test_a_distinction_survives_the_checkpoint_and_the_restored_agent_acts_the_same():
    agent, _ = cue_run(0, steps=6000)
    assert agent.distinctions.inputs
    restored = Agent.from_bytes(agent.to_bytes())
    assert restored.distinctions.inputs == agent.distinctions.inputs
    rng = np.random.default_rng(7)
    for t in range(300):
        sensors = np.zeros(4)
        sensors[int(rng.integers(2)) if t % 3 == 0 else t % 3 + 1] = 1.0
        reward = float(rng.choice([-1.0, 0.0, 1.0]))
        assert np.array_equal(agent.step(sensors, reward), restored.step(sensors, reward))
    assert agent.to_bytes() == restored.to_bytes()


def finder(samples: int = 200, split: float = 8.0) -> DistinctionFinder:
    params = AgentParams(distinction_samples=samples, distinction_split=split)
    return DistinctionFinder(n_causes=2, n_base=3, capacity=8, params=params)


def test_a_feature_that_splits_the_surprises_is_chosen_once_and_then_left_to_settle():
    find, rng = finder(), np.random.default_rng(0)
    chosen = []
    for _ in range(3000):
        features = np.zeros(5)
        features[1] = float(rng.random() < 0.5)
        features[3] = float(rng.random() < 0.5)  # noise
        reward = 1.0 if features[1] else -1.0  # one situation, one cause: aliased by feature 1
        if (c := find.record(0, 0, reward, features)) is not None:
            chosen.append(c)
    assert chosen == [3 + 1]  # input index: n_base + feature
    assert find.record(1, 0, 1.0, np.zeros(5)) is None  # a pair's first reward only starts it


@pytest.mark.parametrize("kind", ["coin", "rare"])
def test_chance_rewards_choose_no_distinction(kind):
    find, rng = finder(), np.random.default_rng(1)
    for _ in range(20_000):
        features = (rng.random(5) < [0.5, 0.5, 0.05, 0.02, 0.9]).astype(float)
        if kind == "coin":  # a slippery move: the outcome is chance
            reward = float(rng.choice([-1.0, 1.0]))
        else:  # a rare large loss (a cliff), now and then beside a rare feature
            reward = -1.0 if rng.random() < 0.01 else -0.01
        assert find.record(int(rng.integers(3)), int(rng.integers(2)), reward, features) is None


def test_a_distinction_channel_splits_a_state_only_where_it_is_on():
    table = Situations(3, AgentParams())
    go = np.array([0.0, 0.0, 1.0])
    assert table.match(go, np.array([1.0, 0.0])) == (0, True)
    assert table.match(go, np.array([0.0, 0.0])) == (0, False)  # no channel in use yet
    table.add_distinction()
    assert table.match(go, np.array([0.0, 0.0])) == (0, False)
    assert table.match(go, np.array([1.0, 0.0])) == (1, True)
    assert table.match(go, np.array([1.0, 1.0])) == (1, False)  # only the first channel is used
    restored = Situations(3, AgentParams())
    restored.load_state(table.state())
    assert restored.n_distinctions == 1
    assert restored.match(go, np.array([1.0])) == (1, False)
