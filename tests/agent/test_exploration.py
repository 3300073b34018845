import numpy as np
import pytest

from agent_proc.exploration import Exploration, Mode
from agent_proc.params import AgentParams


def _modes(exploration: Exploration, rewards: np.ndarray, seed: int = 0) -> list[tuple[Mode, int]]:
    rng = np.random.default_rng(seed)
    return [exploration.draw(rng, float(r)) for r in rewards]


def test_an_agent_living_at_its_worst_reward_holds_random_actions_for_a_while():
    e = Exploration(3, AgentParams(restless_probability=0.05, restless_steps=20.0))
    modes = _modes(e, np.full(20000, -0.01))
    assert e.dissatisfaction == pytest.approx(1.0, abs=1e-3)
    explored = np.array([m is Mode.EXPLORE for m, _ in modes])
    channels = np.array([c for _, c in modes])
    assert set(channels[explored].tolist()) == {0, 1, 2}
    # runs of one held channel: a start every ~20 deliberate steps, each held ~20 steps
    starts = explored[1:] & (~explored[:-1] | (channels[1:] != channels[:-1]))
    held = explored.sum() / max(1, starts.sum())
    assert 12 < held < 30
    assert 0.3 < explored.mean() < 0.7


def test_a_satisfied_agent_does_not_explore():
    e = Exploration(3, AgentParams(restless_probability=0.05))
    # mostly positive rewards with a rare worst one: the average is not negative
    rewards = np.where(np.arange(20000) % 100 == 0, -1.0, 0.5)
    modes = _modes(e, rewards)
    assert e.dissatisfaction == 0.0
    assert all(m is Mode.DELIBERATE for m, _ in modes)


def test_an_agent_far_from_its_worst_rarely_explores():
    # CartPole-like: 0 most steps, -1 now and then: the average is far from the worst
    e = Exploration(2, AgentParams(restless_probability=0.05))
    rewards = np.where(np.arange(20000) % 200 == 0, -1.0, 0.0)
    modes = _modes(e, rewards)
    assert e.dissatisfaction < 0.02
    assert sum(m is Mode.EXPLORE for m, _ in modes) < 100


def test_state_restores_a_held_action_exactly():
    p = AgentParams(restless_probability=0.5, restless_steps=50.0)
    a = Exploration(3, p)
    _modes(a, np.full(300, -0.01))
    b = Exploration(3, p)
    b.load_state(a.state())
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    assert [a.draw(rng_a, -0.01) for _ in range(200)] == [b.draw(rng_b, -0.01) for _ in range(200)]


def test_off_by_parameter():
    e = Exploration(3, AgentParams(restless_probability=0.0))
    assert all(m is Mode.DELIBERATE for m, _ in _modes(e, np.full(5000, -0.01)))
