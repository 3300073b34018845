"""The arbiter: deliberation acts; where its situations never settle, reaction gets turns too.

The paper runs reactive and deliberative action selection side by side and adds their actions.
Both choose whole causes at full strength here, so adding them would execute two; they take turns
instead, in blocks of `arbiter_block` steps. Deliberation (the planner over the situations) acts
first: on a task whose situations repeat it is the one that learns. A contest opens at the end
of a block, once `CONTEST_AFTER` blocks have passed, in which the exploration's dissatisfaction
(`exploration.py`: the running reward at the worst seen) is at least `CONTEST_DISSATISFACTION`
and at least `CONTEST_NOVELTY` of the steps made a new situation: deliberation has found no way
out, and the table it plans over keeps growing. Reaction (the feature values, `reaction.py`)
then acts one block, whichever has the better record acts after it, and the other is checked
again 1, 2, 4, 8, 16, ... blocks after reaction's first: ever more rarely, so a settled run
spends few steps on the worse one. A record is a running mean of the controller's blocks' mean
rewards, halving the weight of older blocks. Both go on learning from every step, whoever acts:
the model counts every transition, the feature values learn off-policy (Q(lambda)).

Acrobot is the task this is for: its six readings make a new situation on most steps (3,500 in
30,000), deliberation's optimism about every new situation's causes never ends and its reward
stays near the worst (-0.0088 over seeds 0-4, random -0.0099). With the contest, seeds 0-3
score -0.0044, -0.0028, -0.0036 and -0.0093 (reaction lost seed 3's contest). Gated on
dissatisfaction alone, MountainCar opened contests too and lost (seed 0: -0.0078 against
-0.0046); its situations stop growing after 4 blocks, so with the novelty gate it opens none.
On seed 0 of the 17 tasks of the issue-14 suite no contest opens.
"""

from __future__ import annotations

import enum

from .params import AgentParams

__all__ = ["Arbiter", "Controller"]

CONTEST_DISSATISFACTION = 0.9
"""Dissatisfaction at a block's end from which reaction is given its turns: the model has found
no way out (the running reward sits at the worst seen)."""
CONTEST_NOVELTY = 0.01
"""Share of a block's steps that found a new situation from which reaction is given its turns:
deliberation over situations cannot settle where they do not repeat. Acrobot finds 11-450 a
block of 1,000 (seed 0, 15,000 steps); MountainCar, once 4 blocks in, 0-2; the lattice worlds
and the suite's discrete tasks none."""
CONTEST_AFTER = 5
"""Blocks deliberation has to itself first: MountainCar's restless swings find the flag in
them, and its dissatisfaction falls before any contest."""
RECENT_WEIGHT = 0.5
"""Weight of a controller's newest block in its record (older blocks fade by half each)."""


class Controller(enum.IntEnum):
    """Who chooses the step's cause."""

    DELIBERATION = 0
    """The planner over the model (`planner.py`, `deliberation.py`)."""
    REACTION = 1
    """The feature values (`reaction.py`)."""


class Arbiter:
    """Deliberation acts; once dissatisfied, it and reaction take turns in blocks by records."""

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

    def step(self, reward: float, dissatisfaction: float, new_situation: bool) -> Controller:
        """Counts the reward of the step that ended; returns who acts now.

        Args:
            reward: The reward of the step that ended.
            dissatisfaction: The exploration's dissatisfaction (`exploration.py`), 0 to 1.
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
        if (
            self.contest < 0
            and self.block >= CONTEST_AFTER
            and dissatisfaction >= CONTEST_DISSATISFACTION
            and novelty >= CONTEST_NOVELTY
        ):
            self.contest = self.block
        self.acting = self._next()
        return self.acting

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
