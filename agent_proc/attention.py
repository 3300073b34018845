"""Attention: the salience filter that picks the single most salient feature each step."""

from __future__ import annotations

import numpy as np

from .params import AgentParams

__all__ = ["Attention"]


class Attention:
    """Salience = activity x (1 + goal) x level scale + small uniform noise; the arg-max wins.

    A created feature is active whenever the features it is built from are; scaling salience
    down per level keeps attention on the general feature unless the specific one is clearly
    more active, so the contexts the model learns from stay few and reusable.

    Action channels are left out: an action reaches working memory when it is executed (the
    paper feeds the deliberate action back), so attending to the previous action as well would
    only crowd the current state out of the context.
    """

    def __init__(self, action_slice: slice, capacity: int, params: AgentParams) -> None:
        """Prepares a salience buffer of `capacity` features."""
        self.noise = params.salience_noise
        self.level_salience = params.level_salience
        self.action_slice = action_slice
        self.scale = np.ones(capacity)
        """Salience scale of each feature: level_salience ** level."""
        self._salience = np.zeros(capacity)
        self._noise = np.zeros(capacity)

    def set_level(self, index: int, level: int) -> None:
        """Records the level of a newly created feature."""
        self.scale[index] = self.level_salience**level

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
        salience = np.add(goals[:n], 1.0, out=self._salience[:n])
        salience *= features[:n]
        salience *= self.scale[:n]
        noise = rng.random(out=self._noise[:n])  # the draws of rng.uniform(0, noise, n)
        noise *= self.noise
        salience += noise
        salience[self.action_slice] = -np.inf
        return int(salience.argmax())
