"""Reactive action selection: the whole feature activity seeds predictions of rewarded actions.

Every transition whose cause is an action votes for that action with weight
log(count + 1) x (reward value - current reward) x similarity(feature activity, context):
frequent, well-matched transitions that paid better than the present push their action, worse
ones push against it (the 2012 code used the reward value alone, which makes the agent act, and
leave, even where it is already rewarded). The action is the
weighted mean of the positive votes minus that of the negative ones, floored at 0, so each
magnitude follows the quality of the match (it reaches 1 only when every vote agrees).
"""

from __future__ import annotations

import numpy as np

from .model import Model

__all__ = ["Reaction"]


class Reaction:
    """Soft, immediate actions from the model, summed boundedly with the deliberate action."""

    def __init__(self, action_slice: slice) -> None:
        """Remembers where the action channels sit in the feature vector."""
        self.action_slice = action_slice
        self.n_actions = action_slice.stop - action_slice.start

    def react(
        self, features: np.ndarray, attended: int, n: int, reward: float, model: Model
    ) -> np.ndarray:
        """Returns reactive action magnitudes in [0, 1] for the current feature activity.

        Args:
            features: Current feature activity.
            attended: The attended feature: only entries headed by it are matched.
            n: Features in use.
            reward: The reward just received; as in deliberation, a transition pushes its
                action only by how much better than this it has paid.
            model: The transition table.
        """
        out = np.zeros(self.n_actions)
        entries = model.candidates(attended)
        channel = model.cause[entries] - self.action_slice.start
        is_action = (channel >= 0) & (channel < self.n_actions)
        entries, channel = entries[is_action], channel[is_action]
        if entries.size == 0:
            return out
        similarity = model.match(features, n, entries)
        weight = np.log1p(model.count[entries]) * (model.value[entries] - reward) * similarity
        positive = np.maximum(weight, 0.0)
        negative = np.maximum(-weight, 0.0)
        total_pos, total_neg = positive.sum(), negative.sum()
        if total_pos > 0.0:
            out += np.bincount(channel, weights=positive, minlength=self.n_actions) / total_pos
        if total_neg > 0.0:
            out -= np.bincount(channel, weights=negative, minlength=self.n_actions) / total_neg
        return np.clip(out, 0.0, 1.0, out=out)  # floored at 0; rounding may pass 1
