"""Prediction and deliberative action selection (the paper's planning), with goals.

Working memory seeds predictions: the contexts of the entries that share its head (the
attended feature) are matched against it (`Model.predict`).
Each entry's value is what its effect would bring: the goals it reaches (bounded at 1) summed
boundedly with how much better its reward value is than a bar. The bar is the current reward
(as in the 2012 code), or, where not acting has led somewhere worse than the present, what not
acting leads to: in CartPole the reward is 0 until the pole falls, so no transition ever beat
the present and the agent never balanced; comparing with the entries whose cause is the
attended feature, not an action, lets it pick the push that delays the fall. One transition,
chosen for both similarity and value, wins: its cause becomes a goal, and a goal on an action
channel is executed at magnitude 1. Goals on features carry plans over several steps: next
step, transitions whose effects reach those features gain value.
"""

from __future__ import annotations

import numpy as np

from .mathops import bounded_sum, bounded_sum_scalar
from .model import Model, Prediction
from .params import AgentParams

__all__ = ["Deliberation"]

PASSIVE_MATCH_POWER = 2
"""Power of context similarity in the weights of not acting's value (see `Deliberation.bar`):
contexts that share the attended feature are seldom less than ~0.6 similar, so plain similarity
let loosely matching contexts blur the value; squared, FrozenLake's mean normalised score over
seeds 0-9 rose from 0.43 to 0.53."""


class Deliberation:
    """Goals over features and the choice of one transition per step."""

    def __init__(self, action_slice: slice, capacity: int, params: AgentParams) -> None:
        """Starts with no goals, over `capacity` features, actions in `action_slice`."""
        self.params = params
        self.action_slice = action_slice
        self.goals = np.zeros(capacity)
        self.keep = 1.0 - params.goal_decay
        """Fraction of a goal kept per step while its feature is inactive."""
        self._kept = np.zeros(capacity)
        self.chosen = -1
        """Entry chosen at the last deliberation (-1: none), for stats."""

    def decay_goals(self, features: np.ndarray, n: int) -> None:
        """Goals fade, and are cleared in proportion as their features become active."""
        kept = np.subtract(1.0, features[:n], out=self._kept[:n])
        kept *= self.keep
        self.goals[:n] *= kept

    def bar(
        self, entries: np.ndarray, similarity: np.ndarray, reward: float, model: Model
    ) -> float:
        """What a transition must promise: the reward just received, or what not acting brings.

        The bar drops below the reward only where not acting leads somewhere worse. Not acting
        is valued by the `entries` (headed by the attended feature) whose cause is that feature
        rather than an action, each weighted by its context's `similarity` to working memory
        (to `PASSIVE_MATCH_POWER`) and by log(count + 1), so one chance visit weighs little.
        """
        cause = model.cause[entries]
        passive = (cause < self.action_slice.start) | (cause >= self.action_slice.stop)
        weight = similarity[passive] ** PASSIVE_MATCH_POWER * np.log1p(
            model.count[entries[passive]]
        )
        total = float(weight.sum())
        if total <= 0.0:
            return reward
        return min(reward, float(weight @ model.value[entries[passive]]) / total)

    def choose(self, prediction: Prediction, n: int, reward: float, model: Model) -> int | None:
        """Picks the best transition for working memory; returns an action or None.

        Args:
            prediction: Working memory matched against the entries headed by the attended
                feature (`Model.predict`).
            n: Features in use.
            reward: The reward just received (see `bar`).
            model: The transition table.

        Returns:
            The index of the action channel to execute at magnitude 1, or None.
        """
        self.chosen = -1
        entries = prediction.entries
        if entries.size == 0:
            return None
        p = self.params
        similarity = model.similarity(prediction, entries)
        improvement = model.value[entries] - self.bar(entries, similarity, reward, model)
        goals = self.goals
        goal_nz = goals[:n].nonzero()[0]
        if goal_nz.size:
            reached = goals[goal_nz] @ model.effects[goal_nz[:, None], entries]
            np.minimum(reached, 1.0, out=reached)
            value = bounded_sum(reached, improvement)
        else:
            value = improvement
        # Similarity and distance are never negative, so only entries of positive value can win.
        promising = (value > 0.0).nonzero()[0]
        if promising.size == 0:
            return None
        chances = entries[promising]
        votes = value[promising] * similarity[promising]
        if goal_nz.size:
            votes *= (1.0 - goals[model.cause[chances]]) ** p.goal_distance_power
        best = int(votes.argmax())
        if votes[best] <= 0.0:
            return None
        self.chosen = int(chances[best])
        cause = int(model.cause[self.chosen])
        start, stop = self.action_slice.start, self.action_slice.stop
        if start <= cause < stop:
            goals[cause] = 0.0
            return cause - start
        gain = min(float(value[promising[best]]), 1.0) * p.goal_gain
        goals[cause] = bounded_sum_scalar(float(goals[cause]), gain)
        return None
