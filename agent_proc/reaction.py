"""Reactive action selection: the whole feature activity seeds predictions of rewarded actions.

Every transition whose cause is an action votes for that action with weight
log(count + 1) x reward value x similarity(feature activity, context): frequent, rewarding,
well-matched transitions push their action, punished ones push against it. The action is the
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

    def react(self, features: np.ndarray, n: int, model: Model) -> np.ndarray:
        """Returns reactive action magnitudes in [0, 1] for the current feature activity."""
        E = model.size
        out = np.zeros(self.n_actions)
        if E == 0:
            return out
        channel = model.cause[:E] - self.action_slice.start
        is_action = (channel >= 0) & (channel < self.n_actions)
        if not is_action.any():
            return out
        idx = np.flatnonzero(is_action)
        similarity = model.match(features, n)[idx]
        weight = np.log1p(model.count[idx]) * model.value[idx] * similarity
        channel = channel[idx]
        positive = np.maximum(weight, 0.0)
        negative = np.maximum(-weight, 0.0)
        total_pos, total_neg = positive.sum(), negative.sum()
        if total_pos > 0.0:
            out += np.bincount(channel, weights=positive, minlength=self.n_actions) / total_pos
        if total_neg > 0.0:
            out -= np.bincount(channel, weights=negative, minlength=self.n_actions) / total_neg
        return np.maximum(out, 0.0, out=out)
