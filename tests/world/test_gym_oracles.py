"""Each Gymnasium oracle reaches its environment's known level, through the bridge.

Every oracle runs as the suite runs it (`inprocess.rollout`, the raw observation in, action
channels out, a Box action through the bridge's levels) for a fixed seed, and each test asserts
the level that environment's datasheet or the literature gives for a good policy: Acrobot's
goal in well under 100 steps, Pendulum swung up and held from every random start, the
continuous mountain car at the flag in under 100 steps, Blackjack's optimal strategy (Sutton
and Barto's Figure 5.2) losing about 4 % a hand, and the toy-text value-iteration oracles never
falling in a hole or off the cliff.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

pytest.importorskip("gymnasium", reason="the Gymnasium oracles need gymnasium")

from world_procs.gym import ActionMapping  # noqa: E402
from world_procs.gym.oracles import blackjack_policy  # noqa: E402
from world_procs.inprocess import Step, oracle_policy, rollout  # noqa: E402
from world_procs.registry import make  # noqa: E402


@dataclass
class Run:
    """What an oracle's run gave: mapped rewards, events, and each finished episode."""

    rewards: np.ndarray = field(default_factory=lambda: np.zeros(0))
    events: dict[str, int] = field(default_factory=dict)
    lengths: list[int] = field(default_factory=list)
    """Steps of each episode that ended (terminated or truncated), in order."""
    terminated: list[bool] = field(default_factory=list)
    """Whether each of those episodes terminated (rather than ran out of time)."""
    raw: list[list[float]] = field(default_factory=list)
    """The raw rewards of each of those episodes."""


def _oracle_run(name: str, steps: int, seed: int = 0) -> Run:
    task = make(name)
    run = Run(events=dict.fromkeys(task.reward.event_names, 0))
    episode: list[float] = []

    def on_step(s: Step) -> None:
        for n, happened in zip(task.reward.event_names, task.reward.events(s.obs), strict=True):
            run.events[n] += int(happened)
        if s.obs["episode_start"][0]:
            episode.clear()
            return
        episode.append(float(s.obs["reward"][0]))
        if s.obs["terminated"][0] or s.obs["truncated"][0]:
            run.lengths.append(len(episode))
            run.terminated.append(bool(s.obs["terminated"][0]))
            run.raw.append(list(episode))

    with task:
        run.rewards = rollout(task, steps, seed, act=oracle_policy(task.oracle), on_step=on_step)
    return run


def test_acrobot_oracle_reaches_the_line_in_well_under_100_steps():
    run = _oracle_run("gym:Acrobot-v1", 3000)
    assert len(run.lengths) >= 25 and all(run.terminated), "every episode reaches the goal"
    assert np.mean(run.lengths) < 95, run.lengths
    assert run.events["goals"] == len(run.lengths)
    assert run.rewards.mean() > 0.001  # the good-policy estimate; random: -0.0099


def test_pendulum_oracle_swings_up_and_balances_from_random_starts():
    run = _oracle_run("gym:Pendulum-v1", 2000)
    assert len(run.lengths) == 9 and set(run.lengths) == {200}  # the time limit ends each
    for raw in run.raw:  # held upright (cost < 0.1) for the last half of every episode
        assert min(raw[100:]) > -0.1, min(raw[100:])
    returns = [sum(raw) for raw in run.raw]
    assert np.mean(returns) > -200, returns  # good policies: about -150
    assert run.rewards.mean() > -0.06  # the estimate -0.05; every level held: >= -0.37
    assert run.events["upright"] > 1000


def test_mountaincar_continuous_oracle_reaches_the_flag_in_under_100_steps():
    run = _oracle_run("gym:MountainCarContinuous-v0", 2000)
    assert len(run.lengths) >= 20 and all(run.terminated)
    assert max(run.lengths) < 100, run.lengths
    assert run.events["flags"] == len(run.lengths)
    costs = [-sum(raw[:-1]) for raw in run.raw]  # 0.1 per step at full force: under 10 a trip
    assert max(costs) < 10.0
    assert run.rewards.mean() > 0.009  # a goal (+1) every ~80 steps, less the action cost


def test_blackjack_oracle_is_sutton_and_bartos_optimal_strategy():
    """Figure 5.2 of Sutton and Barto (2018), the game Gymnasium's Blackjack-v1 plays."""
    policy = blackjack_policy()
    for dealer in range(1, 11):  # ace is 1
        low = 2 <= dealer <= 6
        for total in range(4, 22):
            hard_stick = (
                total >= 17 or (13 <= total <= 16 and low) or (total == 12 and 4 <= dealer <= 6)
            )
            assert policy[total, dealer, 0] == (not hard_stick), (total, dealer, "hard")
        for total in range(12, 22):
            soft_stick = total >= 19 or (total == 18 and 2 <= dealer <= 8)
            assert policy[total, dealer, 1] == (not soft_stick), (total, dealer, "soft")


def test_blackjack_oracle_loses_about_four_percent_a_hand():
    run = _oracle_run("gym:Blackjack-v1", 6000)
    hands = run.events["wins"] + run.events["losses"] + run.events["draws"]
    assert hands == len(run.lengths) > 2000
    per_hand = (run.events["wins"] - run.events["losses"]) / hands
    assert -0.09 < per_hand < 0.0, per_hand  # optimal: -0.043 (standard error here 0.02)
    assert run.rewards.mean() > -0.03  # the estimate -0.02; always sticking: -0.093


@pytest.mark.parametrize(
    ("name", "falls"),
    [("gym:FrozenLake8x8-v1", "holes"), ("gym:CliffWalkingSlippery-v1", "falls")],
)
def test_slippery_value_iteration_oracles_never_fall(name, falls):
    run = _oracle_run(name, 3000)
    assert run.events[falls] == 0
    assert run.events["goals"] >= 20
    assert run.rewards.mean() > 0.004  # the oracles: +0.0088 and +0.0057


def test_a_box_action_oracle_turns_on_the_nearest_level():
    from gymnasium import spaces

    amap = ActionMapping(spaces.Box(-2.0, 2.0, (2,)))  # levels -2, -1, 0, 1, 2 per element
    channels = amap.channels_for(np.array([0.6, -7.0]))
    np.testing.assert_array_equal(channels, [0, 0, 0, 1, 0, 1, 0, 0, 0, 0])
    np.testing.assert_allclose(amap.command(channels), [1.0, -2.0])
