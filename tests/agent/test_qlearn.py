import numpy as np
import pytest

from agent_proc.agents import AGENTS, make_agent
from agent_proc.qlearn import QLearner
from agent_proc.random_agent import RandomAgent
from schemas.interface import Interface


def _chain(agent, length=10, steps=20000):
    """A line of cells: action 1 moves up, 0 down; the top pays +1 and starts over."""
    cell, reward, goals = 0, 0.0, []
    for _ in range(steps):
        sensors = np.eye(length)[cell]
        action = int(agent.step(sensors, reward).argmax())
        if cell == length - 1:
            cell, reward = 0, 0.0
            goals.append(1)
            continue
        goals.append(0)
        cell = max(cell + (1 if action == 1 else -1), 0)
        reward = 1.0 if cell == length - 1 else 0.0
    return np.array(goals)


def test_qlearn_learns_a_chain_world():
    late = _chain(QLearner(10, 2, seed=0))[-2000:].sum()
    chance = _chain(RandomAgent(10, 2, seed=0))[-2000:].sum()
    assert late > 4 * chance
    assert late > 2000 / 10 * 0.5  # the best is a goal per 10 steps; it explores 10% of the time


def test_the_update_is_the_textbook_one():
    agent = QLearner(2, 2, seed=0, alpha=0.5, gamma=0.9, epsilon=0.0)
    a = agent.step(np.array([1.0, 0.0]), 0.0).argmax()
    agent.step(np.array([0.0, 1.0]), 1.0)
    assert agent.q[0, a] == pytest.approx(0.5 * (1.0 + 0.9 * 0.0))


def test_qlearn_is_a_registered_agent_and_refuses_bad_parameters():
    assert AGENTS["qlearn"] == "agent_proc.qlearn:QLearner"
    agent = make_agent("qlearn", Interface(3, 2), seed=1)
    out = agent.step(np.array([1.0, 0.0, 0.0]), 0.0)
    assert out.sum() == 1.0 and set(out) <= {0.0, 1.0}
    for bad in ({"alpha": 0.0}, {"gamma": 1.0}, {"epsilon": 1.5}):
        with pytest.raises(ValueError, match="out of range"):
            QLearner(3, 2, **bad)
    with pytest.raises(ValueError, match="at least one action"):
        QLearner(3, 0)
