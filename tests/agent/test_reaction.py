"""Reaction's feature values generalise to states never met; the arbiter gives it turns.

Reaction gets turns only once deliberation has found no way out, and whichever earns more acts.
"""

from __future__ import annotations

import numpy as np

from agent_proc.arbiter import Arbiter, Controller
from agent_proc.params import AgentParams
from agent_proc.reaction import Reaction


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
