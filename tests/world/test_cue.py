"""The cue task's datasheet: the oracle is always right, a held answer half the time, none never."""

from __future__ import annotations

import numpy as np

from world_procs.inprocess import oracle_policy, rollout
from world_procs.recall.cue import NO_ANSWER, RIGHT, WRONG
from world_procs.registry import make

STEPS = 3_000


def outcomes(act) -> np.ndarray:
    """The result steps' rewards of a run of `act` (a policy of the loop)."""
    rewards = rollout(make("cue"), STEPS, seed=3, act=act)
    assert not rewards[0::3].any() and not rewards[1::3].any()  # only a result step pays
    return rewards[2::3]


def test_the_oracle_answers_every_cue_right():
    task = make("cue")
    assert (outcomes(oracle_policy(task.oracle)) == RIGHT).all()


def test_a_held_answer_is_right_half_of_the_time_and_no_answer_never_pays():
    held = outcomes(lambda obs, inputs, reward: np.array([0.0, 1.0]))
    assert set(np.unique(held)) == {RIGHT, WRONG}
    assert 0.45 < np.mean(held == RIGHT) < 0.55  # the cues are drawn evenly
    assert (outcomes(lambda obs, inputs, reward: np.zeros(2)) == NO_ANSWER).all()
    assert (outcomes(lambda obs, inputs, reward: np.ones(2)) == NO_ANSWER).all()  # both: none


def test_the_go_step_looks_the_same_after_either_cue():
    task = make("cue")
    seen: dict[int, set[tuple[float, ...]]] = {0: set(), 1: set()}
    world, pre = task.world, task.preprocess
    obs = world.reset(seed=5)
    for _ in range(300):
        if int(obs["phase"][0]) == 1:
            seen[int(obs["cue"][0])].add(tuple(pre.sensors(obs)))
        obs = world.step(pre.command(np.zeros(2)))
    assert seen[0] == seen[1] == {(0.0, 0.0, 1.0, 0.0)}
