"""The arbiter: deliberation acts; where its situations never settle, reaction gets turns too.

The paper runs reactive and deliberative action selection side by side and adds their actions.
Both choose whole causes at full strength here, so adding them would execute two; they take turns
instead, in blocks of `arbiter_block` steps. Deliberation (the planner over the situations) acts
first: on a task whose situations repeat it is the one that learns. A contest opens at the end
of the first block, once `CONTEST_AFTER` blocks have passed, in which at least
`CONTEST_NOVELTY` of the steps made a new situation: the table deliberation plans over keeps
growing, so its optimism about each new row's causes never ends. Reaction (the feature values,
`reaction.py`), which values a state never met by the features it shares with others, then acts
one block, whichever has the better record acts after it, and the other is checked again 1, 2,
4, 8, 16, ... blocks after reaction's first: ever more rarely, so a settled run spends few steps
on the worse one. A record is a running mean of the controller's blocks' mean rewards, halving
the weight of older blocks. Both go on learning from every step, whoever acts: the model counts
every transition, and the feature values learn off-policy (Q(lambda)), from the steps remembered
before the contest (`reaction.py`) and from every step after it opens.

Measured (`becca bench suite --in-process --seeds 5`: 30,000 steps, last quarter, seeds 0-4,
with reaction's step at 0.03; reaction off in brackets, `reaction=False`): Acrobot -0.0016
(-0.0088), Blackjack -0.0300 (-0.0559), grid1d_noise +0.778 (+0.588). Contests also open on
CartPole (-0.0044, the issue-14 table -0.003), Taxi (+0.0146, table +0.017), visual_search
(+0.977, table +0.984), and, with the step at 0.02, on two seeds each of Pendulum (seeds 0-1:
-0.131 and -0.203, against -0.204 and -0.276 without) and MountainCarContinuous (seeds 0 and 4:
+0.0001 and +0.0001, against -0.0001 and +0.0018). A first gate on the exploration's
dissatisfaction instead of novelty opened contests on MountainCar and lost (seed 0: -0.0078
against -0.0046).
"""

from __future__ import annotations

import enum

from .params import AgentParams

__all__ = ["Arbiter", "Controller"]

CONTEST_NOVELTY = 0.01
"""Share of a block's steps that found a new situation from which reaction is given its turns:
deliberation over situations cannot settle where they do not repeat. After block 5 (seed 0,
most new situations in one block): Acrobot 256, grid1d_noise 135, CartPole 49, Taxi 47,
Blackjack 13-18; MountainCar 4, FrozenLake8x8 1-4, CliffWalking, grid1d, grid2d and the arms
none."""
CONTEST_AFTER = 5
"""Blocks deliberation has to itself first: every task makes new situations while it is young
(MountainCar 25, 9, 10 and 6 in its first four blocks, none to 2 a block after)."""
RECENT_WEIGHT = 0.5
"""Weight of a controller's newest block in its record (older blocks fade by half each)."""


class Controller(enum.IntEnum):
    """Who chooses the step's cause."""

    DELIBERATION = 0
    """The planner over the model (`planner.py`, `deliberation.py`)."""
    REACTION = 1
    """The feature values (`reaction.py`)."""


class Arbiter:
    """Deliberation acts; where situations keep coming, it and reaction take turns by records."""

    def __init__(self, params: AgentParams) -> None:
        """Both controllers on (the default): deliberation first; one alone always acts."""
        self.block_steps = params.arbiter_block
        both = params.deliberation and params.reaction
        self.fixed = (
            None
            if both
            else (
                Controller.REACTION
                if params.reaction and not params.deliberation
                else Controller.DELIBERATION
            )
        )
        self.acting = self.fixed if self.fixed is not None else Controller.DELIBERATION
        self.contest = -1
        """Block at which the contest began (-1: not yet, deliberation acts)."""
        self.block = 0
        """Index of the current block."""
        self.left = self.block_steps
        """Steps left in the current block."""
        self.total = 0.0
        """Reward summed over the current block."""
        self.novel = 0
        """New situations found in the current block."""
        self.record = [0.0, 0.0]
        """Each controller's running mean of its blocks' mean rewards."""
        self.blocks = [0, 0]
        """Blocks each controller has acted in."""

    def step(self, reward: float, new_situation: bool) -> Controller:
        """Counts the reward of the step that ended; returns who acts now.

        Args:
            reward: The reward of the step that ended.
            new_situation: Whether this step's sensed state made a new situation.
        """
        if self.fixed is not None:
            return self.fixed
        self.total += reward
        self.novel += new_situation
        self.left -= 1
        if self.left > 0:
            return self.acting
        mean = self.total / self.block_steps
        a = int(self.acting)
        self.record[a] = (
            mean
            if self.blocks[a] == 0
            else (RECENT_WEIGHT * mean + (1.0 - RECENT_WEIGHT) * self.record[a])
        )
        self.blocks[a] += 1
        self.block += 1
        self.left = self.block_steps
        novelty = self.novel / self.block_steps
        self.total = 0.0
        self.novel = 0
        if self.contest < 0 and self.block >= CONTEST_AFTER and novelty >= CONTEST_NOVELTY:
            self.contest = self.block
        self.acting = self._next()
        return self.acting

    @property
    def contested(self) -> bool:
        """Whether reaction acts now or may act later, so must learn from every step."""
        return self.fixed is Controller.REACTION or self.contest >= 0

    @property
    def better(self) -> Controller:
        """The controller with the higher record (deliberation on a tie or untried reaction)."""
        if self.blocks[1] == 0:
            return Controller.DELIBERATION
        return Controller(int(self.record[1] > self.record[0]))

    def _next(self) -> Controller:
        if self.contest < 0:
            return Controller.DELIBERATION
        b = self.block - self.contest
        if b == 0:
            return Controller.REACTION
        if b & (b - 1) == 0:  # a power of two: check the other one
            return Controller(1 - int(self.better))
        return self.better

    def state(self) -> dict[str, object]:
        """What restores this arbiter exactly."""
        return {
            "acting": int(self.acting),
            "contest": self.contest,
            "block": self.block,
            "left": self.left,
            "total": self.total,
            "novel": self.novel,
            "record": list(self.record),
            "blocks": list(self.blocks),
        }

    def load_state(self, state: dict[str, object]) -> None:
        """Restores what `state()` returned."""
        self.acting = Controller(int(state["acting"]))  # type: ignore[call-overload]
        if self.fixed is not None:
            self.acting = self.fixed
        self.contest = int(state["contest"])  # type: ignore[call-overload]
        self.block = int(state["block"])  # type: ignore[call-overload]
        self.left = int(state["left"])  # type: ignore[call-overload]
        self.total = float(state["total"])  # type: ignore[arg-type]
        self.novel = int(state.get("novel", 0))  # type: ignore[call-overload]
        self.record = [float(v) for v in state["record"]]  # type: ignore[attr-defined]
        self.blocks = [int(v) for v in state["blocks"]]  # type: ignore[attr-defined]
