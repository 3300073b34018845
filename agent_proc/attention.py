"""Attention: the salience filter that picks the single most salient feature each step."""

from __future__ import annotations

import numpy as np

from .params import AgentParams

__all__ = ["Attention"]


class Attention:
    """Salience = activity x (1 + goal) + small uniform noise; the arg-max is attended.

    Action channels are left out: an action reaches working memory when it is executed (the
    paper feeds the deliberate action back), so attending to the previous action as well would
    only crowd the current state out of the context.
    """

    def __init__(self, action_slice: slice, capacity: int, params: AgentParams) -> None:
        """Prepares a salience buffer of `capacity` features."""
        self.noise = params.salience_noise
        self.action_slice = action_slice
        self._salience = np.zeros(capacity)

    def attend(
        self, features: np.ndarray, goals: np.ndarray, n: int, rng: np.random.Generator
    ) -> int:
        """Returns the index of the attended feature among the first `n`.

        Args:
            features: Current feature activity.
            goals: Current goals (they boost the salience of the features they name).
            n: Features in use.
            rng: The agent's random generator (noise breaks ties between equal activities).
        """
        salience = self._salience[:n]
        np.multiply(features[:n], 1.0 + goals[:n], out=salience)
        salience += self.noise * rng.random(n)
        salience[self.action_slice] = -np.inf
        return int(np.argmax(salience))
