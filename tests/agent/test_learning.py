"""Learning, asserted as behaviour with clear margins on fixed seeds (not exact scores).

Each test runs the agent the way the suite does (the one factory, the one loop) and checks it
beats the best trivial policy of the task (never acting, or any one action held, or chance)
by a margin, and does what the task's events say the task is. The runs a test compares are
independent, so they go two at a time in worker processes (`_side_by_side`).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from typing import TypeVar

import numpy as np

from agent_proc.agents import make_agent
from agent_proc.arbiter import Controller
from world_procs.inprocess import Step, rollout
from world_procs.registry import make


def _run(task_name: str, policy, steps: int, seed: int = 0, **params):
    """Last-quarter score and events of an agent (a name) or a held channel (an int, -1: idle)."""
    with make(task_name) as task:
        iface = task.interface()
        counts = np.zeros(len(task.reward.event_names), dtype=np.int64)
        first = steps - steps // 4

        def count(step: Step) -> None:
            if step.k >= first:
                counts[:] += np.asarray(task.reward.events(step.obs), dtype=np.int64)

        if isinstance(policy, str):
            agent = make_agent(policy, iface, seed=seed, **params)
            rewards = rollout(task, steps, seed, agent=agent, on_step=count)
        else:
            action = np.zeros(iface.n_actions)
            if policy >= 0:
                action[policy] = 1.0
            rewards = rollout(task, steps, seed, act=lambda o, i, r: action, on_step=count)
        events = dict(zip(task.reward.event_names, counts.tolist(), strict=True))
        return float(rewards[first:].mean()), events


T = TypeVar("T")


def _side_by_side(*runs: Callable[[], T]) -> list[T]:
    """What each run returns, two runs at a time in worker processes (they are independent)."""
    with ProcessPoolExecutor(2) as pool:
        return [job.result() for job in [pool.submit(run) for run in runs]]


def _trivial(task_name: str, steps: int) -> list[Callable[[], tuple[float, dict]]]:
    """Runs of the trivial policies: never acting, each action held, and chance."""
    n_actions = make(task_name).interface().n_actions
    return [partial(_run, task_name, c, steps) for c in [*range(-1, n_actions), "random"]]


def _best(runs: list[tuple[float, dict]]) -> float:
    """The best score among `runs`."""
    return max(score for score, _ in runs)


def test_cliffwalking_the_agent_walks_to_the_goal_and_never_falls():
    (score, events), *trivial = _side_by_side(
        partial(_run, "gym:CliffWalking-v1", "becca", 20_000),
        *_trivial("gym:CliffWalking-v1", 20_000),
    )
    assert events["goals"] >= 300 and events["falls"] == 0, events  # 13 steps a goal at best
    assert score > _best(trivial) + 0.04


def test_taxi_the_agent_delivers_where_qlearning_has_barely_started():
    (score, events), (q_score, q_events) = _side_by_side(
        partial(_run, "gym:Taxi-v4", "becca", 30_000),
        partial(_run, "gym:Taxi-v4", "qlearn", 30_000),
    )
    assert events["deliveries"] >= 200 and events["deliveries"] > 4 * q_events["deliveries"]
    assert score > q_score + 0.05


def test_grid2d_dc_the_agent_combines_a_row_and_a_column():
    (score, events), *trivial = _side_by_side(
        partial(_run, "grid2d_dc", "becca", 10_000), *_trivial("grid2d_dc", 10_000)
    )
    assert score > _best(trivial) + 0.5
    assert events["rewarded_cell"] > 20 * max(1, events["punished_cell"])


def test_mountaincar_the_restless_agent_reaches_the_flag_and_learns_to_swing():
    task = "gym:MountainCar-v0"
    (score, events), (calm, calm_events), *trivial = _side_by_side(
        partial(_run, task, "becca", 30_000, 1),
        partial(_run, task, "becca", 30_000, 1, restless_probability=0.0),
        *_trivial(task, 30_000),
    )
    assert events["flags"] >= 10, events  # holding no action, or any one, never gets there
    assert score > _best(trivial) + 0.002
    assert calm_events["flags"] == 0 and score > calm + 0.002  # without restlessness: no flag


def test_frozenlake8x8_retries_take_again_a_slippery_move_one_slide_condemned():
    # seed 4 with one try per cause: a move that once slid into a hole is never taken again,
    # and the agent walks the ones it kept into the holes beside them (91 falls a quarter)
    (score, events), (once, once_events) = _side_by_side(
        partial(_run, "gym:FrozenLake8x8-v1", "becca", 30_000, 4),
        partial(_run, "gym:FrozenLake8x8-v1", "becca", 30_000, 4, retry_scale=0.0),
    )
    assert score > 0.004 and events["goals"] > 50, events  # holding any move scores 0 at best
    assert score > once + 0.01 and events["holes"] < once_events["holes"], (events, once_events)


def _bandit(steps: int, seed: int, **params) -> float:
    """Mean reward of the last quarter where one number, 0.2 or 0.8 (give or take 0.05), says
    which of two actions pays: the two readings have one direction, so only magnitude parts them."""
    rng = np.random.default_rng(seed)
    agent = make_agent_for(1, 2, seed, **params)
    rewards = np.zeros(steps)
    x, reward = 0.2, 0.0
    for k in range(steps):
        action = agent.step(np.array([x]), reward)
        right = 0 if x < 0.5 else 1
        reward = 1.0 if action[right] == 1.0 and action[1 - right] == 0.0 else 0.0
        rewards[k] = reward
        x = (0.2 if rng.random() < 0.5 else 0.8) + rng.uniform(-0.05, 0.05)
    return float(rewards[-steps // 4 :].mean())


def make_agent_for(n_sensors: int, n_actions: int, seed: int, **params):
    from agent_proc import Agent

    return Agent(n_sensors, n_actions, seed=seed, **params)


def test_only_a_created_feature_tells_apart_two_states_that_need_different_actions():
    for seed in (0, 1):
        assert _bandit(3000, seed) > 0.9  # binned: two situations, each with its own action
        assert _bandit(3000, seed, scalar_bins=0) < 0.65  # by angle alone: one situation


def test_a_raw_continuous_position_is_binned_and_learned():
    (score, events), (blind, _), *trivial = _side_by_side(
        partial(_run, "grid1d_cont", "becca", 10_000),
        partial(_run, "grid1d_cont", "becca", 10_000, scalar_bins=0),
        *_trivial("grid1d_cont", 10_000),
    )
    floor = _best(trivial)
    assert score > floor + 0.5 and events["rewarded_cell"] > 10 * events["punished_cell"]
    assert blind < floor + 0.1  # the raw number is one situation: nothing to plan over


def test_acrobot_reaction_takes_over_where_situations_never_repeat(caplog):
    caplog.set_level("INFO", logger="agent_proc.agent")
    with ProcessPoolExecutor(1) as pool, make("gym:Acrobot-v1") as task:
        chance = pool.submit(_run, "gym:Acrobot-v1", "random", 30_000)  # beside the agent's run
        agent = make_agent("becca", task.interface(), seed=0)
        rewards = rollout(task, 30_000, 0, agent=agent)
        chance_score = chance.result()[0]
    arbiter = agent.arbiter
    assert arbiter.contest >= 0 and arbiter.acting is Controller.REACTION
    assert agent.reaction.capacity == 0  # what it remembered before the contest was replayed
    opened = [r.getMessage() for r in caplog.records if "reaction gets turns" in r.getMessage()]
    assert len(opened) == 1 and f"from the {arbiter.contest * 1000 - 1} steps" in opened[0]
    # deliberation's own blocks in the same run, the latest weighing most, against reaction's
    deliberate, react = arbiter.record
    assert react > deliberate + 0.003
    score = float(rewards[-7500:].mean())
    assert score > chance_score + 0.003
