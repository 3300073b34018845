"""The reward process's ledger: the run summary's score, sums and digest come from it."""

import hashlib

import numpy as np
import pytest

from agent_proc.random_agent import RandomAgent
from world_procs.inprocess import run_inprocess
from world_procs.nodes.reward import RewardLedger
from world_procs.registry import make


def booked(rewards, steps):
    ledger = RewardLedger()
    ledger.steps = steps
    for k, r in enumerate(rewards):
        ledger.add(k, float(r))
    return ledger.stats()


@pytest.mark.parametrize("steps", [1, 3, 4, 7, 100, 501])
def test_score_is_the_mean_of_the_last_quarter(steps):
    rewards = np.random.default_rng(steps).uniform(-1, 1, steps)
    st = booked(rewards, steps)
    quarter = max(1, steps // 4)
    assert st["score"] == pytest.approx(rewards[-quarter:].mean())
    assert st["rewards"] == steps
    assert st["reward_sum"] == pytest.approx(rewards.sum())


def test_digest_is_sha256_of_little_endian_doubles():
    rewards = run_inprocess(make("grid1d"), RandomAgent(9, 8, seed=2), 300, seed=2)
    st = booked(rewards, 300)
    assert st["reward_digest"] == hashlib.sha256(rewards.astype("<f8").tobytes()).hexdigest()


def test_no_score_before_the_run_is_complete():
    st = booked([1.0] * 9, 10)
    assert st["score"] is None and st["rewards"] == 9


def test_recent_mean_follows_the_last_hundred():
    st = booked([0.0] * 100 + [1.0] * 100, 200)
    assert st["recent_mean_reward"] == 1.0
    assert RewardLedger().stats()["recent_mean_reward"] == 0.0


def test_empty_ledger():
    st = RewardLedger().stats()
    assert st["rewards"] == 0 and st["score"] is None
    assert st["reward_digest"] == hashlib.sha256().hexdigest()
